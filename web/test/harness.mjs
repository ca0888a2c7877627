// Shared by the browser test and the page benchmarks: serve web/ on a free local port with
// the demo's own server (web/server.mjs: precompressed files, as web/serve.sh serves them),
// and launch Debian's Chromium headless through playwright-core.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const web = join(dirname(fileURLToPath(import.meta.url)), '..');

/** Serve web/ and open a browser context (`viewport`, and any other option of the context: `deviceScaleFactor`, `hasTouch`, …): {base, context, profile, close()}. */
export async function open({ viewport = { width: 1100, height: 1500 }, ...options } = {}) {
  const server = spawn(process.execPath, [join(web, 'server.mjs'), '0'], { cwd: web, stdio: ['ignore', 'pipe', 'pipe'] });
  const port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('web/server.mjs did not start')), 10000);
    server.stdout.on('data', (chunk) => {
      const m = /port (\d+)/.exec(String(chunk));
      if (m) { clearTimeout(timer); resolve(Number(m[1])); }
    });
  });
  const profile = mkdtempSync(join(tmpdir(), 'tdfilter-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport,
    acceptDownloads: true,
    ...options,
  });
  const close = async () => {
    await context.close();
    server.kill();
    rmSync(profile, { recursive: true, force: true });
  };
  return { base: `http://127.0.0.1:${port}/`, context, profile, close };
}
