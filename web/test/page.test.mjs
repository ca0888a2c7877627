// Browser tests of the page's layout, refusals and presets (issue 45), each from a fresh
// page. Needs web/pkg (web/build.sh) and /usr/bin/chromium. Run: cd web && npm test
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { open, web } from './harness.mjs';

let context, base, close;
before(async () => { ({ base, context, close } = await open()); });
after(async () => { await close(); });

const done = (p) => p.evaluate(() => Number(document.body.dataset.done));
const settle = (p, after) => p.waitForFunction((n) => document.body.dataset.busy === 'false' && Number(document.body.dataset.done) > n, after, { timeout: 60000 });

/** A fresh page at `viewport`, at `hash`, loaded (its first scenario drawn or refused). */
async function fresh(viewport, hash = '') {
  const page = await context.newPage();
  const problems = [];
  page.on('pageerror', (e) => problems.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(m.text()); });
  await page.setViewportSize(viewport);
  await page.goto(base + hash, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
  await page.waitForFunction(() => document.body.dataset.busy === 'false');
  page.problems = problems;
  return page;
}

/**
 * The pairs of controls and text blocks whose boxes overlap on screen (by more than 1 px
 * each way), at the page's present scroll: each box clipped to the scrolling boxes it lies
 * in and to the viewport (below a full-width sticky bar, which content scrolls under).
 */
function overlaps(page) {
  return page.evaluate(() => {
    const sel = 'button, input, select, textarea, label, canvas, p, li, h1, h2, figcaption, dt, dd, pre, summary, legend, math, progress, .badge, .value, table';
    const vw = document.documentElement.clientWidth, vh = innerHeight;
    const bar = document.getElementById('compact');
    const barBox = getComputedStyle(bar).display !== 'none' ? bar.getBoundingClientRect() : null;
    const top0 = barBox && barBox.width >= 0.9 * vw && barBox.top <= 1 ? barBox.bottom : 0;
    const clip = (el, r) => {
      let [x0, y0, x1, y1] = [r.left, r.top, r.right, r.bottom];
      for (let a = el.parentElement; a && a !== document.body; a = a.parentElement) {
        const s = getComputedStyle(a);
        if (/(auto|scroll|hidden)/.test(s.overflowX + s.overflowY)) {
          const b = a.getBoundingClientRect();
          [x0, y0, x1, y1] = [Math.max(x0, b.left), Math.max(y0, b.top), Math.min(x1, b.right), Math.min(y1, b.bottom)];
        }
      }
      const inBar = barBox && bar.contains(el);
      return [Math.max(x0, 0), Math.max(y0, inBar ? 0 : top0), Math.min(x1, vw), Math.min(y1, vh)];
    };
    const boxes = [...document.querySelectorAll(sel)]
      .filter((el) => !el.closest('.visually-hidden') && el.checkVisibility({ contentVisibilityAuto: true, visibilityProperty: true, opacityProperty: false }))
      .map((el) => ({ el, r: clip(el, el.getBoundingClientRect()) }))
      .filter(({ r }) => r[2] - r[0] > 1 && r[3] - r[1] > 1);
    const name = (el) => `${el.tagName.toLowerCase()}${el.id ? `#${el.id}` : ''}${el.className && typeof el.className === 'string' ? `.${el.className.split(' ')[0]}` : ''} "${(el.textContent || el.getAttribute('aria-label') || '').trim().slice(0, 40)}"`;
    const out = [];
    for (let i = 0; i < boxes.length; i++) {
      for (let j = i + 1; j < boxes.length; j++) {
        const [a, b] = [boxes[i], boxes[j]];
        if (a.el.contains(b.el) || b.el.contains(a.el)) continue;
        const w = Math.min(a.r[2], b.r[2]) - Math.max(a.r[0], b.r[0]);
        const h = Math.min(a.r[3], b.r[3]) - Math.max(a.r[1], b.r[1]);
        if (w > 1 && h > 1) out.push(`${name(a.el)} × ${name(b.el)} (${w.toFixed(0)}×${h.toFixed(0)} px at ${a.r.map((v) => v.toFixed(0))})`);
      }
    }
    return out;
  });
}

/** Scroll the page (and the controls' own column, where it scrolls) through its height, checking overlaps at each stop. */
async function noOverlapAnywhere(page, what) {
  const { height, vh } = await page.evaluate(() => ({ height: document.documentElement.scrollHeight, vh: innerHeight }));
  for (let y = 0; y < height; y += Math.round(vh / 2)) {
    for (const controls of ['top', 'bottom']) {
      await page.evaluate(([y, c]) => {
        window.scrollTo(0, y);
        const col = document.querySelector('.controls');
        col.scrollTop = c === 'top' ? 0 : col.scrollHeight;
      }, [y, controls]);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const found = await overlaps(page);
      assert.deepEqual(found, [], `${what}, scrolled to ${y} px (controls' column at its ${controls}): overlapping boxes`);
    }
  }
}

const VIEWPORTS = [{ width: 1366, height: 768 }, { width: 1280, height: 720 }, { width: 390, height: 844 }];

test('nothing overlaps: every control and text block at 1366×768, 1280×720 and 390×844, scrolled top to bottom, with the explanations, a refusal and the delay profile shown', async () => {
  for (const viewport of VIEWPORTS) {
    const page = await fresh(viewport);
    const what = `${viewport.width}×${viewport.height}`;
    await page.click('.explain summary');
    await noOverlapAnywhere(page, `${what}, the default view`);
    // a refusal beside its sliders, and the profile figure under the plot
    await page.$eval('#obsnoise', (el) => { el.value = '0.1'; el.dispatchEvent(new Event('input', { bubbles: true })); });
    await page.waitForSelector('#refusal-obsnoise:not([hidden])', { timeout: 60000 });
    await noOverlapAnywhere(page, `${what}, B = 0.1 refused`);
    const n = await done(page);
    await page.$eval('#obsnoise', (el) => { el.value = '1'; el.dispatchEvent(new Event('input', { bubbles: true })); });
    await settle(page, n);
    await page.click('#fit-delay');
    await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
    await noOverlapAnywhere(page, `${what}, with the delay profile`);
    assert.deepEqual(page.problems, []);
    await page.close();
  }
});

test('nothing overlaps at widths from 320 to 2560 px', async () => {
  for (const width of [320, 480, 700, 701, 900, 1099, 1100, 1920, 2560]) {
    const page = await fresh({ width, height: 800 });
    await noOverlapAnywhere(page, `${width}×800`);
    const wide = await page.evaluate(() => document.documentElement.scrollWidth);
    assert.ok(wide <= width, `${width} px: the page is ${wide} px wide`);
    await page.close();
  }
});

test('every button is clicked by its own box: what lies at its centre is the button, and the click lands on it', async () => {
  for (const viewport of VIEWPORTS) {
    const page = await fresh(viewport);
    const ids = await page.evaluate(() => [...document.querySelectorAll('button')].filter((b) => !b.closest('[hidden]') && b.getClientRects().length).map((b, i) => { b.dataset.probe = String(i); return String(i); }));
    assert.ok(ids.length >= 12, `${ids.length} buttons`);
    // record each click's target and keep it from acting (the test is of where it lands)
    await page.evaluate(() => { window.__clicked = []; addEventListener('click', (e) => { window.__clicked.push(e.target.closest('button')?.dataset.probe ?? null); e.stopPropagation(); e.preventDefault(); }, true); });
    for (const id of ids) {
      const b = page.locator(`button[data-probe="${id}"]`);
      await b.evaluate((el) => el.scrollIntoView({ block: 'center' }));
      const box = await b.boundingBox();
      const [x, y] = [box.x + box.width / 2, box.y + box.height / 2];
      const hit = await page.evaluate(([x, y]) => document.elementFromPoint(x, y)?.closest('button')?.dataset.probe ?? null, [x, y]);
      const label = await b.textContent();
      assert.equal(hit, id, `${viewport.width}×${viewport.height}: "${label}" is covered at its centre`);
      await page.mouse.click(x, y);
      const last = await page.evaluate(() => window.__clicked.at(-1));
      assert.equal(last, id, `${viewport.width}×${viewport.height}: a click on "${label}" landed elsewhere`);
    }
    await page.close();
  }
});

test('a refusal is beside the slider that caused it, with the values that run shaded apart; a link to a refused view says so; no stale timing', async () => {
  // the link of the issue: B = 0.1 with P₀ = 100 cannot run (dt · P₀ / B² = 10 > 1)
  const page = await fresh({ width: 1366, height: 768 }, '#preset=fig1&obsnoise=0.1');
  await page.waitForSelector('#refusal-obsnoise:not([hidden])', { timeout: 60000 });
  const note = await page.textContent('#refusal-obsnoise');
  assert.match(note, /^observation noise B = 0\.1 does not run: the filter's first step would push its variance below zero: dt · P₀ · S = 10 must be at most 1/, note);
  assert.match(note, /It runs for observation noise B from 0\.4 to 3 \(the shaded values do not\)\.$/, note);
  assert.doesNotMatch(note, /--|run\.dt|filter\.p0/, 'the page\'s words');
  // beside it: just under the slider's row, across the same column
  const [slider, box] = await page.evaluate(() => ['obsnoise', 'refusal-obsnoise'].map((id) => { const r = (id === 'obsnoise' ? document.getElementById(id).closest('label') : document.getElementById(id)).getBoundingClientRect(); return { top: r.top, bottom: r.bottom, left: r.left, right: r.right }; }));
  assert.ok(box.top >= slider.bottom - 1 && box.top - slider.bottom < 12, `the note at ${box.top}, the slider's row ends at ${slider.bottom}`);
  assert.ok(box.left < slider.right && box.right > slider.left);
  // the values that cannot run, shaded on the slider; P₀'s too (it runs up to B²/dt = 10)
  assert.equal(await page.getAttribute('#obsnoise', 'data-refused'), '0.1..0.3');
  assert.equal(await page.getAttribute('#prior', 'data-refused'), '10.25..100');
  assert.match(await page.$eval('#obsnoise', (e) => e.nextElementSibling.style.backgroundImage), /linear-gradient/);
  assert.match(await page.textContent('#refusal-prior'), /it runs for prior variance P₀ from 0\.25 to 10/);
  // the seed (no value of which runs it) is not blamed
  assert.equal(await page.isHidden('#refusal-seed'), true);
  assert.equal(await page.getAttribute('#seed', 'data-refused') ?? '', '');
  // the result box says it did not run; no timing of a run that did not happen
  assert.match(await page.textContent('#sentence'), /^Not run: the filter's first step/);
  assert.equal(await page.textContent('#timing'), 'not run');
  assert.equal(await page.textContent('#paint-ms'), '');
  // back to a value that runs: the note goes, and the input-to-paint is of this input
  const n = await done(page);
  const t0 = await page.evaluate(() => performance.now());
  await page.$eval('#obsnoise', (el) => { el.value = '1'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  await page.waitForFunction(() => document.getElementById('timing').dataset.inputToPaint);
  const [paint, t1] = await page.evaluate(() => [Number(document.getElementById('timing').dataset.inputToPaint), performance.now()]);
  assert.ok(paint <= t1 - t0, `input to paint ${paint} ms, but the input was ${t1 - t0} ms ago`);
  assert.equal(await page.isHidden('#refusal-obsnoise'), true);
  assert.match(await page.textContent('#sentence'), /consistent/);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('an estimator refused alone (the EKF over the page\'s budget on Fig. 1) says so beside its box; the plot stays; the delay values it would run at are shaded', async () => {
  const page = await fresh({ width: 1366, height: 768 });
  const n = await done(page);
  await page.setChecked('#show-ekf', true);
  await settle(page, n);
  const note = page.locator('.refusal[data-refusal-for="ekf"]');
  assert.equal(await note.isVisible(), true);
  assert.match(await note.textContent(), /^not run in the page: the delay is 5000 steps/);
  const [label, box] = await page.evaluate(() => [document.getElementById('show-ekf').closest('label'), document.querySelector('.refusal[data-refusal-for="ekf"]')].map((e) => { const r = e.getBoundingClientRect(); return { top: r.top, bottom: r.bottom }; }));
  assert.ok(box.top >= label.bottom - 1 && box.top - label.bottom < 12, 'just under the EKF box');
  // the run of the others stands, not dimmed; the verdict list says why the EKF is absent
  assert.equal(await page.evaluate(() => document.querySelector('.plot').classList.contains('stale')), false);
  assert.match(await page.textContent('#verdicts li[data-variant="ekf"]'), /not run in the page/);
  assert.match(await page.textContent('#sentence'), /Gaussian-closure filter is consistent/);
  await page.waitForFunction(() => document.getElementById('delay').dataset.refused);
  assert.equal(await page.getAttribute('#delay', 'data-refused'), '1..5');
  // the controls speak the page's words: no command-line flag in them (the estimators' helps included)
  assert.doesNotMatch(await page.textContent('.controls'), /--[a-z]/);
  assert.deepEqual(page.problems, []);
  await page.close();
});

test('the dead-time preset is examples/dead-time.toml, and its fit profiles the input\'s dead time: τ̂ within its interval around 1.55', async () => {
  const page = await fresh({ width: 1366, height: 768 });
  let n = await done(page);
  await page.click('[data-preset="deadtime"]');
  await settle(page, n);
  // the text area follows the inputs once they pause (150 ms): the file, byte for byte
  const file = readFileSync(join(web, '..', 'examples', 'dead-time.toml'), 'utf8');
  await page.waitForFunction((f) => document.getElementById('toml').value === f, file, { timeout: 10000 });
  assert.match(await page.textContent('#title'), /dead time τ/);
  assert.equal(await page.isVisible('#model-deadtime'), true);
  assert.equal(await page.isHidden('#model-paper'), true);
  // its sliders are its own: τ, σ_v and the seed; the paper's θ, h, b, B, P₀ are not shown
  for (const id of ['tau', 'sigmav', 'seed']) assert.equal(await page.isVisible(`#${id}`), true, id);
  for (const id of ['theta', 'delay', 'bnoise', 'obsnoise', 'prior']) assert.equal(await page.isHidden(`#${id}`), true, id);
  assert.equal(await page.textContent('#fit-delay'), 'fit the dead time');
  await page.click('#fit-delay');
  await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
  const d = await page.evaluate(() => ({ ...document.getElementById('fit-result').dataset }));
  assert.equal(d.kind, 'input', 'the dead time is profiled, not the unused state delay');
  const [est, lo, hi] = [d.estimate, d.lower, d.upper].map(Number);
  assert.ok(lo <= est && est <= hi, `τ̂ = ${est} in [${lo}, ${hi}]`);
  assert.ok(lo <= 1.55 && 1.55 <= hi, `the interval [${lo}, ${hi}] holds the true τ = 1.55`);
  assert.ok(hi - lo < 0.5, `a located dead time: [${lo}, ${hi}]`);
  const text = await page.textContent('#fit-result');
  assert.match(text, /^τ̂ = 1\.[0-9]+, 95 % interval \[[0-9.]+, [0-9.]+\], true τ = 1\.55 \(ekf likelihood/);
  assert.doesNotMatch(text, /--[a-z]|not identified, true h/);
  // a slider of its own moves the dead time the record is simulated with
  n = await done(page);
  await page.$eval('#tau', (el) => { el.value = '2'; el.dispatchEvent(new Event('input', { bubbles: true })); });
  await settle(page, n);
  await page.waitForFunction(() => /input_delay = 2\.0/.test(document.getElementById('toml').value) && /tau=2/.test(location.hash), null, { timeout: 10000 });
  assert.deepEqual(page.problems, []);
  await page.close();
});

/** Width and height of a PNG, from its header. */
function pngSize(bytes) {
  assert.equal(bytes.subarray(1, 4).toString(), 'PNG');
  return [bytes.readUInt32BE(16), bytes.readUInt32BE(20)];
}

/** The PNG a click on `selector` downloads: its width and height. */
async function downloaded(page, selector) {
  const [d] = await Promise.all([page.waitForEvent('download'), page.click(selector)]);
  const chunks = [];
  for await (const c of await d.createReadStream()) chunks.push(c);
  return pngSize(Buffer.concat(chunks));
}

test('a phone at 3× density: the plot within the first two screens, the sparkline with axes, every figure drawn at the pixel ratio and following its width, each exported at 2×', async () => {
  const phone = await open({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 3, hasTouch: true, isMobile: true });
  try {
    const page = await phone.context.newPage();
    await page.goto(phone.base, { waitUntil: 'load' });
    await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
    await page.waitForFunction(() => document.body.dataset.busy === 'false');
    const at = await page.evaluate(() => ({ dpr: devicePixelRatio, plot: document.getElementById('plot').getBoundingClientRect().top + scrollY, vh: innerHeight }));
    assert.equal(at.dpr, 3);
    assert.ok(at.plot < 2 * at.vh, `the plot starts ${at.plot} px down, ${(at.plot / at.vh).toFixed(2)} screens`);
    await page.waitForFunction(() => document.getElementById('compact-spark').dataset.axes);
    assert.match(await page.getAttribute('#compact-spark', 'data-axes'), /^-?[0-9.e+-]+\.\.-?[0-9.e+-]+ over t 0\.\.10$/);
    // the profile figure: at the pixel ratio, as wide as the page lets it be
    await page.click('#fit-delay');
    await page.waitForSelector('#fit-result[data-estimate]', { timeout: 120000 });
    const bitmap = (id) => page.$eval(id, (c) => ({ w: c.width, h: c.height, cw: c.clientWidth, ch: c.clientHeight }));
    for (const id of ['#plot', '#compact-spark', '#profile']) {
      const b = await bitmap(id);
      assert.ok(Math.abs(b.w - 3 * b.cw) <= 3 && Math.abs(b.h - 3 * b.ch) <= 3, `${id}: ${b.w}×${b.h} device pixels for ${b.cw}×${b.ch} CSS pixels`);
      assert.ok(b.cw <= 390, `${id} fits the phone (${b.cw} px)`);
    }
    const narrow = await bitmap('#profile');
    // exports at twice the size on the page, whatever the screen's density
    const [pw, ph] = await downloaded(page, '.figure-png[data-figure="profile"]');
    assert.deepEqual([pw, ph], [2 * narrow.cw, 2 * narrow.ch]);
    const [w, h] = await downloaded(page, '#download-png');
    const plot = await bitmap('#plot');
    assert.equal(w, 2 * plot.cw);
    assert.ok(h > 2 * plot.ch, 'the plot\'s PNG has its footer line too');
    // wider: the figure follows its width
    await page.setViewportSize({ width: 1366, height: 768 });
    await page.waitForFunction((w) => document.getElementById('profile').clientWidth > 2 * w && document.getElementById('profile').width === 3 * document.getElementById('profile').clientWidth, narrow.cw);
    await page.close();
  } finally {
    await phone.close();
  }
});

test('the θ panel marks t = h, where the delayed state starts to be the system\'s own', async () => {
  const page = await fresh({ width: 1366, height: 768 });
  const marks = await page.evaluate(() => window.__demo.panelInfo[0].marks);
  assert.deepEqual(marks, [{ t: 5, label: 't = h' }]);
  let n = await done(page);
  await page.click('[data-preset="deadtime"]');
  await settle(page, n);
  assert.deepEqual(await page.evaluate(() => window.__demo.panelInfo[0].marks), [], 'no delayed state: nothing to mark');
  await page.close();
});

test('while it loads, a bar counts the module\'s bytes, and the first result moves nothing (the space is kept)', async () => {
  for (const viewport of [{ width: 1366, height: 768 }, { width: 390, height: 844 }]) {
    const page = await context.newPage();
    await page.setViewportSize(viewport);
    await page.addInitScript(() => {
      window.__shift = 0;
      window.__moved = [];
      new PerformanceObserver((l) => {
        for (const e of l.getEntries()) {
          if (e.hadRecentInput) continue;
          window.__shift += e.value;
          window.__moved.push(...e.sources.map((x) => `${x.node?.nodeName}${x.node?.id ? `#${x.node.id}` : ''} y ${x.previousRect.y.toFixed(0)} → ${x.currentRect.y.toFixed(0)}`));
        }
      }).observe({ type: 'layout-shift', buffered: true });
    });
    await page.goto(base, { waitUntil: 'load' });
    await page.waitForSelector('body[data-ready="true"]', { timeout: 60000 });
    assert.equal(await page.$eval('#load-progress', (p) => p.value), 1, 'every byte of the module counted');
    assert.equal(await page.isHidden('#loading'), true);
    await page.waitForTimeout(300);
    const [shift, moved] = await page.evaluate(() => [window.__shift, window.__moved]);
    // before the space was kept: 0.063 (desktop); a shift under 0.05 is "good" by Web Vitals' measure, 0.1 their limit
    assert.ok(shift < 0.05, `${viewport.width}×${viewport.height}: cumulative layout shift ${shift.toFixed(3)}: ${moved.join('; ')}`);
    await page.close();
  }
});

test('the cross-covariance against its bound, on a log axis, linked to the θ panel by one time cursor with the values at it', async () => {
  const page = await fresh({ width: 1366, height: 768 });
  const info = await page.evaluate(() => window.__demo.panelInfo);
  const bound = info.find((p) => p.component === 'bound');
  assert.ok(bound, 'a panel of |P(t,t−h)| against its bound');
  assert.deepEqual(bound.series, ['bound', 'paper', 'gaussian-closure']);
  assert.deepEqual(bound.marks, [{ t: 5, label: 't = h' }]);
  assert.equal(info.indexOf(bound), 1, 'right under the θ panel');
  // the paper's ratio ends orders of magnitude above the bound (log₁₀ > 3), the closure's at or below it
  assert.ok(bound.yRange[1] > 3, `the panel reaches ${bound.yRange[1]}`);
  // hovering the plot at t ≈ 8: one line through every panel, the values of θ and of the ratio there
  const box = await page.$eval('#plot', (c) => { const r = c.getBoundingClientRect(); return { x: r.x, y: r.y, w: r.width }; });
  const first = await page.evaluate(() => window.__demo.panelInfo.length);
  assert.ok(first >= 4);
  await page.$eval('#plot', (c) => c.scrollIntoView({ block: 'start' }));
  const at = await page.$eval('#plot', (c) => { const r = c.getBoundingClientRect(); return { x: r.x, y: r.y }; });
  // the data box spans PAD.left = 78 to width − 24 (plot.js): t = 8 of 0..10
  await page.mouse.move(at.x + 78 + 0.8 * (box.w - 78 - 24), at.y + 120);
  await page.waitForSelector('#cursor-values:not([hidden])');
  const t = Number(await page.getAttribute('#cursor-values', 'data-t'));
  assert.ok(Math.abs(t - 8) < 0.05, `the cursor at t = ${t}`);
  const text = await page.textContent('#cursor-values');
  assert.match(text, /^t = 8(\.\d+)?\nθ:\n  true θ = 0\.1: 0\.1\n  paper: -?[0-9.e+-]+ ± [0-9.e+-]+ \(2σ\)\n  gaussian-closure: -?[0-9.e+-]+ ± [0-9.e+-]+ \(2σ\)\nratio to the bound:\n  the bound \(ratio 1\): 1\n  paper: [0-9.e+-]+\n  gaussian-closure: [0-9.e+-]+$/, text);
  const ratio = Number(/ratio to the bound:\n.*\n  paper: ([0-9.e+-]+)/.exec(text)[1]);
  assert.ok(ratio > 10, `the paper's cross-covariance at t = 8: ${ratio} × its bound`);
  const line = await page.$eval('#cursor', (e) => ({ h: e.getBoundingClientRect().height, plot: document.getElementById('plot').getBoundingClientRect().height }));
  assert.ok(Math.abs(line.h - line.plot) <= 2, 'the cursor runs through every panel');
  await page.mouse.move(5, 5);
  assert.equal(await page.isHidden('#cursor'), true);
  await page.close();
});
