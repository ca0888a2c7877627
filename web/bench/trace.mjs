// Where a slider step's time goes, per thread: 20 seed steps of a preset (default fig1) traced
// (Chrome's trace events summed per thread and event name, per input). Run (after
// web/build.sh): node web/bench/trace.mjs [fig1|fig2|consistent]
import { done, settle, setSeed } from './common.mjs';
import { open } from '../test/harness.mjs';
const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
try {
  const page = await context.newPage();
  await page.goto(base);
  await page.waitForSelector('body[data-ready="true"]');
  const preset = process.argv[2] ?? 'fig1';
  if (preset !== 'fig1') { const n = await done(page); await page.click(`[data-preset="${preset}"]`); await settle(page, n); }
  const cdp = await context.newCDPSession(page);
  const events = [];
  cdp.on('Tracing.dataCollected', (d) => events.push(...d.value));
  const traced = new Promise((r) => cdp.on('Tracing.tracingComplete', r));
  await cdp.send('Tracing.start', { categories: 'devtools.timeline,disabled-by-default-devtools.timeline,toplevel,cc,viz', transferMode: 'ReportEvents' });
  for (let s = 2; s <= 21; s++) {
    const n = await done(page);
    await setSeed(page, s);
    await settle(page, n);
    await page.waitForTimeout(50);
  }
  await cdp.send('Tracing.end');
  await traced;
  const names = new Map(events.filter((e) => e.name === 'thread_name').map((e) => [`${e.pid}:${e.tid}`, e.args.name]));
  const sum = new Map();
  for (const e of events) {
    if (e.ph !== 'X' || !e.dur) continue;
    const th = names.get(`${e.pid}:${e.tid}`) ?? '?';
    if (!/CrRendererMain|Compositor|Raster|Worker|VizCompositor/.test(th)) continue;
    const k = `${th} | ${e.name}`;
    sum.set(k, (sum.get(k) ?? 0) + (e.tdur ?? e.dur));
  }
  for (const [k, v] of [...sum.entries()].sort((a, b) => b[1] - a[1]).slice(0, 30)) console.log((v / 1000 / 20).toFixed(2).padStart(8), 'ms/input', k);
} finally { await close(); }
