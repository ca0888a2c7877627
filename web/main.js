// The demo: sliders -> a TOML scenario (the CLI's schema) -> wasm run -> plot.
import init, { run_scenario } from './pkg/tdfilter_wasm.js';
import { drawPanels } from './plot.js';

const PRESETS = {
  fig1: { theta: 0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  fig2: { theta: -0.1, delay: 5, bnoise: 1, obsnoise: 1, prior: 100, seed: 1, x0: [1000, 1000], m0: 0.1, horizon: 10, dt: 0.001, q: 1, paperPrior: true },
  consistent: { theta: -0.5, delay: 1, bnoise: 1, obsnoise: 1, prior: 1, seed: 11, x0: [1, -0.5], m0: 0, horizon: 20, dt: 0.005, q: 0.01, paperPrior: false },
};
const COLORS = { paper: '#1f4fb0', 'gaussian-closure': '#1e8c3c', 'paper-held-ptd': '#d2781e', ekf: '#7a3db8', pf: '#555555' };
const BANDS = { paper: 'rgba(31,79,176,0.18)', 'gaussian-closure': 'rgba(30,140,60,0.18)', 'paper-held-ptd': 'rgba(210,120,30,0.15)', ekf: 'rgba(122,61,184,0.12)', pf: 'rgba(85,85,85,0.12)' };
const SLIDERS = ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'];

let preset = PRESETS.fig1;
let lastRun = null;
let anim = null;
const $ = (id) => document.getElementById(id);

// A number in TOML: always with a decimal point or exponent (shortest round-trip otherwise).
const num = (x) => (Number.isInteger(x) ? x.toFixed(1) : String(x));
const vec = (v) => `[${v.map(num).join(', ')}]`;
const mat = (m) => `[${m.map(vec).join(', ')}]`;

function state() {
  const s = { ...preset };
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

function variants() {
  const v = ['paper'];
  if ($('show-closure').checked) v.push('gaussian-closure');
  if ($('show-held').checked) v.push('paper-held-ptd');
  if ($('show-ekf').checked) v.push('ekf');
  if ($('show-pf').checked) v.push('pf');
  return v;
}

function compute(toml) {
  const t0 = performance.now();
  let run;
  try {
    run = run_scenario(toml, variants().join(','), 1500);
  } catch (e) {
    $('error').textContent = String(e.message ?? e);
    return null;
  }
  const ms = performance.now() - t0;
  $('error').textContent = '';
  const names = run.names();
  const n = run.states();
  const tracks = [];
  for (let j = 0; j < run.tracks(); j++) {
    tracks.push({
      variant: run.variant(j),
      m: names.map((_, i) => run.estimate(j, i)),
      sd: names.map((_, i) => run.sd(j, i)),
      final: names.map((_, i) => run.final_estimate(j, i)),
      finalSd: names.map((_, i) => run.final_sd(j, i)),
      error: run.error(j),
    });
  }
  const data = { names, n, t: run.t(), truth: names.map((_, i) => run.truth(i)), params: run.parameters(), tracks, ms, dt: run.dt(), steps: run.steps() };
  run.free();
  return data;
}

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

function show(data, tMax = Infinity) {
  const panels = identified(data).map((i) => {
    const c = component(data, i);
    const series = [{ t: data.t, y: data.truth[i], color: '#c82828', width: 2, label: c.isParameter ? `true ${c.sym} = ${c.truth}` : `true ${c.sym}` }];
    for (const tr of data.tracks) {
      series.push({ t: data.t, y: tr.m[i], band: tr.sd[i].map((s) => 2 * s), color: COLORS[tr.variant], bandColor: BANDS[tr.variant], label: `${tr.variant}: estimate of ${c.sym} ± 2σ` });
    }
    const zoom = c.isParameter && $('zoom').checked ? [c.truth - 1, c.truth + 1] : undefined;
    const title = c.isParameter ? `estimate of ${c.sym}(t) by each filter, against the true ${c.sym}` : `estimate of ${c.sym}(t) (the scenario has no unknown parameter)`;
    return { title, yLabel: c.sym, series, legend: true, yRange: zoom };
  });
  const errorPanel = (i) => ({
    title: `estimation error ${data.names[i]} − m_${data.names[i]} (± 2σ of each filter)`,
    yLabel: `${data.names[i]} − m`,
    series: data.tracks.map((tr) => ({
      t: data.t, y: data.truth[i].map((v, k) => v - tr.m[i][k]), band: tr.sd[i].map((s) => 2 * s), color: COLORS[tr.variant], bandColor: BANDS[tr.variant], label: tr.variant,
    })),
    legend: true,
  });
  for (let i = 0; i < data.n; i++) panels.push(errorPanel(i));
  const canvas = $('plot');
  const height = Math.max(720, 240 * panels.length);
  if (canvas.height !== height) canvas.height = height;
  drawPanels(canvas, panels, [data.t[0], data.t[data.t.length - 1]], tMax);
  const first = identified(data)[0];
  window.__demo = { truthTheta: component(data, first).truth, thetaHat: data.tracks[0].final[first], tracks: data.tracks.length, ms: data.ms, panels: panels.length };
}

function readout(data) {
  const p = identified(data)[0];
  const c = component(data, p);
  const paper = data.tracks[0];
  const th = paper.final[p];
  $('theta-hat').textContent = th.toPrecision(6);
  $('theta-hat').dataset.value = String(th);
  $('theta-sd').textContent = paper.finalSd[p].toPrecision(3);
  $('theta-err').textContent = (th - c.truth).toPrecision(4);
  $('hat-name').textContent = `${c.sym}̂(T)`;
  $('err-name').textContent = `${c.sym}̂(T) − ${c.sym}${c.isParameter ? '' : '(T)'}`;
  const others = data.tracks.slice(1).filter((tr) => !tr.error).map((tr) => `${tr.variant}: ${c.sym}̂(T) = ${tr.final[p].toPrecision(5)} ± ${tr.finalSd[p].toPrecision(3)}`);
  const errs = data.tracks.filter((tr) => tr.error).map((tr) => `${tr.variant}: ${tr.error}`);
  $('closure-readout').textContent = others.join(' · ');
  // A verdict per estimator: how many of its own standard deviations the truth is away.
  const verdicts = data.tracks.filter((tr) => !tr.error).map((tr) => {
    const [est, sd] = [tr.final[p], tr.finalSd[p]];
    const z = Math.abs(est - c.truth) / sd;
    const verdict = !Number.isFinite(z) ? 'no verdict (no variance)' : z <= 2 ? 'consistent with the truth' : 'not consistent: the truth is outside its ±2σ';
    return `<li data-variant="${tr.variant}" data-sigmas="${z}">${tr.variant}: ${c.sym}̂(T) = ${est.toPrecision(3)} ± ${sd.toPrecision(2)}, ${z.toFixed(1)}σ from the truth — ${verdict}</li>`;
  });
  $('verdicts').innerHTML = verdicts.join('');
  $('timing').textContent = `computed in ${data.ms.toFixed(1)} ms (${data.steps} steps of dt = ${data.dt}, simulation + ${data.tracks.length} filter${data.tracks.length > 1 ? 's' : ''})`;
  $('timing').dataset.ms = String(data.ms);
  $('timing').dataset.steps = String(data.steps);
  if (errs.length) $('error').textContent = errs.join('; ');
}

function update() {
  for (const id of SLIDERS) $(id).nextElementSibling.textContent = $(id).value;
  const toml = scenarioToml(state());
  $('toml').value = toml;
  const data = compute(toml);
  if (!data) return;
  lastRun = data;
  readout(data);
  show(data);
}

function applyPreset(name) {
  preset = PRESETS[name];
  for (const id of SLIDERS) $(id).value = preset[id];
  document.querySelectorAll('[data-preset]').forEach((b) => b.classList.toggle('active', b.dataset.preset === name));
  update();
}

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
// a Web Worker (the page stays responsive), drawn with the true delay marked.
const fitter = new Worker(new URL('./fit-worker.js', import.meta.url), { type: 'module' });
let fitId = 0;

function fitDelay() {
  const toml = $('toml').value;
  const h = Number((/^\s*delay\s*=\s*([-0-9.eE+]+)/m.exec(toml) || [])[1]);
  const dt = Number((/^\s*dt\s*=\s*([-0-9.eE+]+)/m.exec(toml) || [])[1]);
  if (!(h > 0 && dt > 0)) { $('fit-result').textContent = 'the scenario needs a delay and a dt'; return; }
  const d = Math.round(h / dt);
  const lo = Math.max(1, Math.round(d / 2));
  const hi = Math.max(lo + 2, Math.round(1.5 * d));
  const step = Math.max(1, Math.round((hi - lo) / 60));
  fitId += 1;
  $('fit-result').textContent = 'fitting…';
  delete $('fit-result').dataset.estimate;
  fitter.postMessage({ id: fitId, toml, lo: lo * dt, hi: hi * dt, step: step * dt });
}

fitter.onmessage = (event) => {
  const { id, profile, error } = event.data;
  if (id !== fitId) return; // superseded by a later click
  const out = $('fit-result');
  if (error) { out.textContent = `fit failed: ${error}`; return; }
  const p = profile;
  const fmt = (v) => (Number.isNaN(v) ? 'open' : v.toPrecision(4));
  out.textContent = p.flat
    ? `the delay is not identified by this record: the profile is flat over ${p.grid[0].toPrecision(3)}..${p.grid[p.grid.length - 1].toPrecision(3)} (true h = ${p.truth})`
    : `ĥ = ${p.estimate.toPrecision(4)}, 95 % interval [${fmt(p.lower)}, ${fmt(p.upper)}], true h = ${p.truth} (gaussian-closure likelihood, ${p.grid.length} candidates, ${p.ms.toFixed(0)} ms)`;
  Object.assign(out.dataset, { estimate: String(p.estimate), lower: String(p.lower), upper: String(p.upper), truth: String(p.truth), flat: String(p.flat) });
  drawProfile(p);
};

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
  g.fillStyle = 'rgba(31,119,180,0.15)';
  const a = Number.isNaN(p.lower) ? p.grid[0] : p.lower;
  const b = Number.isNaN(p.upper) ? p.grid[p.grid.length - 1] : p.upper;
  g.fillRect(x(a), 10, x(b) - x(a), H - B - 10);
  g.strokeStyle = '#999'; g.setLineDash([4, 4]);
  g.beginPath(); g.moveTo(L, y(top - 1.92)); g.lineTo(W - 10, y(top - 1.92)); g.stroke();
  g.strokeStyle = '#000'; g.setLineDash([2, 3]);
  g.beginPath(); g.moveTo(x(p.truth), 10); g.lineTo(x(p.truth), H - B); g.stroke();
  g.setLineDash([]); g.strokeStyle = '#1f77b4'; g.lineWidth = 2;
  g.beginPath();
  p.grid.forEach((h, i) => { if (Number.isFinite(p.loglik[i])) (i ? g.lineTo(x(h), y(p.loglik[i])) : g.moveTo(x(h), y(p.loglik[i]))); });
  g.stroke(); g.lineWidth = 1;
  g.fillStyle = '#333'; g.font = '12px sans-serif';
  g.fillText('profile log-likelihood − max (clipped at −12); dashed: 95 % threshold; dotted: true h; band: interval', L, H - 8);
  g.fillText(p.grid[0].toPrecision(3), L, H - B + 14);
  g.fillText(p.grid[p.grid.length - 1].toPrecision(3), W - 50, H - B + 14);
}

await init();
for (const id of SLIDERS) $(id).addEventListener('input', update);
for (const id of ['show-closure', 'show-held', 'show-ekf', 'show-pf', 'zoom']) $(id).addEventListener('change', update);
document.querySelectorAll('[data-preset]').forEach((b) => b.addEventListener('click', () => applyPreset(b.dataset.preset)));
$('play').addEventListener('click', play);
$('fit-delay').addEventListener('click', fitDelay);
$('reset').addEventListener('click', () => applyPreset(Object.keys(PRESETS).find((k) => PRESETS[k] === preset)));
$('run-toml').addEventListener('click', () => {
  const data = compute($('toml').value);
  if (data) { lastRun = data; readout(data); show(data); }
});
window.addEventListener('resize', () => lastRun && show(lastRun));
applyPreset('fig1');
document.body.dataset.ready = 'true';
