// The page as a visitor meets it, in headless Chromium: served size, input-to-paint times
// of a slider step right after load and (a second later) per preset and estimator set,
// the longest main-thread task while a slider is dragged, and the particle filter's wasm
// cost per particle-step (the page's budget is in those).
// Run (after web/build.sh): node web/bench/page.mjs
import { readFileSync } from 'node:fs';
import { gzipSync } from 'node:zlib';
import { join } from 'node:path';
import { done, settle, setSeed } from './common.mjs';
import { open, web } from '../test/harness.mjs';

const wasm = readFileSync(join(web, 'pkg/tdfilter_wasm_bg.wasm'));
const js = ['main.js', 'presets.js', 'pkg/presets.js', 'view.js', 'export.js', 'figures.js', 'plot.js', 'jobs.js', 'worker.js', 'pkg/tdfilter_wasm.js', 'index.html', 'style.css'].map((f) => readFileSync(join(web, f)));
const kb = (b) => `${(b / 1024).toFixed(0)} kB`;
console.log(`served: wasm ${kb(wasm.length)} (${kb(gzipSync(wasm, { level: 9 }).length)} gzipped); html+css+js ${kb(js.reduce((a, b) => a + b.length, 0))} (${kb(js.reduce((a, b) => a + gzipSync(b, { level: 9 }).length, 0))} gzipped)`);

const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
try {
  const page = await context.newPage();
  const t0 = Date.now();
  await page.goto(base);
  await page.waitForSelector('body[data-ready="true"]');
  console.log(`load to first plot: ${Date.now() - t0} ms (local server, warm disk)`);
  // seed steps the moment the first plot is up (where V8's optimising compile of the hot
  // wasm functions runs beside them, if it has not finished: web/bench/tierup.mjs), then
  // the cases a second later, as a visitor who has looked at the first plot
  const seedSteps = async (from) => {
    const paint = [], compute = [], render = [];
    for (let s = from; s < from + 11; s++) {
      const n = await done(page);
      await setSeed(page, s);
      await settle(page, n);
      await page.waitForFunction(() => document.getElementById('timing').dataset.inputToPaint);
      const [p, c, r] = await page.evaluate(() => { const d = document.getElementById('timing').dataset; const r = [Number(d.inputToPaint), Number(d.ms), Number(d.renderMs)]; delete d.inputToPaint; return r; });
      paint.push(p); compute.push(c); render.push(r);
    }
    return { paint, compute, render };
  };
  const med = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)];
  const first = await seedSteps(2);
  console.log(`fig1, paper + gaussian-closure, the first 11 seed steps right after the first plot: input to paint median ${med(first.paint).toFixed(0)} ms (worker compute ${med(first.compute).toFixed(0)} ms, main-thread drawing ${med(first.render).toFixed(0)} ms)`);
  await page.waitForTimeout(1000);
  const cases = [['fig1', []], ['fig1', ['#show-held']], ['consistent', []], ['consistent', ['#show-ekf']], ['consistent', ['#show-ekf', '#show-pf']]];
  for (const [preset, extra] of cases) {
    let n = await done(page);
    await page.click(`[data-preset="${preset}"]`);
    await settle(page, n);
    for (const id of ['#show-held', '#show-ekf', '#show-pf']) {
      const want = extra.includes(id);
      if ((await page.isChecked(id)) !== want) { n = await done(page); await page.setChecked(id, want); await settle(page, n); }
    }
    const { paint, compute, render } = await seedSteps(2);
    const est = ['paper', 'gaussian-closure', ...extra.map((e) => ({ '#show-held': 'paper-held-ptd', '#show-ekf': 'ekf', '#show-pf': 'pf' })[e])].join(' + ');
    console.log(`${preset}, ${est}: input to paint median ${med(paint).toFixed(0)} ms (worker compute ${med(compute).toFixed(0)} ms, main-thread drawing ${med(render).toFixed(0)} ms) over 11 seeds`);
  }
  // the main-thread tasks while dragging θ, every estimator on (consistent preset): first
  // as the Long Tasks API (and the test) sees them, then in a trace for their CPU time (the
  // trace's own overhead lengthens them)
  const drag = async () => {
    const box = await page.$eval('#theta', (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y + r.height / 2, w: r.width }; });
    const n = await done(page);
    await page.mouse.move(box.x + box.w * 0.1, box.y); await page.mouse.down();
    for (let i = 1; i <= 40; i++) { await page.mouse.move(box.x + box.w * (0.1 + 0.8 * i / 40), box.y); await page.waitForTimeout(25); }
    await page.mouse.up();
    await settle(page, n);
  };
  await page.evaluate(() => { window.__long = []; new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__long.push(e.duration); }).observe({ type: 'longtask' }); });
  await drag();
  const long = await page.evaluate(() => window.__long);
  console.log(`drag of 40 steps with EKF and PF on (Long Tasks API): ${long.length} tasks over 50 ms, longest ${long.length ? Math.max(...long).toFixed(0) : '–'} ms`);
  // the same with the default estimators (paper + gaussian-closure) on each preset, and the
  // arrow keys: input to paint per key press
  for (const id of ['#show-ekf', '#show-pf']) { const n = await done(page); await page.setChecked(id, false); await settle(page, n); }
  for (const preset of ['fig1', 'consistent']) {
    let n = await done(page);
    await page.click(`[data-preset="${preset}"]`);
    await settle(page, n);
    await page.evaluate(() => { window.__long = []; });
    await drag();
    const longDefault = await page.evaluate(() => window.__long);
    const keys = [];
    await page.focus('#theta');
    for (let i = 0; i < 11; i++) {
      n = await done(page);
      await page.keyboard.press(i % 2 ? 'ArrowLeft' : 'ArrowRight');
      await settle(page, n);
      await page.waitForFunction(() => document.getElementById('timing').dataset.inputToPaint);
      keys.push(await page.evaluate(() => { const d = document.getElementById('timing').dataset; const v = Number(d.inputToPaint); delete d.inputToPaint; return v; }));
    }
    keys.sort((a, b) => a - b);
    console.log(`${preset}, default estimators: drag of 40 steps ${longDefault.length} main-thread tasks over 50 ms (longest ${longDefault.length ? Math.max(...longDefault).toFixed(0) : '–'} ms); arrow key input to paint median ${keys[5].toFixed(0)} ms, max ${keys[10].toFixed(0)} ms over 11 presses`);
  }
  n0: {
    const n = await done(page);
    await page.click('[data-preset="consistent"]');
    await settle(page, n);
    for (const id of ['#show-ekf', '#show-pf']) { const k = await done(page); await page.setChecked(id, true); await settle(page, k); }
  }
  const cdp = await context.newCDPSession(page);
  const events = [];
  cdp.on('Tracing.dataCollected', (d) => events.push(...d.value));
  const traced = new Promise((r) => cdp.on('Tracing.tracingComplete', r));
  await cdp.send('Tracing.start', { categories: 'devtools.timeline,disabled-by-default-devtools.timeline,toplevel', transferMode: 'ReportEvents' });
  await drag();
  await cdp.send('Tracing.end');
  await traced;
  const main = events.find((e) => e.name === 'thread_name' && e.args.name === 'CrRendererMain' && events.some((x) => x.pid === e.pid && x.tid === e.tid && x.name === 'EventDispatch'));
  const tasks = events.filter((e) => e.pid === main.pid && e.tid === main.tid && e.ph === 'X' && e.name === 'RunTask');
  const longest = tasks.reduce((a, b) => (b.dur > a.dur ? b : a));
  const over = tasks.filter((t) => t.dur > 50000);
  console.log(`the same drag traced: ${over.length} main-thread tasks over 50 ms; the longest ${(longest.dur / 1000).toFixed(0)} ms wall, ${(longest.tdur / 1000).toFixed(0)} ms CPU; most CPU in one task ${(Math.max(...tasks.map((t) => t.tdur ?? 0)) / 1000).toFixed(0)} ms`);
  // the particle filter's cost per particle-step, in the worker's wasm
  const pf = await page.evaluate(async () => {
    const { default: init, run_scenario } = await import('./pkg/tdfilter_wasm.js');
    await init();
    const toml = document.getElementById('toml').value;
    const time = (e) => { const t = performance.now(); run_scenario(toml, e, 1500).free(); return performance.now() - t; };
    time('paper');
    const base = time('paper');
    return { base, pf: time('paper,pf') - base };
  });
  console.log(`particle filter, 500 particles × 4000 steps (consistent preset): ${pf.pf.toFixed(0)} ms = ${(pf.pf * 1e6 / 2e6).toFixed(0)} ns per particle-step (on the main thread of this bench)`);
} finally {
  await close();
}
