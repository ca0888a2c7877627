// When V8 compiles the page's wasm with its optimising tier (it runs a function in its
// baseline code first and compiles it again once the function is hot, in the background):
// the optimising compile's CPU per half second after the first plot, traced, with STEPS seed
// steps (default 0) right after the first plot, then WAIT ms (default 3000) of nothing.
// Run (after web/build.sh): STEPS=12 node web/bench/tierup.mjs
import { done, settle, setSeed } from './common.mjs';
import { open } from '../test/harness.mjs';

const steps = Number(process.env.STEPS ?? 0);
const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
try {
  const page = await context.newPage();
  const cdp = await context.newCDPSession(page);
  const events = [];
  cdp.on('Tracing.dataCollected', (d) => events.push(...d.value));
  const traced = new Promise((r) => cdp.on('Tracing.tracingComplete', r));
  await cdp.send('Tracing.start', { categories: 'devtools.timeline,v8.wasm,disabled-by-default-v8.wasm,blink.user_timing', transferMode: 'ReportEvents' });
  await page.goto(base);
  await page.waitForSelector('body[data-ready="true"]');
  await page.evaluate(() => performance.mark('ready'));
  for (let k = 2; k < 2 + steps; k++) {
    const n = await done(page);
    await setSeed(page, k);
    await settle(page, n);
  }
  await page.evaluate(() => performance.mark('steps'));
  await page.waitForTimeout(Number(process.env.WAIT ?? 3000));
  await cdp.send('Tracing.end');
  await traced;
  const at = (name) => events.find((e) => e.name === name).ts;
  const ready = at('ready');
  const units = events.filter((e) => e.name === 'wasm.ExecuteCompilationUnits');
  const bySecond = {};
  for (const e of units) {
    const b = (Math.floor((e.ts - ready) / 5e5) / 2).toFixed(1);
    bySecond[b] = (bySecond[b] ?? 0) + (e.tdur ?? e.dur) / 1000;
  }
  const cpu = units.reduce((a, e) => a + (e.tdur ?? e.dur), 0) / 1000;
  const last = units.length ? (Math.max(...units.map((e) => e.ts + e.dur)) - ready) / 1e6 : NaN;
  console.log(`${steps} seed steps, ended ${((at('steps') - ready) / 1e6).toFixed(2)} s after the first plot; optimising compile ${cpu.toFixed(0)} ms of CPU, its last unit ending ${last.toFixed(2)} s after the first plot`);
  console.log(`  its CPU (ms) by the half second it started in, s after the first plot: ${Object.entries(bySecond).sort((a, b) => a[0] - b[0]).map(([k, v]) => `${k}: ${v.toFixed(0)}`).join(', ')}`);
} finally {
  await close();
}
