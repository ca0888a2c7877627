// The page's weight as a visitor on a slow line meets it: the module's bytes (raw, gzip -9,
// brotli -q 11, and what the test server sends), the time from navigation to the first
// result drawn at 10 and 50 Mbit/s with 40 ms latency (Chromium's network emulation, a
// fresh profile each time: nothing cached; median of 3), the layout shift while it loads,
// and a slider step's input-to-paint once it is up (median of 11 seed steps).
// Run (after web/build.sh): node web/bench/load.mjs
import { readFileSync } from 'node:fs';
import { gzipSync, brotliCompressSync, constants } from 'node:zlib';
import { join } from 'node:path';
import { done, settle, setSeed } from './common.mjs';
import { open, web } from '../test/harness.mjs';

const wasm = readFileSync(join(web, 'pkg/tdfilter_wasm_bg.wasm'));
const gz = gzipSync(wasm, { level: 9 }).length;
const br = brotliCompressSync(wasm, { params: { [constants.BROTLI_PARAM_QUALITY]: 11, [constants.BROTLI_PARAM_SIZE_HINT]: wasm.length } }).length;
console.log(`module: ${wasm.length} bytes raw, ${gz} gzip -9, ${br} brotli -q 11`);

const med = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)];

/** One cold load at `mbit` Mbit/s and 40 ms: ms to the first result, bytes of the module on the wire, layout shift. */
async function coldLoad(mbit) {
  const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
  try {
    const page = await context.newPage();
    const cdp = await context.newCDPSession(page);
    await cdp.send('Network.enable');
    await cdp.send('Network.setCacheDisabled', { cacheDisabled: true });
    const bytes = mbit * 1e6 / 8;
    await cdp.send('Network.emulateNetworkConditions', { offline: false, latency: 40, downloadThroughput: bytes, uploadThroughput: bytes });
    const wasmIds = new Set();
    let wire = 0, encoding = '';
    cdp.on('Network.responseReceived', (e) => {
      if (e.response.url.endsWith('.wasm')) { wasmIds.add(e.requestId); encoding = e.response.headers['Content-Encoding'] ?? e.response.headers['content-encoding'] ?? 'identity'; }
    });
    cdp.on('Network.loadingFinished', (e) => { if (wasmIds.has(e.requestId)) wire = e.encodedDataLength; });
    await page.addInitScript(() => {
      window.__shift = 0;
      new PerformanceObserver((l) => { for (const e of l.getEntries()) if (!e.hadRecentInput) window.__shift += e.value; }).observe({ type: 'layout-shift', buffered: true });
    });
    const t0 = Date.now();
    await page.goto(base);
    await page.waitForSelector('body[data-ready="true"]', { timeout: 120000 });
    const ms = Date.now() - t0;
    await page.waitForTimeout(300);
    const shift = await page.evaluate(() => window.__shift);
    return { ms, wire, encoding, shift };
  } finally {
    await close();
  }
}

for (const mbit of [10, 50]) {
  const runs = [];
  for (let i = 0; i < 3; i++) runs.push(await coldLoad(mbit));
  const r = runs[0];
  console.log(`${mbit} Mbit/s, 40 ms: first result ${runs.map((x) => x.ms).join(', ')} ms (median ${med(runs.map((x) => x.ms))}); module on the wire ${r.wire} bytes (${r.encoding}); layout shift ${med(runs.map((x) => x.shift)).toFixed(3)}`);
}

// input to paint on the local server, once the first result is up
{
  const { base, context, close } = await open({ viewport: { width: 1366, height: 768 } });
  try {
    const page = await context.newPage();
    await page.goto(base);
    await page.waitForSelector('body[data-ready="true"]');
    await page.waitForTimeout(1000);
    const paint = [];
    for (let s = 2; s < 13; s++) {
      const n = await done(page);
      await setSeed(page, s);
      await settle(page, n);
      await page.waitForFunction(() => document.getElementById('timing').dataset.inputToPaint);
      paint.push(await page.evaluate(() => { const d = document.getElementById('timing').dataset; const v = Number(d.inputToPaint); delete d.inputToPaint; return v; }));
    }
    console.log(`fig1 seed step, input to paint: median ${med(paint).toFixed(0)} ms, max ${Math.max(...paint).toFixed(0)} ms over 11 steps`);
  } finally {
    await close();
  }
}
