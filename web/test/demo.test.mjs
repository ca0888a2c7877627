// Browser test of the demo in Debian's Chromium, driven by playwright-core.
// Needs web/pkg (web/build.sh) and /usr/bin/chromium. Run: cd web && npm test
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, writeFileSync, existsSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const web = join(here, '..');
const root = join(web, '..');
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';

let server, context, page, base, profile;
const consoleProblems = [];

/** The native build's value: the CLI golden sample's last row (t = T) of the paper scenario. */
function nativeValue(name, column) {
  const lines = readFileSync(join(root, 'tests/golden', name), 'utf8').split('\n').filter((l) => l && !l.startsWith('#'));
  const header = lines[0].split(',');
  const last = lines[lines.length - 1].split(',');
  assert.equal(Number(last[0]), 10, 'golden sample ends at T = 10');
  return Number(last[header.indexOf(column)]);
}

before(async () => {
  assert.ok(existsSync(join(web, 'pkg', 'tdfilter_wasm_bg.wasm')), 'web/pkg is missing: run web/build.sh');
  server = spawn('python3', ['-u', '-m', 'http.server', '0', '--bind', '127.0.0.1'], { cwd: web, stdio: ['ignore', 'pipe', 'pipe'] });
  const port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('http.server did not start')), 10000);
    server.stdout.on('data', (chunk) => {
      const m = /port (\d+)/.exec(String(chunk));
      if (m) { clearTimeout(timer); resolve(Number(m[1])); }
    });
  });
  base = `http://127.0.0.1:${port}/`;
  profile = mkdtempSync(join(tmpdir(), 'tdfilter-chromium-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1100, height: 1500 },
  });
  page = await context.newPage();
  page.on('console', (msg) => { if (msg.type() === 'error' || msg.type() === 'warning') consoleProblems.push(`${msg.type()}: ${msg.text()}`); });
  page.on('pageerror', (err) => consoleProblems.push(`pageerror: ${err.message}`));
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
});

after(async () => {
  await context?.close();
  server?.kill();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

test('loads with no console error or warning', () => {
  assert.deepEqual(consoleProblems, []);
});

test('the initial preset draws a non-blank plot', async () => {
  const painted = await page.evaluate(() => {
    const c = document.getElementById('plot');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let coloured = 0;
    for (let i = 0; i < d.length; i += 4) if (!(d[i] > 245 && d[i + 1] > 245 && d[i + 2] > 245)) coloured++;
    return coloured / (d.length / 4);
  });
  assert.ok(painted > 0.02, `only ${(100 * painted).toFixed(2)}% of the canvas is painted`);
});

test('θ̂(T) of the paper preset equals the native build (1e-12 relative)', async () => {
  const value = Number(await page.getAttribute('#theta-hat', 'data-value'));
  const native = nativeValue('paper-fig1.sample.csv', 'm_theta');
  assert.ok(Math.abs(value - native) <= 1e-12 * Math.abs(native), `browser ${value} vs native ${native}`);
  await page.click('[data-preset="fig2"]');
  const value2 = Number(await page.getAttribute('#theta-hat', 'data-value'));
  const native2 = nativeValue('paper-fig2.sample.csv', 'm_theta');
  assert.ok(Math.abs(value2 - native2) <= 1e-12 * Math.abs(native2), `browser ${value2} vs native ${native2}`);
  await page.click('[data-preset="fig1"]');
});

test('moving the θ slider changes the readout and the plotted truth', async () => {
  const before = await page.textContent('#theta-hat');
  const truthBefore = await page.evaluate(() => window.__demo.truthTheta);
  await page.$eval('#theta', (el) => { el.value = '-0.3'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await page.waitForFunction(() => window.__demo.truthTheta === -0.3);
  assert.notEqual(await page.textContent('#theta-hat'), before);
  assert.equal(truthBefore, 0.1);
  assert.equal(await page.textContent('output[for="theta"]'), '-0.3');
});

test('the reference estimators can be overlaid (and the EKF refuses what it cannot hold)', async () => {
  await page.click('[data-preset="consistent"]');
  await page.check('#show-ekf');
  await page.check('#show-pf');
  await page.waitForFunction(() => window.__demo.tracks === 4);
  assert.match(await page.textContent('#closure-readout'), /ekf: θ̂\(T\) = .*pf: θ̂\(T\) = /);
  await page.uncheck('#show-pf'); // 500 particles over d = 5000 would take seconds
  await page.click('[data-preset="fig1"]');
  assert.match(await page.textContent('#error'), /ekf: not run in the page: it would need \d+ MB/);
  await page.uncheck('#show-ekf');
  assert.equal(await page.textContent('#error'), '');
});

test('the timing readout is present', async () => {
  const text = await page.textContent('#timing');
  assert.match(text, /computed in \d+(\.\d+)? ms/);
  const ms = Number(await page.getAttribute('#timing', 'data-ms'));
  assert.ok(ms > 0);
});

test('a TOML scenario typed into the text area runs, and a bad one shows its error', async () => {
  const good = readFileSync(join(root, 'examples/consistent-h1.toml'), 'utf8');
  await page.fill('#toml', good);
  await page.click('#run-toml');
  await page.waitForFunction(() => window.__demo.truthTheta === -0.5);
  await page.fill('#toml', good.replace('delay   = 1.0', 'delay   = 1.0013'));
  await page.click('#run-toml');
  assert.match(await page.textContent('#error'), /not a whole number of steps/);
});

test('every examples/*.toml runs from the text area, with its own dt and a panel per parameter and state', async () => {
  const { readdirSync } = await import('node:fs');
  for (const file of readdirSync(join(root, 'examples')).filter((f) => f.endsWith('.toml'))) {
    const text = readFileSync(join(root, 'examples', file), 'utf8');
    const num = (key) => Number(new RegExp(`^${key}\\s*=\\s*([-0-9.e]+)`, 'm').exec(text)[1]);
    const states = /^\[truth\][^[]*?x0\s*=\s*\[([^\]]*)\]/ms.exec(text)[1].split(',').length;
    const params = (text.match(/^\[parameters\.[A-Za-z_0-9]+\]/gm) ?? []).length;
    const unknowns = new Set([...text.matchAll(/"([A-Za-z_][A-Za-z_0-9]*)"/g)].map((m) => m[1]).filter((n) => !['constant', 'wiener', 'paper', 'gaussian-closure', 'paper-held-ptd'].includes(n))).size;
    const problems = consoleProblems.length;
    await page.fill('#toml', text);
    await page.click('#run-toml');
    assert.equal(await page.textContent('#error'), '', `${file}: ${await page.textContent('#error')}`);
    assert.equal(consoleProblems.length, problems, `${file}: ${consoleProblems.slice(problems).join('; ')}`);
    const steps = Math.round(num('horizon') / num('dt'));
    assert.equal(Number(await page.getAttribute('#timing', 'data-steps')), steps, `${file}: steps`);
    const panels = await page.evaluate(() => window.__demo.panels);
    assert.equal(panels, Math.max(unknowns, 1) + states, `${file}: panels (${params} [parameters] tables)`);
  }
  await page.click('[data-preset="fig1"]');
});

test('a screenshot is written and is not blank', async () => {
  await page.click('[data-preset="fig1"]');
  const out = process.env.SCREENSHOT ?? join(tmpdir(), 'tdfilter-demo.png');
  const png = await page.screenshot({ path: out, fullPage: true });
  writeFileSync(out, png);
  assert.ok(png.length > 30000, `screenshot only ${png.length} bytes`);
  // distinct colours in a sample of the image (a blank page has one)
  const distinct = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = new OffscreenCanvas(img.width, img.height);
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, img.width, img.height).data;
    const seen = new Set();
    for (let i = 0; i < d.length; i += 4 * 97) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
    return seen.size;
  }, png.toString('base64'));
  assert.ok(distinct > 20, `only ${distinct} distinct colours`);
  assert.deepEqual(consoleProblems, []);
});

test('"fit the delay" profiles the simulated record off the main thread', async () => {
  await page.click('[data-preset="consistent"]');
  await page.click('#fit-delay');
  // the main thread answers while the worker fits
  const t = Date.now();
  await page.evaluate(() => 1);
  assert.ok(Date.now() - t < 1000, 'the page stayed responsive');
  await page.waitForSelector('#fit-result[data-estimate]', { timeout: 60000 });
  const d = await page.evaluate(() => ({ ...document.getElementById('fit-result').dataset }));
  const [est, lo, hi, truth] = [d.estimate, d.lower, d.upper, d.truth].map(Number);
  assert.equal(truth, 1);
  assert.ok(Number.isFinite(est) && est > 0, `estimate ${est}`);
  // on the grid 0.5..1.5 around the true h; an interval (ends may be open: NaN) around ĥ
  assert.ok(est >= 0.5 && est <= 1.5, `estimate ${est}`);
  if (d.flat !== 'true') assert.ok(!(lo > est) && !(hi < est), `interval [${lo}, ${hi}] around ${est}`);
  assert.match(await page.textContent('#fit-result'), /true h = 1/);
  assert.ok(!(await page.isHidden('#profile')), 'the profile is drawn');
  assert.deepEqual(consoleProblems, []);
});

test('each estimator gets a verdict: how far the truth is in its own σ', async () => {
  await page.click('[data-preset="fig1"]');
  const items = await page.$$eval('#verdicts li', (li) => li.map((x) => ({ v: x.dataset.variant, z: Number(x.dataset.sigmas), text: x.textContent })));
  const paper = items.find((x) => x.v === 'paper');
  assert.ok(paper, 'the paper filter has a verdict');
  assert.match(paper.text, /σ from the truth — /);
  // the verdict follows the number: consistent exactly when within 2σ
  for (const x of items) assert.equal(/— consistent/.test(x.text), x.z <= 2, x.text);
});
