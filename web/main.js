// The demo: sliders (or a typed scenario) -> a TOML scenario (the CLI's schema) -> a run in
// a Web Worker (jobs.js: latest request only, cancellable) -> plot, verdicts, table.
import { drawPanels, SvgContext } from './plot.js';
import { Latest } from './jobs.js';

const PRESETS = {
  fig1: { theta: 0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  fig2: { theta: -0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  consistent: { theta: -0.5, delay: 1, bnoise: 1, obsnoise: 1, prior: 1, seed: 11, x0: [1, -0.5], m0: 0, horizon: 20, dt: 0.005, q: 0.01, paperPrior: false },
};
// Okabe–Ito colours, and a dash per estimator: no curve depends on colour alone.
const STYLE = {
  truth: { color: '#000000', width: 2.4, dash: [] },
  paper: { color: '#0072B2', dash: [], band: 'rgba(0,114,178,0.07)' },
  'gaussian-closure': { color: '#009E73', dash: [9, 4], band: 'rgba(0,158,115,0.07)' },
  'paper-held-ptd': { color: '#E69F00', dash: [2, 3, 8, 3], band: 'rgba(230,159,0,0.07)' },
  ekf: { color: '#CC79A7', dash: [2, 3], band: 'rgba(204,121,167,0.07)' },
  pf: { color: '#D55E00', dash: [14, 4], band: 'rgba(213,94,0,0.07)' },
};
const SLIDERS = ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'];
const CHECKS = { closure: 'show-closure', held: 'show-held', ekf: 'show-ekf', pf: 'show-pf', full: 'full-range' };
const POINTS = 1500;

const $ = (id) => document.getElementById(id);
let presetName = 'fig1';
let custom = false;
let lastRun = null;
let anim = null;
let runs, fits, exports;

// A number in TOML: always with a decimal point or exponent (shortest round-trip otherwise).
const num = (x) => (Number.isInteger(x) ? x.toFixed(1) : String(x));
const vec = (v) => `[${v.map(num).join(', ')}]`;
const mat = (m) => `[${m.map(vec).join(', ')}]`;

function sliderState() {
  const s = { ...PRESETS[presetName] };
  for (const id of SLIDERS) s[id] = Number($(id).value);
  return s;
}

/** The scenario the sliders describe, in the CLI's schema. */
export function scenarioToml(s) {
  const p = s.prior;
  const p0 = s.paperPrior ? [[p, p / 10, 0], [p / 10, p, 0], [0, 0, p]] : [[p, 0, 0], [0, p, 0], [0, 0, p / 4]];
  return `# dx1 = x2 dt, dx2 = theta x2(t-h) dt + b dW1, dy = x1 dt + B dW2, dtheta = sqrt(q) dW3
[model]
delay   = ${num(s.delay)}
a0      = [0.0, 0.0]
a       = [[0.0, 1.0], [0.0, 0.0]]
a_delay = [[0.0, 0.0], [0.0, "theta"]]
b       = [[0.0], [${num(s.bnoise)}]]

[observation]
a0 = [0.0]
a  = [[1.0, 0.0]]
b  = [[${num(s.obsnoise)}]]

[parameters.theta]
intensity = ${num(s.q)}

[truth]
x0         = ${vec(s.x0)}
history    = ${vec(s.x0)}
parameters = { theta = ${num(s.theta)} }

[filter]
m0                = ${vec([s.m0, s.m0, 0])}
history           = ${vec([s.m0, s.m0, 0])}
p0                = ${mat(p0)}
cross_covariance0 = ${mat(p0)}

[run]
t0      = 0.0
horizon = ${num(s.horizon)}
dt      = ${num(s.dt)}
seed    = ${s.seed}
`;
}

function estimators() {
  const v = ['paper'];
  if ($('show-closure').checked) v.push('gaussian-closure');
  if ($('show-held').checked) v.push('paper-held-ptd');
  if ($('show-ekf').checked) v.push('ekf');
  if ($('show-pf').checked) v.push('pf');
  return v;
}

// ---- what is shown -------------------------------------------------------------------

/** The components the identification panels show: every parameter, or the first state when there is none. */
function identified(data) {
  const idx = [];
  for (let i = data.n; i < data.names.length; i++) idx.push(i);
  return idx.length ? idx : [0];
}

/** Display name and true value (parameter) or true final value (state) of component i. */
function component(data, i) {
  const name = data.names[i];
  const sym = name === 'theta' ? 'θ' : name;
  const truth = i >= data.n ? data.params[i - data.n] : data.truth[i][data.truth[i].length - 1];
  return { name, sym, truth, isParameter: i >= data.n };
}

/** An estimator's name on the page: the EKF is the exact Kalman filter when nothing is unknown. */
function label(data, variant) {
  return variant === 'ekf' && data.params.length === 0 ? 'exact Kalman filter (ekf)' : variant;
}

/** Whether a track is drawn: it ran (to the end, or to where it diverged). */
const drawn = (tr) => !tr.error || tr.divergedAt != null;

/** Each estimator's final value of component i against the truth. */
function verdicts(data, i) {
  const c = component(data, i);
  return data.tracks.map((tr) => {
    if (tr.divergedAt != null) return { tr, refused: `diverged at t = ${tr.divergedText}; its curves end there (×). ${tr.error}`, diverged: tr.divergedText };
    if (tr.error) return { tr, refused: tr.error };
    const [est, sd] = [tr.final[i], tr.finalSd[i]];
    const z = Math.abs(est - c.truth) / sd;
    return { tr, est, sd, z, consistent: Number.isFinite(z) ? z <= 2 : null };
  });
}

/** The θ panel's range: the truth ± 4σ of the best consistent estimate (or of the sharpest one). */
function autoRange(data, i) {
  const c = component(data, i);
  const vs = verdicts(data, i).filter((v) => !v.refused && Number.isFinite(v.sd) && v.sd > 0);
  if (!vs.length) return undefined;
  const pool = vs.some((v) => v.consistent) ? vs.filter((v) => v.consistent) : vs;
  const best = pool.reduce((a, b) => (b.sd < a.sd ? b : a));
  const half = Math.max(4 * best.sd, 1.25 * Math.abs(best.est - c.truth), 0.05 * Math.max(1, Math.abs(c.truth)));
  return { range: [c.truth - half, c.truth + half], best: best.tr.variant };
}

function panelsFor(data) {
  const full = $('full-range').checked;
  const panels = identified(data).map((i) => {
    const c = component(data, i);
    const series = [{ id: 'truth', t: data.t, y: data.truth[i], ...STYLE.truth, label: c.isParameter ? `true ${c.sym} = ${c.truth}` : `true ${c.sym}` }];
    for (const tr of data.tracks) {
      if (!drawn(tr)) continue;
      const st = STYLE[tr.variant];
      series.push({ id: tr.variant, t: data.t, y: tr.m[i], band: tr.sd[i].map((s) => 2 * s), color: st.color, dash: st.dash, bandColor: st.band, mark: tr.divergedAt, label: `${label(data, tr.variant)} ± 2σ${tr.divergedAt != null ? ` (diverged at t = ${tr.divergedText})` : ''}` });
    }
    const auto = c.isParameter && !full ? autoRange(data, i) : undefined;
    const title = c.isParameter
      ? `estimate of ${c.sym}(t) by each filter, against the true ${c.sym}${auto ? ` (scaled to the truth ± 4σ of ${label(data, auto.best)})` : ' (full range)'}`
      : `estimate of ${c.sym}(t) (the scenario has no unknown parameter)`;
    return { title, yLabel: c.sym, series, yRange: auto?.range, best: auto?.best, component: i };
  });
  for (let i = 0; i < data.n; i++) {
    panels.push({
      title: `estimation error ${data.names[i]} − m_${data.names[i]} (± 2σ of each filter)`,
      yLabel: `${data.names[i]} − m`,
      series: data.tracks.filter(drawn).map((tr) => {
        const st = STYLE[tr.variant];
        return { id: tr.variant, t: data.t, y: data.truth[i].map((v, k) => v - tr.m[i][k]), band: tr.sd[i].map((s) => 2 * s), color: st.color, dash: st.dash, bandColor: st.band, mark: tr.divergedAt, label: label(data, tr.variant) };
      }),
      component: i,
    });
  }
  return panels;
}

function panelHeight() {
  return Math.max(180, Math.min(260, Math.round(($('plot').clientWidth || 900) * 0.3)));
}

function show(data, tMax = Infinity) {
  const panels = panelsFor(data);
  const info = drawPanels($('plot'), panels, [data.t[0], data.t[data.t.length - 1]], tMax, { panelHeight: panelHeight() });
  // the caption explains the paper's excursion on the paper's presets (its numbers are theirs)
  const paperOff = info[0].off.some((o) => o.label === 'paper');
  $('why-off').hidden = !(paperOff && !custom && presetName.startsWith('fig'));
  $('scale-note').hidden = !panels[0].yRange;
  const first = identified(data)[0];
  window.__demo = {
    truthTheta: component(data, first).truth,
    thetaHat: data.tracks[0].final[first],
    tracks: data.tracks.length,
    ms: data.ms,
    panels: panels.length,
    panelInfo: info.map((p, k) => ({ title: panels[k].title, yRange: p.yRange, off: p.off, component: panels[k].component, series: panels[k].series.map((s) => s.id) })),
    panelHeight: panelHeight(),
  };
  // the best estimate's last fifth on the first panel (the test of "converging within the panel")
  const tr = data.tracks.find((x) => x.variant === panels[0].best);
  if (tr) window.__demo.tail = Array.from(tr.m[first].slice(Math.floor(0.8 * data.t.length)));
  return info;
}

function describe(data, info) {
  const parts = identified(data).map((i, k) => {
    const c = component(data, i);
    const off = new Map(info[k].off.map((o) => [o.label, o]));
    const each = verdicts(data, i).filter((v) => !v.refused).map((v) => `${label(data, v.tr.variant)} ends at ${v.est.toPrecision(3)} ± ${v.sd.toPrecision(2)}${off.get(v.tr.variant)?.endsOff ? ' (off the panel)' : ''}`);
    return `Estimates of ${c.sym} for t from ${data.t[0]} to ${data.t[data.t.length - 1]}: true ${c.sym} ${c.truth.toPrecision(3)}; ${each.join('; ')}.`;
  });
  parts.push(`Below: the estimation error of ${data.names.slice(0, data.n).join(', ')} for each filter. The table after the plot lists the values.`);
  $('plot').setAttribute('aria-label', parts.join(' '));
}

function table(data) {
  const ids = identified(data);
  const tracks = data.tracks.filter((tr) => !tr.error);
  const head = ['t', ...ids.flatMap((i) => [`true ${component(data, i).sym}`, ...tracks.flatMap((tr) => [`${label(data, tr.variant)} ${component(data, i).sym}̂`, '2σ'])])];
  const n = data.t.length;
  const rows = [];
  for (let r = 0; r <= 20; r++) {
    const k = Math.round((r / 20) * (n - 1));
    rows.push([data.t[k], ...ids.flatMap((i) => [data.truth[i][k], ...tracks.flatMap((tr) => [tr.m[i][k], 2 * tr.sd[i][k]])])]);
  }
  const cell = (v) => (Number.isFinite(v) ? Number(v.toPrecision(4)) : '–');
  $('data-table').innerHTML = `<thead><tr>${head.map((h) => `<th scope="col">${h}</th>`).join('')}</tr></thead><tbody>${rows.map((r) => `<tr>${r.map((v, j) => (j ? `<td>${cell(v)}</td>` : `<th scope="row">${cell(v)}</th>`)).join('')}</tr>`).join('')}</tbody>`;
}

function readout(data) {
  const ids = identified(data);
  const p = ids[0];
  const c = component(data, p);
  const paper = data.tracks[0];
  const th = paper.final[p];
  const stopped = paper.divergedAt != null ? `diverged at t = ${paper.divergedText}` : paper.error ? 'not run' : null;
  $('theta-hat').textContent = stopped ?? th.toPrecision(6);
  $('theta-hat').dataset.value = String(th);
  $('theta-sd').textContent = stopped ? '–' : paper.finalSd[p].toPrecision(3);
  $('theta-err').textContent = stopped ? '–' : (th - c.truth).toPrecision(4);
  $('hat-name').textContent = `${c.sym}̂(T)`;
  $('err-name').textContent = `${c.sym}̂(T) − ${c.sym}${c.isParameter ? '' : '(T)'}`;
  // a verdict per estimator and identified component: how many of its own σ the truth is away
  const items = ids.flatMap((i) => {
    const ci = component(data, i);
    return verdicts(data, i).map((v) => {
      const name = label(data, v.tr.variant);
      if (v.diverged) return `<li data-variant="${v.tr.variant}" data-diverged="${v.diverged}">${name}: ${v.refused}</li>`;
      if (v.refused) return `<li data-variant="${v.tr.variant}" data-refused="true">${name}: ${v.refused}</li>`;
      const verdict = v.consistent === null ? 'no verdict (no variance)' : v.consistent ? 'consistent with the truth' : `not consistent: the truth is outside its ±2σ${ci.isParameter ? ' (not identified)' : ''}`;
      return `<li data-variant="${v.tr.variant}" data-component="${ci.name}" data-sigmas="${v.z}" data-consistent="${v.consistent}">${name}: ${ci.sym}̂(T) = ${v.est.toPrecision(3)} ± ${v.sd.toPrecision(2)}, ${v.z.toFixed(1)}σ from the truth ${ci.truth.toPrecision(3)} — ${verdict}</li>`;
    });
  });
  $('verdicts').innerHTML = items.join('');
  const ms = data.ms;
  $('timing').textContent = `computed in ${ms.toFixed(1)} ms in a worker (${data.steps} steps of dt = ${data.dt}, simulation + ${data.tracks.length} estimator${data.tracks.length > 1 ? 's' : ''})`;
  $('timing').dataset.ms = String(ms);
  $('timing').dataset.steps = String(data.steps);
  // the one live region: a sentence per finished run, after the inputs settle
  clearTimeout(readout.timer);
  readout.timer = setTimeout(() => {
    const vs = verdicts(data, p).filter((v) => !v.refused);
    $('announce').textContent = vs.map((v) => `${label(data, v.tr.variant)}: ${c.sym} hat ${v.est.toPrecision(2)}, ${v.consistent ? 'consistent' : 'not consistent'}`).join('; ');
  }, 700);
  $('ekf-label').textContent = data.params.length === 0
    ? 'exact Kalman filter (the delay-augmented EKF: exact when nothing is unknown)'
    : 'delay-augmented EKF (reference; costly for long delays)';
  const options = data.tracks.filter((tr) => !tr.error).map((tr) => tr.variant);
  const sel = $('csv-estimator');
  const keep = sel.value;
  sel.innerHTML = options.map((v) => `<option value="${v}">${label(data, v)}</option>`).join('');
  if (options.includes(keep)) sel.value = keep;
}

// ---- running -------------------------------------------------------------------------

/** The scenario on screen: the typed one, or the sliders'. */
function currentToml() {
  return custom ? $('toml').value : scenarioToml(sliderState());
}

// The text area and the URL hash follow the inputs when a run finishes or the inputs pause
// (150 ms): rewriting them on every input event of a drag costs the main thread layout
// and a same-document navigation each (measured in a trace: 10-20 ms per event).
let writeTimer = 0;
function writeLater() {
  clearTimeout(writeTimer);
  writeTimer = setTimeout(flushWrites, 150);
}
function flushWrites() {
  clearTimeout(writeTimer);
  if (!custom) {
    const toml = scenarioToml(sliderState());
    if ($('toml').value !== toml) $('toml').value = toml;
  }
  writeHash();
}

function showError(message) {
  $('error').hidden = !message;
  $('error').textContent = message ?? '';
  $('status').textContent = message ? 'the scenario did not run: the error is under "run this scenario"' : '';
  if (message) $('announce').textContent = `error: ${message.split('\n')[0]}`;
}

let inputAt = 0;
let progressTimer = 0;
async function schedule() {
  for (const id of SLIDERS) $(id).nextElementSibling.textContent = $(id).value;
  writeLater();
  const toml = currentToml();
  inputAt = inputAt || performance.now();
  document.body.dataset.busy = 'true';
  $('plot').closest('.plot').classList.add('stale');
  clearTimeout(progressTimer);
  progressTimer = setTimeout(() => { $('progress').hidden = false; $('cancel').hidden = false; }, 150);
  let data;
  try {
    data = await runs.request({ kind: 'run', toml, estimators: estimators().join(','), points: POINTS });
  } catch (e) {
    finishRun();
    showError(String(e.message ?? e));
    $('plot').closest('.plot').classList.add('stale'); // the plot is of an earlier scenario
    return;
  }
  if (!data) return; // superseded by a later input, or cancelled
  done += 1;
  flushWrites();
  finishRun();
  showError(null);
  lastRun = data;
  const drawStart = performance.now();
  readout(data);
  const info = show(data);
  $('timing').dataset.renderMs = String(performance.now() - drawStart);
  // the text alternative and the table in a task of their own, off the input-to-paint path
  setTimeout(() => { if (lastRun === data) { describe(data, info); table(data); } });
  const from = inputAt;
  inputAt = 0;
  requestAnimationFrame(() => setTimeout(() => {
    const ms = performance.now() - from;
    $('timing').dataset.inputToPaint = String(ms);
    $('timing').textContent += `; input to paint ${ms.toFixed(0)} ms`;
  }));
}

let done = 0;
function finishRun() {
  document.body.dataset.busy = String(runs.busy);
  document.body.dataset.done = String(done);
  clearTimeout(progressTimer);
  $('progress').hidden = true;
  $('cancel').hidden = true;
  $('progress').value = 0;
  $('plot').closest('.plot').classList.remove('stale');
}

function setCustom(on) {
  custom = on;
  $('custom-badge').hidden = !on;
  document.querySelector('.controls').classList.toggle('custom', on);
  for (const id of SLIDERS) $(id).disabled = on;
  document.querySelectorAll('[data-preset]').forEach((b) => b.classList.toggle('active', !on && b.dataset.preset === presetName));
}

function applyPreset(name, values = PRESETS[name]) {
  presetName = name;
  for (const id of SLIDERS) $(id).value = values[id] ?? PRESETS[name][id];
  setCustom(false);
  schedule();
}

// ---- the URL hash: a link reproduces the view ---------------------------------------

const b64 = { enc: (s) => btoa(String.fromCharCode(...new TextEncoder().encode(s))).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, ''), dec: (s) => new TextDecoder().decode(Uint8Array.from(atob(s.replace(/-/g, '+').replace(/_/g, '/')), (c) => c.charCodeAt(0))) };

function writeHash() {
  const h = new URLSearchParams();
  if (custom) h.set('toml', b64.enc($('toml').value));
  else {
    h.set('preset', presetName);
    for (const id of SLIDERS) h.set(id, $(id).value);
  }
  for (const [k, id] of Object.entries(CHECKS)) h.set(k, $(id).checked ? '1' : '0');
  history.replaceState(null, '', `#${h}`);
}

/** The view in the URL hash, if there is one; true when it was applied. */
function readHash() {
  const h = new URLSearchParams(location.hash.slice(1));
  if (![...h.keys()].length) return false;
  for (const [k, id] of Object.entries(CHECKS)) if (h.has(k)) $(id).checked = h.get(k) === '1';
  if (h.has('toml')) {
    try { $('toml').value = b64.dec(h.get('toml')); } catch { return false; }
    setCustom(true);
    schedule();
    return true;
  }
  const name = PRESETS[h.get('preset')] ? h.get('preset') : 'fig1';
  const values = {};
  for (const id of SLIDERS) if (h.has(id) && Number.isFinite(Number(h.get(id)))) values[id] = Number(h.get(id));
  applyPreset(name, { ...PRESETS[name], ...values });
  return true;
}

// ---- play, fit, export ---------------------------------------------------------------

function play() {
  if (!lastRun) return;
  cancelAnimationFrame(anim);
  const start = performance.now();
  const [t0, t1] = [lastRun.t[0], lastRun.t[lastRun.t.length - 1]];
  const frame = (now) => {
    const f = Math.min(1, (now - start) / 4000);
    show(lastRun, t0 + f * (t1 - t0));
    if (f < 1) anim = requestAnimationFrame(frame);
  };
  anim = requestAnimationFrame(frame);
}

// "fit the delay": the profile likelihood of the delay on the simulated record, computed in
// a worker of its own, drawn with the true delay marked.
async function fitDelay() {
  const toml = currentToml();
  const out = $('fit-result');
  out.textContent = 'fitting…';
  delete out.dataset.estimate;
  let p;
  try {
    p = await fits.request({ kind: 'fit', toml });
  } catch (e) {
    out.textContent = `fit failed: ${e.message}`;
    return;
  }
  if (!p) return;
  const fmt = (v) => (Number.isNaN(v) ? 'open' : v.toPrecision(4));
  const head = p.flat
    ? `the delay is not identified by this record: the profile is flat over ${p.grid[0].toPrecision(3)}..${p.grid[p.grid.length - 1].toPrecision(3)} (true h = ${p.truth})`
    : `ĥ = ${p.estimate.toPrecision(4)}, 95 % interval [${fmt(p.lower)}, ${fmt(p.upper)}], true h = ${p.truth} (gaussian-closure likelihood, ${p.grid.length} candidates, ${p.ms.toFixed(0)} ms)`;
  // fit's own warnings (open, flat, coarse grid, failed candidates), and the truth outside
  const warnings = [...(p.excludesTruth ? [`the 95 % interval excludes the true delay h = ${p.truth}`] : []), ...p.warnings];
  out.textContent = [head, ...warnings.map((w) => `⚠ ${w}`)].join('\n');
  Object.assign(out.dataset, { estimate: String(p.estimate), lower: String(p.lower), upper: String(p.upper), truth: String(p.truth), flat: String(p.flat), excludesTruth: String(p.excludesTruth), warnings: String(warnings.length) });
  $('announce').textContent = out.textContent;
  drawProfile(p);
}

function drawProfile(p) {
  const c = $('profile');
  c.hidden = false;
  const g = c.getContext('2d');
  const [W, H, L, B] = [c.width, c.height, 60, 30];
  g.clearRect(0, 0, W, H);
  const top = Math.max(...p.loglik.filter(Number.isFinite));
  const y0 = -12;
  const x = (h) => L + ((h - p.grid[0]) / (p.grid[p.grid.length - 1] - p.grid[0])) * (W - L - 10);
  const y = (l) => 10 + ((0 - Math.max(l - top, y0)) / -y0) * (H - B - 10);
  g.fillStyle = 'rgba(0,114,178,0.15)';
  const a = Number.isNaN(p.lower) ? p.grid[0] : p.lower;
  const b = Number.isNaN(p.upper) ? p.grid[p.grid.length - 1] : p.upper;
  g.fillRect(x(a), 10, x(b) - x(a), H - B - 10);
  g.strokeStyle = '#999'; g.setLineDash([4, 4]);
  g.beginPath(); g.moveTo(L, y(top - 1.92)); g.lineTo(W - 10, y(top - 1.92)); g.stroke();
  g.strokeStyle = '#000'; g.setLineDash([2, 3]);
  g.beginPath(); g.moveTo(x(p.truth), 10); g.lineTo(x(p.truth), H - B); g.stroke();
  g.setLineDash([]); g.strokeStyle = '#0072B2'; g.lineWidth = 2;
  g.beginPath();
  p.grid.forEach((h, i) => { if (Number.isFinite(p.loglik[i])) (i ? g.lineTo(x(h), y(p.loglik[i])) : g.moveTo(x(h), y(p.loglik[i]))); });
  g.stroke(); g.lineWidth = 1;
  g.fillStyle = '#333'; g.font = '12px sans-serif';
  g.fillText('profile log-likelihood − max (clipped at −12); dashed: 95 % threshold; dotted: true h; band: interval', L, H - 8);
  g.textAlign = 'left'; g.fillText(p.grid[0].toPrecision(3), L, H - B + 14);
  g.textAlign = 'right'; g.fillText(p.grid[p.grid.length - 1].toPrecision(3), W - 10, H - B + 14);
  g.textAlign = 'left';
  c.setAttribute('aria-label', `profile log-likelihood of the delay over ${p.grid[0].toPrecision(3)} to ${p.grid[p.grid.length - 1].toPrecision(3)}: ${$('fit-result').textContent}`);
}

function download(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

async function downloadCsv() {
  const estimator = $('csv-estimator').value || 'paper';
  const status = $('export-status');
  status.textContent = `writing the ${estimator} CSV…`;
  try {
    const r = await exports.request({ kind: 'csv', toml: currentToml(), estimator });
    if (!r) return;
    download(`tdfilter-${estimator}.csv`, new Blob([r.text], { type: 'text/csv' }));
    status.textContent = `the CSV of tdfilter simulate --estimator ${estimator} (${(r.text.length / 1e6).toFixed(1)} MB)`;
  } catch (e) {
    status.textContent = `no CSV: ${e.message}`;
  }
}

function downloadSvg() {
  if (!lastRun) return;
  const w = $('plot').clientWidth || 900;
  const ctx = new SvgContext(w, 0);
  const info = drawPanels($('plot'), panelsFor(lastRun), [lastRun.t[0], lastRun.t[lastRun.t.length - 1]], Infinity, { panelHeight: panelHeight(), ctx });
  ctx.h = info[0].size[1];
  download('tdfilter-plot.svg', new Blob([ctx.svg()], { type: 'image/svg+xml' }));
}

async function copyToml() {
  flushWrites();
  const text = $('toml').value;
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    $('toml').select();
    document.execCommand('copy');
  }
  $('export-status').textContent = 'copied the scenario: it runs unchanged in tdfilter simulate';
}

// ---- start ---------------------------------------------------------------------------

async function start() {
  const url = new URL('./pkg/tdfilter_wasm_bg.wasm', import.meta.url);
  let module;
  try {
    module = await WebAssembly.compileStreaming(fetch(url));
  } catch {
    module = await WebAssembly.compile(await (await fetch(url)).arrayBuffer());
  }
  const worker = new URL('./worker.js', import.meta.url);
  runs = new Latest(worker, module, { onProgress: (f) => { $('progress').value = f; } });
  fits = new Latest(worker, module);
  exports = new Latest(worker, module);

  for (const id of SLIDERS) $(id).addEventListener('input', schedule);
  for (const id of Object.values(CHECKS)) $(id).addEventListener('change', () => (id === 'full-range' && lastRun ? (flushWrites(), show(lastRun)) : schedule()));
  document.querySelectorAll('[data-preset]').forEach((b) => b.addEventListener('click', () => applyPreset(b.dataset.preset)));
  $('play').addEventListener('click', play);
  $('fit-delay').addEventListener('click', fitDelay);
  $('reset').addEventListener('click', () => applyPreset(presetName));
  $('cancel').addEventListener('click', () => { runs.cancel(); finishRun(); $('plot').closest('.plot').classList.add('stale'); $('status').textContent = 'cancelled: the plot is of the previous run'; });
  $('toml').addEventListener('input', () => { if (!custom) setCustom(true); });
  $('run-toml').addEventListener('click', schedule); // typing marked the scenario custom
  $('download-csv').addEventListener('click', downloadCsv);
  $('download-svg').addEventListener('click', downloadSvg);
  $('download-png').addEventListener('click', () => $('plot').toBlob((b) => download('tdfilter-plot.png', b)));
  $('copy-toml').addEventListener('click', copyToml);
  let resize = 0;
  window.addEventListener('resize', () => { cancelAnimationFrame(resize); resize = requestAnimationFrame(() => lastRun && show(lastRun)); });
  window.addEventListener('hashchange', readHash);
  if (!readHash()) applyPreset('fig1');
  $('loading').textContent = 'Running the first scenario…';
  await new Promise((resolve) => { const t = setInterval(() => { if (done > 0 || !$('error').hidden) { clearInterval(t); resolve(); } }, 20); });
  $('loading').hidden = true;
  document.body.dataset.ready = 'true';
}

start().catch((e) => {
  $('loading').textContent = `The filter did not load: ${e.message}`;
  $('loading').classList.add('problem');
});
