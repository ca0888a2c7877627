// Screenshots of the page for docs/screenshots (desktop 1366×768 and phone 390×844 at 3×
// density): the default view, the time cursor over the θ and cross-covariance panels, the
// particle filter flagged on Fig. 1, the delay profile, 100 seeds, a refused slider value
// (B = 0.1 at P₀ = 100), the dead-time preset's profile.
// Run (after web/build.sh): node web/bench/shots.mjs [DIR]
import { done, settle } from './common.mjs';
import { open } from '../test/harness.mjs';

const dir = process.argv[2] ?? 'docs/screenshots';
for (const [name, viewport, scale] of [['desktop', { width: 1366, height: 768 }, 1], ['phone', { width: 390, height: 844 }, 3]]) {
  const { base, context, close } = await open({ viewport, deviceScaleFactor: scale, hasTouch: scale > 1, isMobile: scale > 1 });
  try {
    const page = await context.newPage();
    await page.goto(base);
    await page.waitForSelector('body[data-ready="true"]');
    await settle(page, 0);
    if (name === 'phone') {
      const n = await done(page);
      await page.click('#seed');
      await settle(page, n);
    }
    await page.waitForTimeout(300);
    await page.screenshot({ path: `${dir}/demo-${name}.png` });
    if (name === 'desktop') {
      // the time cursor over the θ panel and the cross-covariance's, at t ≈ 6.2
      await page.$eval('#plot', (c) => c.scrollIntoView({ block: 'start' }));
      const at = await page.$eval('#plot', (c) => { const r = c.getBoundingClientRect(); return { x: r.x, y: r.y, w: r.width }; });
      await page.mouse.move(at.x + 78 + 0.62 * (at.w - 102), at.y + 330);
      await page.waitForSelector('#cursor-values:not([hidden])');
      await page.screenshot({ path: `${dir}/demo-cursor.png` });
      await page.mouse.move(2, 2);
      await page.evaluate(() => window.scrollTo(0, 0));
      let n = await done(page);
      await page.setChecked('#show-pf', true);
      await settle(page, n);
      await page.waitForTimeout(300);
      await page.screenshot({ path: `${dir}/demo-pf-flagged.png` });
      n = await done(page);
      await page.setChecked('#show-pf', false);
      await settle(page, n);
      await page.click('[data-preset="consistent"]');
      await page.waitForTimeout(500);
      await page.click('#fit-delay');
      await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
      await page.waitForTimeout(300);
      await (await page.$('#profile-figure')).screenshot({ path: `${dir}/demo-profile.png` });
      await page.click('#many-seeds');
      await page.waitForFunction(() => document.getElementById('seeds-result').dataset.seeds, null, { timeout: 300000 });
      await page.waitForTimeout(300);
      await (await page.$('#seeds-figure')).screenshot({ path: `${dir}/demo-seeds.png` });
      n = await done(page);
      await page.click('[data-preset="deadtime"]');
      await settle(page, n);
      await page.click('#fit-delay');
      await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
      await page.waitForTimeout(300);
      await (await page.$('#profile-figure')).screenshot({ path: `${dir}/demo-dead-time-profile.png` });
    }
    // a refused value, beside its slider (a link to it, as a visitor would follow one)
    const refused = await context.newPage();
    await refused.goto(`${base}#preset=fig1&obsnoise=0.1`);
    await refused.waitForSelector('#refusal-obsnoise:not([hidden])', { timeout: 60000 });
    await refused.waitForTimeout(300);
    if (name === 'phone') await refused.$eval('#refusal-obsnoise', (e) => e.scrollIntoView({ block: 'center' }));
    await refused.screenshot({ path: `${dir}/demo-refusal-${name}.png` });
  } finally {
    await close();
  }
}
