// The demo: sliders (or a typed scenario) -> a TOML scenario (the CLI's schema) -> a run in
// a Web Worker (jobs.js: latest request only, cancellable) -> plot, verdicts, table.
import { Latest } from './jobs.js';
import { PRESETS, scenarioToml } from './presets.js';
import { describe, readout, show as showRun, table } from './view.js';
import { copyToml, download, downloadCsv, downloadSvg } from './export.js';

const SLIDERS = ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'seed'];
const CHECKS = { closure: 'show-closure', held: 'show-held', ekf: 'show-ekf', pf: 'show-pf', full: 'full-range' };
const POINTS = 1500;

const $ = (id) => document.getElementById(id);
let presetName = 'fig1';
let custom = false;
let lastRun = null;
let anim = null;
let runs, fits, exports;

function sliderState() {
  const s = { ...PRESETS[presetName], preset: presetName };
  for (const id of SLIDERS) s[id] = Number($(id).value);
  return s;
}

function estimators() {
  const v = ['paper'];
  if ($('show-closure').checked) v.push('gaussian-closure');
  if ($('show-held').checked) v.push('paper-held-ptd');
  if ($('show-ekf').checked) v.push('ekf');
  if ($('show-pf').checked) v.push('pf');
  return v;
}

/** The run drawn, with the paper's presets' caption when it applies. */
function show(data, tMax = Infinity) {
  return showRun(data, tMax, !custom && presetName.startsWith('fig'));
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
  $('download-csv').addEventListener('click', () => downloadCsv(exports, currentToml()));
  $('download-svg').addEventListener('click', () => downloadSvg(lastRun));
  $('download-png').addEventListener('click', () => $('plot').toBlob((b) => download('tdfilter-plot.png', b)));
  $('copy-toml').addEventListener('click', () => copyToml(flushWrites));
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
