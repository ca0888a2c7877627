// Browser test of the demo in Debian's Chromium, driven by playwright-core.
// Needs web/pkg (web/build.sh) and /usr/bin/chromium. Run: cd web && npm test
import { test, before, after, beforeEach } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { open, web } from './harness.mjs';

const root = join(web, '..');
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';

let context, page, base, profile;
const consoleProblems = [];
const cli = process.env.TDFILTER_BIN ?? join(root, 'target/debug/tdfilter');

/** Wait until the page has no run running or waiting (and at least `after` runs done). */
async function settle(p = page, after = 0) {
  await p.waitForFunction((n) => document.body.dataset.busy === 'false' && Number(document.body.dataset.done) > n, after, { timeout: 60000 });
}
const done = (p = page) => p.evaluate(() => Number(document.body.dataset.done));
async function preset(name, p = page) {
  const n = await done(p);
  await p.click(`[data-preset="${name}"]`);
  await settle(p, n);
}
async function setChecked(id, on, p = page) {
  if ((await p.isChecked(id)) === on) return;
  const n = await done(p);
  await p.setChecked(id, on);
  await settle(p, n);
}
async function runToml(text, p = page) {
  await p.fill('#toml', text);
  const n = await done(p);
  const errorsBefore = await p.evaluate(() => document.getElementById('error').textContent);
  await p.click('#run-toml');
  await p.waitForFunction(([k, e]) => document.body.dataset.busy === 'false' && (Number(document.body.dataset.done) > k || (!document.getElementById('error').hidden && document.getElementById('error').textContent !== e)), [n, errorsBefore], { timeout: 60000 });
}

/** Record what each worker is asked from now on ([kind, number of scenarios]) in window.__posted. */
async function recordPosts(p = page) {
  await p.evaluate(() => {
    window.__posted = [];
    const post = Worker.prototype.postMessage;
    Worker.prototype.postMessage = function (msg, ...rest) {
      if (msg && msg.kind) window.__posted.push([msg.kind, msg.tomls?.length ?? 0]);
      return post.call(this, msg, ...rest);
    };
  });
}

/** A fresh page at a phone's viewport (390×844), loaded and settled. */
async function phonePage() {
  const phone = await context.newPage();
  await phone.setViewportSize({ width: 390, height: 844 });
  await phone.goto(base, { waitUntil: 'load' });
  await phone.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle(phone);
  return phone;
}

/** The native build's value: the CLI golden sample's last row (t = T) of the paper scenario. */
function nativeValue(name, column) {
  const lines = readFileSync(join(root, 'tests/golden', name), 'utf8').split('\n').filter((l) => l && !l.startsWith('#'));
  const header = lines[0].split(',');
  const last = lines[lines.length - 1].split(',');
  assert.equal(Number(last[0]), 10, 'golden sample ends at T = 10');
  return Number(last[header.indexOf(column)]);
}

let close;
before(async () => {
  assert.ok(existsSync(join(web, 'pkg', 'tdfilter_wasm_bg.wasm')), 'web/pkg is missing: run web/build.sh');
  ({ base, context, profile, close } = await open());
  page = await context.newPage();
  page.on('console', (msg) => { if (msg.type() === 'error' || msg.type() === 'warning') consoleProblems.push(`${msg.type()}: ${msg.text()}`); });
  page.on('pageerror', (err) => consoleProblems.push(`pageerror: ${err.message}`));
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle();
});

after(async () => {
  await close?.();
});

// Every test starts from a fresh page at the default view: a failed test cannot leave its
// presets, checkboxes or typed scenario to the next.
let first = true;
beforeEach(async () => {
  if (first) { first = false; return; } // `before` has just loaded it
  await page.goto('about:blank');
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle();
});

test('loads with no console error or warning', () => {
  assert.deepEqual(consoleProblems, []);
});

test('the presets are the example files: at their own slider values the text area is the file, byte for byte', async () => {
  for (const [name, file] of [['fig2', 'paper-fig2.toml'], ['consistent', 'consistent-h1.toml'], ['fig1', 'paper-fig1.toml']]) {
    await preset(name);
    const expected = readFileSync(join(root, 'examples', file), 'utf8');
    await page.waitForFunction((t) => document.getElementById('toml').value === t, expected, { timeout: 5000 }).catch(() => {});
    assert.equal(await page.inputValue('#toml'), expected, name);
  }
  // a moved slider rewrites its own line only
  await page.$eval('#seed', (el) => { el.value = '7'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, 0);
  const fig1 = readFileSync(join(root, 'examples/paper-fig1.toml'), 'utf8');
  await page.waitForFunction((t) => document.getElementById('toml').value !== t, fig1, { timeout: 5000 });
  const changed = (await page.inputValue('#toml')).split('\n').filter((l, i) => l !== fig1.split('\n')[i]);
  assert.deepEqual(changed, ['seed    = 7']);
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
  await preset('fig2');
  const value2 = Number(await page.getAttribute('#theta-hat', 'data-value'));
  const native2 = nativeValue('paper-fig2.sample.csv', 'm_theta');
  assert.ok(Math.abs(value2 - native2) <= 1e-12 * Math.abs(native2), `browser ${value2} vs native ${native2}`);
  await preset('fig1');
});

test('moving the θ slider changes the readout and the plotted truth', async () => {
  const before = await page.textContent('#theta-hat');
  const truthBefore = await page.evaluate(() => window.__demo.truthTheta);
  const n = await done();
  await page.$eval('#theta', (el) => { el.value = '-0.3'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), -0.3);
  assert.notEqual(await page.textContent('#theta-hat'), before);
  assert.equal(truthBefore, 0.1);
  assert.equal(await page.textContent('label[for="theta"] .value'), '-0.3');
});

test('the reference estimators can be overlaid, and what is over the page\'s budget is refused with the reason', async () => {
  await preset('consistent');
  await setChecked('#show-ekf', true);
  await setChecked('#show-pf', true);
  assert.equal(await page.evaluate(() => window.__demo.tracks), 4);
  const variants = await page.$$eval('#verdicts li:not([data-refused])', (li) => li.map((x) => x.dataset.variant));
  assert.deepEqual(variants, ['paper', 'gaussian-closure', 'ekf', 'pf']);
  await preset('fig1');
  const refused = await page.$$eval('#verdicts li[data-refused]', (li) => li.map((x) => [x.dataset.variant, x.textContent]));
  const ekf = refused.find(([v]) => v === 'ekf');
  assert.ok(ekf, `the EKF is refused on the paper's preset: ${JSON.stringify(refused)}`);
  assert.match(ekf[1], /not run in the page: the delay is 5000 steps.*operations.*shorten the delay in steps/);
  // the particle filter's budget: particles × steps, estimated before running
  await runToml(readFileSync(join(root, 'examples/consistent-h1.toml'), 'utf8').replace(/horizon\s*=\s*[0-9.]+/, 'horizon = 400.0'));
  const pf = await page.$eval('#verdicts li[data-variant="pf"]', (x) => x.textContent);
  assert.match(pf, /not run in the page: 500 particles × 80000 steps = 4\.0e7 particle-steps.*use fewer steps/);
  await setChecked('#show-pf', false);
  await setChecked('#show-ekf', false);
  await preset('fig1');
  assert.equal(await page.isHidden('#error'), true);
});

test('the page lists the estimators of the module\'s table, erlang-chain among them, and one it has no box of its own for runs', async () => {
  const listed = await page.$$eval('input[data-estimator]', (b) => b.map((x) => x.dataset.estimator));
  assert.deepEqual(listed, ['paper', 'gaussian-closure', 'paper-held-ptd', 'ekf', 'pf', 'erlang-chain']);
  assert.match(await page.textContent('label:has(#show-erlang-chain)'), /erlang-chain: the linear chain trick/);
  await preset('consistent');
  await setChecked('#show-erlang-chain', true);
  const variants = await page.$$eval('#verdicts li:not([data-refused])', (li) => li.map((x) => x.dataset.variant));
  assert.deepEqual(variants, ['paper', 'gaussian-closure', 'erlang-chain']);
  assert.equal(await page.isHidden('#error'), true);
  await setChecked('#show-erlang-chain', false);
  await preset('fig1');
});

test('the timing readout is present', async () => {
  const text = await page.textContent('#timing');
  assert.match(text, /computed in \d+(\.\d+)? ms/);
  const ms = Number(await page.getAttribute('#timing', 'data-ms'));
  assert.ok(ms > 0);
});

test('a typed scenario runs, is marked custom, is never overwritten, and a bad one shows its error by the run button', async () => {
  const good = readFileSync(join(root, 'examples/consistent-h1.toml'), 'utf8');
  await runToml(good);
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), -0.5);
  assert.equal(await page.isVisible('#custom-badge'), true);
  assert.equal(await page.isDisabled('#theta'), true, 'the sliders do not apply to a typed scenario');
  // touching an estimator keeps the typed scenario (and reruns it)
  await setChecked('#show-held', true);
  assert.equal(await page.inputValue('#toml'), good);
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), -0.5);
  await setChecked('#show-held', false);
  await runToml(good.replace('delay   = 1.0', 'delay   = 1.0013'));
  assert.match(await page.textContent('pre#error'), /not a whole number of steps/);
  // the error is next to the run button, and the old plot is dimmed
  const [button, error] = await Promise.all(['#run-toml', '#error'].map((s) => page.$eval(s, (e) => e.getBoundingClientRect().top)));
  assert.ok(error - button < 80, `error ${error - button} px below the button`);
  assert.equal(await page.$eval('.plot', (e) => e.classList.contains('stale')), true);
  // a multi-line error keeps its lines (the TOML parser's caret diagram)
  await runToml('[model\ndelay = 1.0\n');
  const text = await page.textContent('pre#error');
  assert.ok(text.split('\n').length >= 3, text);
  await preset('fig1');
  assert.equal(await page.isDisabled('#theta'), false);
  assert.equal(await page.isHidden('#custom-badge'), true);
});

test('every examples/*.toml runs from the text area, with its own dt and a panel per parameter and state', async () => {
  const { readdirSync } = await import('node:fs');
  for (const file of readdirSync(join(root, 'examples')).filter((f) => f.endsWith('.toml'))) {
    const text = readFileSync(join(root, 'examples', file), 'utf8');
    const num = (key) => Number(new RegExp(`^${key}\\s*=\\s*([-0-9.e]+)`, 'm').exec(text)[1]);
    const states = /^\[truth\][^[]*?x0\s*=\s*\[([^\]]*)\]/ms.exec(text)[1].split(',').length;
    // a name with a value is a known constant, not a parameter with a panel
    const constants = new Set([...text.matchAll(/^\[parameters\.([A-Za-z_][A-Za-z_0-9]*)\]\s*\nvalue\s*=/gm)].map((m) => m[1]));
    const unknowns = new Set([...text.matchAll(/"([A-Za-z_][A-Za-z_0-9]*)"/g)].map((m) => m[1]).filter((n) => !['constant', 'wiener', 'paper', 'gaussian-closure', 'paper-held-ptd', 'ekf', 'stationary', 'diffuse', 'independent', 'point', 'derivative', 'step', 'pulses', 'prbs', 'sines'].includes(n) && !constants.has(n))).size;
    // a start the Theorem 1 filters do not take: the EKF runs it, they say why they do not
    const ekfOnly = /^start\s*=\s*"(stationary|diffuse)"/m.test(text);
    if (ekfOnly) await setChecked('#show-ekf', true);
    const problems = consoleProblems.length;
    await runToml(text);
    if (ekfOnly) {
      const refused = await page.$$eval('#verdicts li[data-refused]', (li) => li.map((x) => [x.dataset.variant, x.textContent]));
      const paper = refused.find(([v]) => v === 'paper');
      assert.ok(paper && /ekf only/.test(paper[1]), `${file}: the paper's filter says why it does not run: ${JSON.stringify(refused)}`);
    }
    assert.equal(await page.isHidden('#error'), true, `${file}: ${await page.textContent('#error')}`);
    assert.equal(consoleProblems.length, problems, `${file}: ${consoleProblems.slice(problems).join('; ')}`);
    const steps = Math.round(num('horizon') / num('dt'));
    assert.equal(Number(await page.getAttribute('#timing', 'data-steps')), steps, `${file}: steps`);
    // a known input (model.md §12): a panel of its own per column, drawn with the input
    const inputs = /^\[input\]/m.test(text) ? /^bu(_delay)?\s*=\s*\[\[([^\]]*)\]/m.exec(text)[2].split(',').length : 0;
    const { panels, panelHeight, panelInfo } = await page.evaluate(() => window.__demo);
    // and, where an estimator keeps P(t,t−h), the panel of it against its bound
    const bound = panelInfo.filter((p) => p.component === 'bound').length;
    assert.ok(bound <= 1);
    assert.equal(panels, Math.max(unknowns, 1) + states + inputs + bound, `${file}: panels`);
    const inputPanels = panelInfo.filter((p) => /^known input u\d/.test(p.title));
    assert.equal(inputPanels.length, inputs, `${file}: input panels`);
    for (const p of inputPanels) assert.deepEqual(p.series, ['input'], `${file}: ${p.title}`);
    if (inputs) assert.match(await page.getAttribute('#plot', 'aria-label'), /known input u1 that drove the system/, `${file}: text alternative`);
    assert.ok(panelHeight >= 180, `${file}: panels ${panelHeight} px tall`);
    if (unknowns === 0) {
      await setChecked('#show-ekf', true);
      assert.match(await page.textContent('#verdicts'), /exact Kalman filter \(ekf\)/, `${file}: the EKF is the exact filter`);
      // without the EKF a stationary-start scenario has no estimator: leave it first
      if (ekfOnly) await preset('fig1');
      await setChecked('#show-ekf', false);
    }
  }
  await preset('fig1');
});

test('a screenshot is written and is not blank', async () => {
  await preset('fig1');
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
  await preset('consistent');
  // the fit is posted to a Web Worker (what each worker is asked, recorded on its way)
  await recordPosts();
  await page.click('#fit-delay');
  await page.waitForSelector('#fit-result[data-estimate]', { timeout: 60000 });
  assert.ok((await page.evaluate(() => window.__posted)).some(([k]) => k === 'fit'), 'the fit ran in a worker');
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
  await preset('fig1');
  const items = await page.$$eval('#verdicts li', (li) => li.map((x) => ({ v: x.dataset.variant, z: Number(x.dataset.sigmas), text: x.textContent })));
  const paper = items.find((x) => x.v === 'paper');
  assert.ok(paper, 'the paper filter has a verdict');
  assert.match(paper.text, /σ from the truth -?[0-9.]+ — /);
  // the verdict follows the number: consistent exactly when within 2σ
  for (const x of items) assert.equal(/— consistent/.test(x.text), x.z <= 2, x.text);
});

test('the default view shows θ̂ converging to the truth within the θ panel, and off-scale curves get arrows', async () => {
  await page.goto(base, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle();
  const { panelInfo } = await page.evaluate(() => window.__demo);
  const theta = panelInfo[0];
  const [lo, hi] = theta.yRange;
  assert.ok(lo < 0.1 && 0.1 < hi, `the truth 0.1 in [${lo}, ${hi}]`);
  assert.ok(hi - lo < 10, `the θ panel is scaled to the identification ([${lo}, ${hi}]), not to the paper's excursion`);
  const closure = await page.$eval('#verdicts li[data-variant="gaussian-closure"]', (x) => ({ z: Number(x.dataset.sigmas), text: x.textContent }));
  assert.ok(closure.z <= 2, closure.text);
  // the closure's estimate ends inside the panel, its last fifth converged within it
  const tail = await page.evaluate(() => {
    const d = window.__demo;
    return d.tail;
  });
  assert.ok(tail.every((v) => v > lo && v < hi), `the closure's last fifth ${tail[0]}..${tail[tail.length - 1]} within the panel`);
  const paper = theta.off.find((o) => o.label === 'paper');
  assert.ok(paper && paper.above && paper.endsOff, `the paper's excursion is marked off scale: ${JSON.stringify(theta.off)}`);
  assert.match(await page.textContent('#caption'), /leaves the range/);
  assert.equal(await page.isVisible('#why-off'), true, 'the caption explains the excursion');
  // the full range shows the excursion
  await page.check('#full-range');
  const full = await page.evaluate(() => window.__demo.panelInfo[0].yRange);
  assert.ok(full[1] > 100, `full range ${full}`);
  await page.uncheck('#full-range');
});

// How long the main thread's tasks take during a drag is measured by web/bench/page.mjs
// (docs/benchmarks.md), not asserted here: a busy machine must not fail the suite.
test('a slider dragged with the EKF and the PF on ends on the plot of the last input', async () => {
  await preset('consistent');
  await setChecked('#show-ekf', true);
  await setChecked('#show-pf', true);
  const box = await page.$eval('#theta', (e) => { const r = e.getBoundingClientRect(); return { x: r.x, y: r.y + r.height / 2, w: r.width }; });
  const n = await done();
  await page.mouse.move(box.x + box.w * 0.2, box.y);
  await page.mouse.down();
  for (let i = 1; i <= 20; i++) {
    await page.mouse.move(box.x + box.w * (0.2 + 0.6 * (i / 20)), box.y);
    await page.waitForTimeout(40);
  }
  await page.mouse.up();
  await settle(page, n);
  const value = Number(await page.inputValue('#theta'));
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), value, 'the plot is of the last input');
  await setChecked('#show-pf', false);
  await setChecked('#show-ekf', false);
});

test('a long run shows progress and can be cancelled', async () => {
  const text = readFileSync(join(root, 'examples/consistent-h1.toml'), 'utf8').replace(/horizon\s*=\s*[0-9.]+/, 'horizon = 9000.0');
  await page.fill('#toml', text);
  await page.click('#run-toml');
  await page.waitForSelector('#progress:not([hidden])', { timeout: 10000 });
  await page.waitForFunction(() => document.getElementById('progress').value > 0, null, { timeout: 10000 });
  await page.click('#cancel');
  await page.waitForFunction(() => document.body.dataset.busy === 'false');
  assert.match(await page.textContent('#status'), /cancelled/);
  assert.equal(await page.isHidden('#progress'), true);
  // the verdicts and the sentence are of the previous run: dimmed with the plot
  assert.ok(await page.$eval('.readout', (r) => r.classList.contains('stale')));
  assert.ok(Number(await page.$eval('#verdicts', (v) => getComputedStyle(v).opacity)) < 0.9);
  await preset('fig1');
});

test('text typed over the text area just after a slider moved is all it holds', async () => {
  await preset('consistent');
  const n = await done();
  await page.$eval('#seed', (el) => { el.value = '17'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  // the text selected to be typed over before the sliders' write (150 ms after the input)
  // is due, the typing after it has run (the hash is written with it)
  await page.$eval('#toml', (t) => { t.focus(); t.select(); });
  await page.waitForFunction(() => location.hash.includes('seed=17'));
  await page.keyboard.insertText('[model]\n');
  assert.equal(await page.inputValue('#toml'), '[model]\n');
  await settle(page, n);
  await preset('fig1');
});

test('the URL hash round-trips the view', async () => {
  await preset('consistent');
  let n = await done();
  await page.$eval('#seed', (el) => { el.value = '42'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  await setChecked('#show-held', true);
  await page.waitForFunction(() => location.hash.includes('seed=42') && location.hash.includes('held=1'));
  const url = page.url();
  const theta = await page.getAttribute('#theta-hat', 'data-value');
  const other = await context.newPage();
  await other.goto(url, { waitUntil: 'load' });
  await other.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle(other);
  assert.equal(await other.inputValue('#seed'), '42');
  assert.equal(await other.isChecked('#show-held'), true);
  assert.equal(await other.getAttribute('#theta-hat', 'data-value'), theta, 'the same run');
  // a typed scenario travels in the hash too
  const typed = readFileSync(join(root, 'examples/two-parameters.toml'), 'utf8');
  await runToml(typed);
  await page.waitForFunction(() => location.hash.includes('toml='));
  await other.goto(page.url(), { waitUntil: 'load' });
  await other.waitForSelector('body[data-ready="true"]', { timeout: 30000 });
  await settle(other);
  assert.equal(await other.inputValue('#toml'), typed);
  assert.equal(await other.isVisible('#custom-badge'), true);
  await other.close();
  await setChecked('#show-held', false);
  await preset('fig1');
});

test('"Download CSV" is the CLI\'s `simulate` output for the same scenario and seed, byte for byte', async () => {
  assert.ok(existsSync(cli), `the CLI is missing at ${cli} (cargo build --bin tdfilter, or set TDFILTER_BIN)`);
  const { execFileSync } = await import('node:child_process');
  await preset('consistent');
  // the text area follows the sliders once the inputs pause (150 ms), with the URL hash
  await page.waitForFunction(() => location.hash.includes('preset=consistent'));
  for (const estimator of ['paper', 'gaussian-closure']) {
    await page.selectOption('#csv-estimator', estimator);
    const [download] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click('#download-csv')]);
    const file = join(profile, `page-${estimator}.csv`);
    await download.saveAs(file);
    const toml = join(profile, 'page.toml');
    writeFileSync(toml, await page.inputValue('#toml'));
    const expected = execFileSync(cli, ['simulate', toml, '--estimator', estimator, '-o', '-'], { maxBuffer: 1 << 28 }).toString();
    const got = readFileSync(file, 'utf8');
    assert.ok(got.split('\n').length > 4000, `${estimator}: ${got.length} bytes`);
    assert.ok(got === expected, `${estimator}: the page's CSV differs from the CLI's`);
  }
  // the SVG and the PNG are of the plot
  const [svg] = await Promise.all([page.waitForEvent('download'), page.click('#download-svg')]);
  const svgText = readFileSync(await svg.path(), 'utf8');
  assert.match(svgText, /^<svg[^>]*width="\d+" height="\d+"/);
  assert.ok((svgText.match(/<path /g) ?? []).length > 20 && svgText.includes('true θ = -0.5'));
  assert.match(svgText, /tdfilter · preset consistent: θ = -0\.5, h = 1, .* seed \d+ · estimators paper, gaussian-closure/, 'the figure says what it is of');
  const [png] = await Promise.all([page.waitForEvent('download'), page.click('#download-png')]);
  assert.equal(readFileSync(await png.path()).subarray(1, 4).toString(), 'PNG');
  // "Copy TOML" puts the scenario that ran (and that the CLI ran above) on the clipboard
  await context.grantPermissions(['clipboard-read', 'clipboard-write'], { origin: base.replace(/\/$/, '') });
  await page.click('#copy-toml');
  await page.waitForFunction(() => /copied/.test(document.getElementById('export-status').textContent));
  assert.equal(await page.evaluate(() => navigator.clipboard.readText()), await page.inputValue('#toml'));
});

test('every input has an accessible name, the plot is an image with a text alternative, one live region', async () => {
  const cdp = await context.newCDPSession(page);
  const { nodes } = await cdp.send('Accessibility.getFullAXTree');
  const interactive = ['slider', 'checkbox', 'textbox', 'combobox', 'button', 'spinbutton'];
  const unnamed = nodes.filter((n) => !n.ignored && interactive.includes(n.role?.value) && !(n.name?.value ?? '').trim());
  assert.deepEqual(unnamed.map((n) => `${n.role.value} ${n.backendDOMNodeId}`), []);
  assert.equal(await page.getAttribute('#plot', 'role'), 'img');
  assert.match(await page.getAttribute('#plot', 'aria-label'), /Estimates of θ .* true θ -?[0-9.]+; paper ends at/);
  assert.ok((await page.$$('#data-table tbody tr')).length >= 10, 'a data table alternative');
  const live = await page.$$eval('[aria-live], [role=status], [role=alert], output', (els) => els.filter((e) => e.getClientRects().length || e.classList.contains('visually-hidden')).map((e) => e.id || e.tagName));
  assert.deepEqual(live.filter((x) => x !== 'loading'), ['announce']);
  // touch targets
  const small = await page.$$eval('input, button, select', (els) => els.filter((e) => e.getClientRects().length).map((e) => [e.id || e.textContent.trim(), e.getBoundingClientRect()]).filter(([, r]) => r.height < 24 || r.width < 24).map(([id, r]) => `${id} ${r.width}x${r.height}`));
  assert.deepEqual(small, []);
});

test('keyboard only: Tab to a slider, arrow keys move it and rerun; Space toggles an estimator; Enter picks a preset', async () => {
  await preset('fig1');
  await page.focus('body');
  await page.evaluate(() => document.activeElement?.blur());
  let steps = 0;
  while ((await page.evaluate(() => document.activeElement?.id)) !== 'theta' && steps++ < 40) await page.keyboard.press('Tab');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'theta', 'Tab reaches the θ slider');
  let n = await done();
  await page.keyboard.press('ArrowRight');
  await settle(page, n);
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), 0.11);
  while ((await page.evaluate(() => document.activeElement?.id)) !== 'show-held' && steps++ < 80) await page.keyboard.press('Tab');
  n = await done();
  await page.keyboard.press('Space');
  await settle(page, n);
  assert.equal(await page.evaluate(() => window.__demo.tracks), 3);
  await page.keyboard.press('Space');
  await settle(page, n + 1);
  await page.focus('[data-preset="consistent"]');
  n = await done();
  await page.keyboard.press('Enter');
  await settle(page, n);
  assert.equal(await page.evaluate(() => window.__demo.truthTheta), -0.5);
  await preset('fig1');
});

test('a phone (390×844): one column, no horizontal overflow, panels at least 180 px tall, legends outside the data', async () => {
  const phone = await phonePage();
  const layout = await phone.evaluate(() => ({
    scroll: document.documentElement.scrollWidth,
    widest: Math.max(...[...document.querySelectorAll('body *')].filter((e) => !e.closest('.eq, .table-scroll')).map((e) => e.getBoundingClientRect().right)),
    // one column: main lays its sections (and the controls' items) out top to bottom
    columns: getComputedStyle(document.querySelector('main')).flexDirection === 'column' ? 1 : 0,
    panelHeight: window.__demo.panelHeight,
  }));
  assert.ok(layout.scroll <= 390, `page ${layout.scroll} px wide`);
  assert.ok(layout.widest <= 391, `an element reaches ${layout.widest} px`);
  assert.equal(layout.columns, 1);
  assert.ok(layout.panelHeight >= 180);
  const out = process.env.SCREENSHOT_PHONE ?? join(tmpdir(), 'tdfilter-demo-phone.png');
  await phone.screenshot({ path: out, fullPage: true });
  await phone.close();
});

test('the shipped module has no name section (wasm-opt --strip-debug)', () => {
  const m = new WebAssembly.Module(readFileSync(join(web, 'pkg', 'tdfilter_wasm_bg.wasm')));
  assert.equal(WebAssembly.Module.customSections(m, 'name').length, 0);
});

test('opened from file://, the page says how to serve it', async () => {
  const p = await context.newPage();
  await p.goto(`file://${join(web, 'index.html')}`);
  assert.match(await p.textContent('#loading'), /bash web\/serve\.sh/);
  await p.close();
});

test('a 6-state scenario gets an error panel for every state, scrollable, each at least 180 px tall', async () => {
  const n = 6;
  const row = (f) => `[${Array.from({ length: n }, (_, j) => f(j).toFixed(1)).join(', ')}]`;
  const mat = (f) => `[${Array.from({ length: n }, (_, i) => row((j) => f(i, j))).join(', ')}]`;
  const toml = `[model]
delay   = 0.5
a0      = ${row(() => 0)}
a       = ${mat((i, j) => (j === i + 1 ? 1 : i === j ? -1 : 0))}
a_delay = ${mat((i, j) => (i === n - 1 && j === 0 ? -0.5 : 0))}
b       = [${Array.from({ length: n }, () => '[0.5]').join(', ')}]

[observation]
a0 = [0.0]
a  = [${row((j) => (j === 0 ? 1 : 0))}]
b  = [[1.0]]

[truth]
x0      = ${row((j) => j + 1)}
history = ${row((j) => j + 1)}

[filter]
m0                = ${row(() => 0)}
history           = ${row(() => 0)}
p0                = ${mat((i, j) => (i === j ? 1 : 0))}
cross_covariance0 = ${mat((i, j) => (i === j ? 1 : 0))}

[run]
t0      = 0.0
horizon = 5.0
dt      = 0.01
seed    = 3
`;
  await runToml(toml);
  assert.equal(await page.isHidden('#error'), true, await page.textContent('#error'));
  const d = await page.evaluate(() => ({ panels: window.__demo.panels, titles: window.__demo.panelInfo.map((p) => p.title), h: window.__demo.panelHeight }));
  assert.equal(d.panels, 1 + n + d.titles.filter((t) => t.startsWith('|P(t,t−h)|')).length, JSON.stringify(d.titles));
  for (let i = 1; i <= n; i++) assert.ok(d.titles.some((t) => t.startsWith(`estimation error x${i} `)), `x${i}: ${d.titles}`);
  assert.ok(d.h >= 180);
  const scroll = await page.$eval('.plot-scroll', (e) => ({ client: e.clientHeight, content: e.scrollHeight, overflow: getComputedStyle(e).overflowY }));
  assert.ok(scroll.content > scroll.client && scroll.overflow === 'auto', `the panels scroll: ${JSON.stringify(scroll)}`);
  await preset('fig1');
});

test('"fit the delay" shows fit\'s warnings and flags an interval that excludes the true delay', async () => {
  await preset('fig1');
  await page.click('#fit-delay');
  await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
  const d = await page.evaluate(() => ({ ...document.getElementById('fit-result').dataset }));
  const text = await page.textContent('#fit-result');
  const [est, lo, hi, truth] = [d.estimate, d.lower, d.upper, d.truth].map(Number);
  // the estimate always lies in its own interval (an open end is the range's end)
  if (d.flat !== 'true') assert.ok(!(lo > est) && !(hi < est), `interval [${lo}, ${hi}] around ${est}`);
  const excludes = (Number.isFinite(lo) && truth < lo) || (Number.isFinite(hi) && truth > hi);
  assert.equal(d.excludesTruth, String(excludes));
  if (excludes) assert.match(text, /⚠ the 95 % interval excludes the true h = 5/);
  assert.doesNotMatch(text, /--[a-z]/, 'the page\'s words, not the command line\'s flags');
  if (Number.isNaN(hi)) assert.match(text, /⚠ .*open at the upper end/);
  if (Number.isNaN(lo)) assert.match(text, /⚠ .*open at the lower end/);
  assert.equal(Number(d.warnings), (text.match(/⚠/g) ?? []).length);
});

test('a diverged estimator is drawn to its divergence, marked, and its verdict says where', async () => {
  // x grows as exp(5 t): the estimators' log-likelihood overflows before T
  const text = readFileSync(join(root, 'examples/delayed-feedback.toml'), 'utf8')
    .replace('a       = [[0.0]]', 'a       = [[5.0]]').replace(/horizon\s*=\s*[0-9.]+/, 'horizon = 100.0');
  await runToml(text);
  assert.equal(await page.isHidden('#error'), true, await page.textContent('#error'));
  const li = await page.$$eval('#verdicts li[data-diverged]', (els) => els.map((e) => ({ at: e.dataset.diverged, text: e.textContent })));
  assert.ok(li.length > 0, 'a diverged verdict');
  for (const v of li) {
    assert.match(v.text, new RegExp(`diverged at t = ${v.at.replace('.', '\\.')}`));
    assert.match(v.at, /^\d+(\.\d{1,6})?$/, `a time at the grid's resolution: ${v.at}`);
    assert.doesNotMatch(v.text, /NaN/);
  }
  assert.doesNotMatch(await page.textContent('#theta-hat'), /NaN/);
  // the curve is drawn up to there: the diverged track is among the plotted series
  const plotted = await page.evaluate(() => window.__demo.panelInfo[0].series);
  const diverged = await page.$$eval('#verdicts li[data-diverged]', (els) => els.map((e) => e.dataset.variant));
  for (const v of diverged) assert.ok(plotted.includes(v), `${v} is drawn: ${JSON.stringify(plotted)}`);
  // the sentence says who diverged; with every estimator diverged the CSV menu says why it is empty
  assert.match(await page.textContent('#sentence'), /diverged at t = /);
  const ran = await page.$$eval('#verdicts li:not([data-diverged]):not([data-refused])', (els) => els.length);
  assert.equal(ran, 0, 'both default estimators diverge on this scenario');
  assert.equal(await page.textContent('#csv-estimator'), '(no estimator ran to the end)');
  assert.equal(await page.isDisabled('#download-csv'), true);
});

test('the answer comes first: the paper\'s claim against its outcome, then each estimator consistent or not and precise or not', async () => {
  // Fig. 1 at its defaults: the paper's claim, and what its equations do, in one line
  const claim = await page.textContent('#claim');
  assert.match(claim, /^The paper claims that θ̂ converges to θ within 10 time units \(its Section 5\); on this example its equations \(20\)–\(22\) end at θ̂\(T\) = [0-9.]+ ± [0-9.]+ against θ = 0\.1: the truth [0-9.]+σ away\.$/, claim);
  // the closure is consistent but its band (±0.84 against |θ| = 0.1) does not give θ's sign; the paper's filter is neither
  const text = await page.textContent('#sentence');
  assert.match(text, /^The paper's filter is not consistent \([0-9.]+ ± [0-9.]+, the truth [0-9.]+σ away\); nor precise: .*The Gaussian-closure filter is consistent \(-?[0-9.]+ ± [0-9.]+, the truth 0\.1 is [0-9.]+σ away\) but not precise: its ±2σ band, ±[0-9.]+, is [0-9.]+ × \|θ\|, so it does not determine even the sign of θ\.$/, text);
  assert.doesNotMatch(text, /identified/, 'a band wider than |θ| is not called an identification');
  // the page's own timing is a details line under the plot, not in the result box
  assert.equal(await page.evaluate(() => document.getElementById('timing').closest('.readout')), null);
  assert.equal(await page.getAttribute('#sentence', 'data-identified'), 'gaussian-closure');
  // it is the first thing in the result box, bold, above the verdicts
  const [s, v] = await page.evaluate(() => ['sentence', 'verdicts'].map((id) => document.getElementById(id).getBoundingClientRect().top));
  assert.ok(s < v);
  // each estimator's name is explained where it is chosen
  const explained = await page.textContent('.overlays details.explain');
  for (const words of ['model.md §5', 'model.md §6', 'model.md §8', 'Gaussian closure', 'particle']) assert.ok(explained.includes(words), words);
  // without the closure nobody identifies θ, and the sentence says so
  await setChecked('#show-closure', false);
  assert.match(await page.textContent('#sentence'), /^No estimator is consistent with the true θ = 0\.1 here\. The paper's filter is not consistent/);
  assert.equal(await page.isHidden('#why-closure'), true, 'the caption does not explain an estimator that is not drawn');
});

test('on a phone the compact result is in the first viewport after a slider tap', async () => {
  const phone = await phonePage();
  const n = await done(phone);
  await phone.click('#seed'); // a tap in the middle of the slider: another seed
  await settle(phone, n);
  await phone.waitForFunction(() => /consistent|σ off/.test(document.getElementById('compact-sentence').textContent));
  const box = await phone.$eval('#compact', (e) => { const r = e.getBoundingClientRect(); return { top: r.top, bottom: r.bottom, visible: getComputedStyle(e).display !== 'none' }; });
  const seed = await phone.$eval('#seed', (e) => e.getBoundingClientRect().top);
  assert.ok(box.visible && box.top >= 0 && box.bottom <= 844, `the compact result at ${box.top}..${box.bottom}`);
  assert.ok(seed < 844, 'the slider tapped is in view too');
  assert.match(await phone.textContent('#compact-sentence'), /^paper: (✓ consistent|✗ [0-9.]+σ off), (not )?precise · gaussian-closure: (✓ consistent|✗ [0-9.]+σ off), (not )?precise$/);
  await phone.close();
});

test('ticking an estimator runs only that one; unticking runs nothing; the others come from the cache bit for bit', async () => {
  await preset('consistent');
  const before = await page.evaluate(() => window.__demo.thetaHat);
  await setChecked('#show-ekf', true);
  assert.equal(await page.evaluate(() => document.body.dataset.lastRun), 'ekf');
  assert.equal(await page.evaluate(() => window.__demo.tracks), 3);
  assert.equal(await page.evaluate(() => window.__demo.thetaHat), before, 'the paper\'s track is the same run');
  assert.match(await page.textContent('#timing'), /simulation \+ ekf; the other estimators kept from the previous run/);
  await setChecked('#show-ekf', false);
  assert.equal(await page.evaluate(() => document.body.dataset.lastRun), '');
  assert.equal(await page.evaluate(() => window.__demo.tracks), 2);
  // the cached view equals the same view computed in one run (another seed and back: the
  // cache is of the other seed then, so every estimator runs again)
  const seed = await page.inputValue('#seed');
  for (const v of [String(Number(seed) + 1), seed]) {
    const n = await done();
    await page.$eval('#seed', (el, x) => { el.value = x; el.dispatchEvent(new Event('input', { bubbles: true })); }, v);
    await settle(page, n);
  }
  assert.equal(await page.evaluate(() => document.body.dataset.lastRun), 'paper,gaussian-closure');
  assert.equal(await page.evaluate(() => window.__demo.thetaHat), before);
});

test('an estimate far outside its own band is flagged, and does not set the error panels\' scale', async () => {
  await setChecked('#show-pf', true); // Fig. 1: the particle filter's prior has no particle near x = 1000
  const pf = await page.$eval('#verdicts li[data-variant="pf"]', (x) => ({ far: x.dataset.far, z: Number(x.dataset.sigmas), text: x.textContent }));
  assert.equal(pf.far, 'true', pf.text);
  assert.ok(pf.z > 10);
  assert.match(pf.text, /far outside its own band: not to be trusted here — its particles are drawn from the filter's prior/);
  assert.match(await page.textContent('#sentence'), /The particle filter is not consistent \(.*σ away: far outside its own band, not to be trusted\)/);
  const info = await page.evaluate(() => window.__demo.panelInfo);
  const error = info.find((p) => p.component === 0 && p.title.startsWith('estimation error'));
  assert.ok(error.yRange[1] - error.yRange[0] < 1e4, `the x1 error panel spans ${error.yRange}`);
  assert.ok(error.off.some((o) => o.label === 'pf'), 'the particle filter leaves it, with arrows');
});

test('the delay profile has its result and warnings as its caption, axes, and goes stale when the inputs change', async () => {
  await preset('consistent');
  await page.click('#fit-delay');
  await page.waitForSelector('#fit-result[data-estimate]', { timeout: 60000 });
  assert.equal(await page.evaluate(() => document.getElementById('fit-result').parentElement.id), 'profile-figure', 'the result is the profile\'s caption');
  const label = await page.getAttribute('#profile', 'aria-label');
  assert.match(label, /profile log-likelihood of the delay h over 0\.49 to 1\.51/);
  assert.match(await page.textContent('#fit-result'), /Dashed: the 95 % threshold/);
  assert.equal(await page.getAttribute('#profile-figure', 'data-stale'), 'false');
  const n = await done();
  await page.$eval('#seed', (el) => { el.value = '7'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  assert.equal(await page.getAttribute('#profile-figure', 'data-stale'), 'true');
  assert.ok(await page.$eval('#profile-figure', (f) => f.classList.contains('stale-figure')));
});

test('"run 100 seeds" runs in a worker and shows each estimator\'s final estimate against the truth', async () => {
  await preset('consistent');
  await recordPosts();
  await page.click('#many-seeds');
  await page.waitForFunction(() => document.getElementById('seeds-result').dataset.seeds === '100', null, { timeout: 300000 });
  assert.deepEqual((await page.evaluate(() => window.__posted)).filter(([k]) => k === 'seeds'), [['seeds', 100]]);
  const text = await page.textContent('#seeds-result');
  assert.match(text, /^θ = -?[0-9.]+ \(dotted\) over seeds 1\.\.100/);
  for (const v of ['paper', 'gaussian-closure']) assert.match(text, new RegExp(`${v}: median -?[0-9.]+; the truth within its own ±2σ in [0-9]+ of 100 seeds`));
  assert.equal(await page.isHidden('#seeds-figure'), false);
  assert.deepEqual(consoleProblems, []);
});

test('the small things: the timing says nothing before an input, one input-to-paint figure, an empty CSV menu says why, names on every tab stop', async () => {
  assert.equal(await page.textContent('#paint-ms'), '', 'no input yet');
  const n = await done();
  await page.$eval('#seed', (el) => { el.value = '3'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  await page.waitForFunction(() => document.getElementById('paint-ms').textContent);
  assert.match(await page.textContent('#paint-ms'), /^; input to paint \d+ ms$/);
  const unnamed = await page.evaluate(() => [...document.querySelectorAll('[tabindex="0"]')].filter((e) => !e.getAttribute('aria-label')).map((e) => e.className));
  assert.deepEqual(unnamed, []);
  // hats on the letter: x̂1, not x1̂
  await runToml(readFileSync(join(root, 'examples/known-linear.toml'), 'utf8'));
  assert.doesNotMatch(await page.textContent('#verdicts'), /x1\u0302/);
  assert.equal(await page.isHidden('#model-custom'), false, 'a custom scenario is not said to be the paper\'s model');
});
