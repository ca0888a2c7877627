// The demo's full paper-example run (paper preset, paper filter only) in headless
// Chromium: median of 20 runs of run_scenario, timed in the page. Compare with the
// native `demo_run_paper_fig1/native` of `cargo bench --bench step`.
// Run (after web/build.sh): node web/bench/wasm.mjs
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const toml = readFileSync(join(web, '..', 'examples', 'paper-fig1.toml'), 'utf8');
const server = spawn('python3', ['-u', '-m', 'http.server', '0', '--bind', '127.0.0.1'], { cwd: web, stdio: ['ignore', 'pipe', 'ignore'] });
const port = await new Promise((resolve) => server.stdout.on('data', (c) => { const m = /port (\d+)/.exec(String(c)); if (m) resolve(Number(m[1])); }));
const profile = mkdtempSync(join(tmpdir(), 'tdfilter-bench-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
try {
  const page = await context.newPage();
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.waitForSelector('body[data-ready="true"]');
  const times = await page.evaluate(async (text) => {
    const { run_scenario } = await import('./pkg/tdfilter_wasm.js');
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
  await context.close();
  server.kill();
  rmSync(profile, { recursive: true, force: true });
}
