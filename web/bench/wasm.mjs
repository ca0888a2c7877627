// The demo's full paper-example run (paper preset, paper filter only) in headless
// Chromium: median of 20 runs of run_scenario, timed in the page. Compare with the
// native `demo_run_paper_fig1/native` of `cargo bench --bench step`.
// Run (after web/build.sh): node web/bench/wasm.mjs
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { open, web } from '../test/harness.mjs';

const toml = readFileSync(join(web, '..', 'examples', 'paper-fig1.toml'), 'utf8');
const { base, context, close } = await open();
try {
  const page = await context.newPage();
  await page.goto(base);
  await page.waitForSelector('body[data-ready="true"]');
  const times = await page.evaluate(async (text) => {
    const { default: init, run_scenario } = await import('./pkg/tdfilter_wasm.js');
    await init(); // the page runs its wasm in workers: this instance is the bench's own
    const out = [];
    for (let i = 0; i < 23; i++) {
      const t0 = performance.now();
      const run = run_scenario(text, 'paper', 1500);
      out.push(performance.now() - t0);
      run.free();
    }
    return out.slice(3); // three warm-up runs
  }, toml);
  times.sort((a, b) => a - b);
  const median = (times[9] + times[10]) / 2;
  console.log(`wasm in headless Chromium: median ${median.toFixed(2)} ms over 20 runs (min ${times[0].toFixed(2)}, max ${times[19].toFixed(2)})`);
} finally {
  await close();
}
