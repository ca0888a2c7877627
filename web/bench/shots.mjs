// Screenshots of the page for docs/screenshots (desktop 1366×768 and phone 390×844): the
// default view, the particle filter flagged on Fig. 1, the delay profile, 100 seeds.
// Run (after web/build.sh): node web/bench/shots.mjs [DIR]
import { done, settle } from './common.mjs';
import { open } from '../test/harness.mjs';

const dir = process.argv[2] ?? 'docs/screenshots';
for (const [name, viewport] of [['desktop', { width: 1366, height: 768 }], ['phone', { width: 390, height: 844 }]]) {
  const { base, context, close } = await open({ viewport });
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
    }
  } finally {
    await close();
  }
}
