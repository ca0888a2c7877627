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
  const data = { names, n, t: run.t(), truth: names.map((_, i) => run.truth(i)), params: run.parameters(), tracks, ms };
  run.free();
  return data;
}

function show(data, tMax = Infinity) {
  const p = data.n; // index of the first parameter
  const pname = data.names[p] ?? data.names[0];
  const sym = pname === 'theta' ? 'θ' : pname;
  const truthTheta = data.params[0];
  const thetaSeries = [{ t: data.t, y: data.truth[p], color: '#c82828', width: 2, label: `true ${sym} = ${truthTheta}` }];
  for (const tr of data.tracks) {
    thetaSeries.push({ t: data.t, y: tr.m[p], band: tr.sd[p].map((s) => 2 * s), color: COLORS[tr.variant], bandColor: BANDS[tr.variant], label: `${tr.variant}: estimate of ${sym} ± 2σ` });
  }
  const errorPanel = (i) => ({
    title: `estimation error x${i + 1} − m${i + 1} (± 2σ of each filter)`,
    yLabel: `x${i + 1} − m${i + 1}`,
    series: data.tracks.map((tr) => ({
      t: data.t, y: data.truth[i].map((v, k) => v - tr.m[i][k]), band: tr.sd[i].map((s) => 2 * s), color: COLORS[tr.variant], bandColor: BANDS[tr.variant], label: tr.variant,
    })),
    legend: true,
  });
  const zoom = $('zoom').checked ? [truthTheta - 1, truthTheta + 1] : undefined;
  drawPanels($('plot'), [
    { title: `estimate of ${sym}(t) by each filter, against the true ${sym}`, yLabel: sym, series: thetaSeries, legend: true, yRange: zoom },
    errorPanel(0),
    errorPanel(1),
  ], [data.t[0], data.t[data.t.length - 1]], tMax);
  window.__demo = { truthTheta, thetaHat: data.tracks[0].final[p], tracks: data.tracks.length, ms: data.ms };
}

function readout(data) {
  const p = data.n;
  const paper = data.tracks[0];
  const th = paper.final[p];
  $('theta-hat').textContent = th.toPrecision(6);
  $('theta-hat').dataset.value = String(th);
  $('theta-sd').textContent = paper.finalSd[p].toPrecision(3);
  $('theta-err').textContent = (th - data.params[0]).toPrecision(4);
  const others = data.tracks.slice(1).filter((tr) => !tr.error).map((tr) => `${tr.variant}: θ̂(T) = ${tr.final[p].toPrecision(5)} ± ${tr.finalSd[p].toPrecision(3)}`);
  const errs = data.tracks.filter((tr) => tr.error).map((tr) => `${tr.variant}: ${tr.error}`);
  $('closure-readout').textContent = others.join(' · ');
  const steps = Math.round((data.t[data.t.length - 1] - data.t[0]) / preset.dt);
  $('timing').textContent = `computed in ${data.ms.toFixed(1)} ms (${steps} steps, simulation + ${data.tracks.length} filter${data.tracks.length > 1 ? 's' : ''})`;
  $('timing').dataset.ms = String(data.ms);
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

await init();
for (const id of SLIDERS) $(id).addEventListener('input', update);
for (const id of ['show-closure', 'show-held', 'show-ekf', 'show-pf', 'zoom']) $(id).addEventListener('change', update);
document.querySelectorAll('[data-preset]').forEach((b) => b.addEventListener('click', () => applyPreset(b.dataset.preset)));
$('play').addEventListener('click', play);
$('reset').addEventListener('click', () => applyPreset(Object.keys(PRESETS).find((k) => PRESETS[k] === preset)));
$('run-toml').addEventListener('click', () => {
  const data = compute($('toml').value);
  if (data) { lastRun = data; readout(data); show(data); }
});
window.addEventListener('resize', () => lastRun && show(lastRun));
applyPreset('fig1');
document.body.dataset.ready = 'true';
