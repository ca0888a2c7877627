// The demo: sliders (or a typed scenario) -> a TOML scenario (the CLI's schema) -> a run in
// a Web Worker (jobs.js: latest request only, cancellable) -> plot, verdicts, table.
import { Latest } from './jobs.js';
import { PRESETS, PRESET_SLIDERS, scenarioToml } from './presets.js';
import { MODULE_BYTES } from './pkg/module.js';
import { cursorAt, describe, notRun, pageWords, readout, setPlotWidth, show as showRun, sparkline, table } from './view.js';
import { drawProfile, drawSeeds } from './figures.js';
import { copyToml, download, downloadCsv, downloadPng, downloadSvg } from './export.js';

const SLIDERS = ['theta', 'delay', 'bnoise', 'obsnoise', 'prior', 'tau', 'sigmav', 'seed'];
/** The sliders of the preset on screen. */
const active = () => PRESET_SLIDERS[presetName];
const CHECKS = { closure: 'show-closure', held: 'show-held', ekf: 'show-ekf', pf: 'show-pf', full: 'full-range' };
const POINTS = 1000;
const PHONE = matchMedia('(max-width: 700px)'); // where the compact result is shown

const $ = (id) => document.getElementById(id);
let presetName = 'fig1';
let lastInfo = null; // the panels drawn last and their boxes (the time cursor's)
let custom = false;
let lastRun = null;
let anim = null;
let runs, fits, exports, seedJobs, checks;
// The tracks computed for the scenario on screen, by estimator: ticking an estimator runs
// only that one (the simulation is the same, seeded), unticking one runs nothing.
let cache = null;

function sliderState() {
  const s = { ...PRESETS[presetName], preset: presetName };
  for (const id of active()) s[id] = Number($(id).value);
  return s;
}

/** The estimators ticked, in the list's order (paper always). */
function estimators() {
  return [...document.querySelectorAll('input[data-estimator]')].filter((box) => box.checked).map((box) => box.dataset.estimator);
}

/**
 * The list of estimators from the module's table: an estimator the page has no box for
 * yet gets one (its name and the library's help), before the full-range box, and a key of
 * its own in the URL.
 */
function listEstimators(table) {
  const before = $('full-range').closest('label');
  for (const { name, help } of table) {
    if (document.querySelector(`input[data-estimator="${name}"]`)) continue;
    const label = document.createElement('label');
    const box = document.createElement('input');
    Object.assign(box, { type: 'checkbox', id: `show-${name}` });
    box.dataset.estimator = name;
    label.append(box, ` ${name}: ${pageWords(help)}`);
    before.before(label);
    CHECKS[name] = box.id;
  }
}

/** The run drawn, with the paper's presets' caption when it applies. */
function show(data, tMax = Infinity) {
  lastInfo = showRun(data, tMax, !custom && presetName.startsWith('fig'));
  return lastInfo;
}

// ---- running -------------------------------------------------------------------------

/** The scenario on screen: the typed one, or the sliders'. */
function currentToml() {
  return custom ? $('toml').value : scenarioToml(sliderState());
}

// The text area and the URL hash follow the inputs once they pause (150 ms): rewriting
// them on every input event of a drag costs the main thread layout and a same-document
// navigation each (measured in a trace: 10-20 ms per event).
let writeTimer = 0;
function writeLater() {
  clearTimeout(writeTimer);
  writeTimer = setTimeout(flushWrites, 150);
}
function flushWrites() {
  clearTimeout(writeTimer);
  // not while the text area has the focus: a write between selecting its text and typing
  // over it would put the typed text after the sliders' scenario (a write left out is
  // made when it loses the focus)
  if (document.activeElement !== $('toml')) writeToml();
  writeHash();
}
/** The text area as the sliders describe the scenario (unless it holds a custom one). */
function writeToml() {
  if (custom) return;
  const toml = scenarioToml(sliderState());
  if ($('toml').value !== toml) $('toml').value = toml;
}

/**
 * A scenario that did not run: a typed one's error by "run this scenario" (the control
 * that ran it); the sliders' by each slider whose other values would run (refusals()),
 * with the values that would; the plot dimmed, the readout saying so, no timing.
 */
function showError(message, fromButton = false) {
  $('error').hidden = !message || !custom;
  $('error').textContent = message && custom ? pageWords(message) : '';
  document.body.dataset.failed = String(Boolean(message));
  if (!message) { $('status').textContent = ''; return; }
  $('timing').textContent = 'not run';
  $('paint-ms').textContent = '';
  inputAt = 0;
  notRun(pageWords(message));
  $('announce').textContent = `not run: ${pageWords(message).split('\n')[0]}`;
  if (custom) {
    $('status').textContent = 'the scenario did not run: the reason is beside "run this scenario"';
    // a typed scenario's error where the eye is: by the button that was clicked
    if (fromButton) $('error').scrollIntoView({ block: 'nearest' });
  } else {
    $('status').textContent = 'the scenario did not run: the reason is beside the slider that refuses it';
    probe(message);
  }
}

// ---- refusals where the hand is: beside the slider, its values that cannot run shaded --

let probes;
let probeTimer = 0;
/** Each active slider's values that would be refused with the other sliders as they are (the seed changes no refusal: they are decided before anything is simulated). */
function probe(failure = null) {
  clearTimeout(probeTimer);
  if (custom) { clearRefusals(); return; }
  const state = sliderState();
  const est = estimators().filter((e) => e !== 'pf').join(',');
  // what the answer depends on: not the seed; asked again only when that changes (or to say why a run failed)
  const key = JSON.stringify([{ ...state, seed: 0 }, est]);
  if (!failure && key === probe.key) return;
  probe.key = key;
  probeTimer = setTimeout(async () => {
    const ids = active().filter((id) => id !== 'seed');
    const values = Object.fromEntries(ids.map((id) => [id, sliderValues($(id))]));
    const t0 = performance.now();
    const reasons = await refusalsAlong(ids, values, state, est);
    if (!reasons) { probe.key = null; return; }
    document.body.dataset.probeMs = String(performance.now() - t0);
    for (const id of ids) { $(`refusal-${id}`).hidden = true; delete $(`refusal-${id}`).dataset.reason; }
    for (const id of ids) showRefusal(id, values[id], reasons[id], failure);
    document.body.dataset.probed = String(Number(document.body.dataset.probed ?? 0) + 1);
  }, failure ? 0 : 250);
}

/**
 * Why each value of each slider in `ids` would be refused ('' where it would run), the
 * other sliders as in `state`: every slider asked at about 32 evenly spaced values and at
 * its own, then between any two neighbours asked whose answers differ, halving the gap
 * until they are next to each other (a value between two asked ones with the same answer
 * takes theirs: a refused range no wider than the spacing between them would be missed).
 * About 50 questions a slider instead of up to 400; null when superseded.
 */
async function refusalsAlong(ids, values, state, est) {
  const known = Object.fromEntries(ids.map((id) => [id, new Map()]));
  let ask = Object.fromEntries(ids.map((id) => {
    const n = values[id].length;
    const k = Math.max(1, Math.ceil((n - 1) / 32));
    const at = new Set([n - 1, values[id].findIndex((v) => Math.abs(v - Number($(id).value)) < Number($(id).step) / 2)]);
    for (let i = 0; i < n; i += k) at.add(i);
    at.delete(-1);
    return [id, [...at]];
  }));
  while (ids.some((id) => ask[id].length)) {
    const order = ids.flatMap((id) => ask[id].map((i) => [id, i]));
    let r;
    try {
      r = await probes.request({ kind: 'refusals', tomls: order.map(([id, i]) => scenarioToml({ ...state, [id]: values[id][i] })), estimators: est });
    } catch { return null; }
    if (!r) return null;
    order.forEach(([id, i], k) => known[id].set(i, r.list[k]));
    ask = Object.fromEntries(ids.map((id) => {
      const at = [...known[id].keys()].sort((a, b) => a - b);
      const more = [];
      for (let k = 1; k < at.length; k++) {
        const [a, b] = [at[k - 1], at[k]];
        if (b - a > 1 && (known[id].get(a) === '') !== (known[id].get(b) === '')) more.push((a + b) >> 1);
      }
      return [id, more];
    }));
  }
  return Object.fromEntries(ids.map((id) => {
    let last = '';
    return [id, values[id].map((_, i) => (known[id].has(i) ? (last = known[id].get(i)) : last))];
  }));
}

/** A slider's values, min to max by step. */
function sliderValues(el) {
  const [lo, hi, step] = [Number(el.min), Number(el.max), Number(el.step)];
  const n = Math.round((hi - lo) / step);
  return Array.from({ length: n + 1 }, (_, i) => Number((lo + i * step).toFixed(10)));
}

/** Shade slider `id`'s refused values and, where its own value is refused and others would run, say so beside it. */
function showRefusal(id, values, reasons, failure) {
  const el = $(id);
  const note = $(`refusal-${id}`);
  const bad = reasons.map((r) => r !== '');
  const [lo, hi] = [Number(el.min), Number(el.max)];
  const pct = (v) => `${(((Math.min(hi, Math.max(lo, v)) - lo) / (hi - lo)) * 100).toFixed(2)}%`;
  const step = Number(el.step);
  const stops = [];
  // a slider none of whose values runs is not what refuses the scenario: nothing to shade
  if (bad.every(Boolean)) bad.fill(false);
  bad.forEach((b, i) => { if (b && !bad[i - 1]) stops.push([values[i] - step / 2]); if (b && !bad[i + 1]) stops[stops.length - 1].push(values[i] + step / 2); });
  el.nextElementSibling.style.backgroundImage = stops.length ? `linear-gradient(to right, ${stops.map(([a, b]) => `transparent ${pct(a)}, var(--refused) ${pct(a)}, var(--refused) ${pct(b)}, transparent ${pct(b)}`).join(', ')})` : '';
  el.dataset.refused = stops.map(([a, b]) => `${Number(Math.max(lo, a + step / 2).toFixed(6))}..${Number(Math.min(hi, b - step / 2).toFixed(6))}`).join(',');
  const i = values.findIndex((v) => Math.abs(v - Number(el.value)) < step / 2);
  const here = i >= 0 && bad[i];
  const some = bad.some((b) => !b);
  if (here && some && failure) {
    const runs = ranges(values, bad.map((b) => !b)).join(' or ');
    const name = el.closest('label').firstChild.textContent.trim();
    // the reason once, beside the first slider it concerns; the others point to it
    const first = !document.querySelector('.refusal[data-reason]:not([hidden])');
    note.textContent = first
      ? `${name} = ${el.value} does not run: ${pageWords(reasons[i])}. It runs for ${name} ${runs} (the shaded values do not).`
      : `${name} = ${el.value} does not run either (the reason is above); it runs for ${name} ${runs}.`;
    if (first) note.dataset.reason = 'true'; else delete note.dataset.reason;
    note.hidden = false;
  } else {
    note.hidden = true;
    note.textContent = '';
    delete note.dataset.reason;
  }
}

/** The runs of `ok` values as "0.4 to 3" (a single value alone). */
function ranges(values, ok) {
  const out = [];
  ok.forEach((o, i) => {
    if (!o) return;
    if (!ok[i - 1]) out.push([values[i], values[i]]);
    out[out.length - 1][1] = values[i];
  });
  return out.map(([a, b]) => (a === b ? `at ${a}` : `from ${a} to ${b}`));
}

function clearRefusals() {
  for (const id of SLIDERS) { $(`refusal-${id}`).hidden = true; delete $(`refusal-${id}`).dataset.reason; $(id).nextElementSibling.style.backgroundImage = ''; delete $(id).dataset.refused; }
}

/** Beside each estimator's box, why it is not run here (its track's refusal), if it is not. */
function estimatorNotes(tracks) {
  for (const box of document.querySelectorAll('input[data-estimator]')) {
    const label = box.closest('label');
    let note = label.nextElementSibling?.classList.contains('refusal') ? label.nextElementSibling : null;
    const tr = tracks.find((t) => t.variant === box.dataset.estimator);
    const why = tr && tr.error && tr.divergedAt == null ? tr.error : null;
    if (!why) { if (note) note.hidden = true; continue; }
    if (!note) { note = document.createElement('p'); note.className = 'refusal'; note.dataset.refusalFor = box.dataset.estimator; label.after(note); }
    note.textContent = pageWords(why.replace(/^not run: /, 'not run here: '));
    note.hidden = false;
  }
}

/** The plot and the verdicts dimmed while they are of an earlier scenario. */
function setStale(on) {
  $('plot').closest('.plot').classList.toggle('stale', on);
  document.querySelector('.readout').classList.toggle('stale', on);
}

/** Mark the profile and the many-seeds view as of an earlier scenario once the inputs change. */
function markFiguresStale(toml) {
  for (const id of ['profile-figure', 'seeds-figure']) {
    const f = $(id);
    const stale = !f.hidden && f.dataset.toml !== toml;
    f.classList.toggle('stale-figure', stale);
    f.dataset.stale = String(stale);
  }
}

/** `data` with the tracks of `want` from the cache, in that order. */
const compose = (want) => ({ ...cache.base, tracks: want.map((v) => cache.tracks.get(v)) });

let inputAt = 0;
let progressTimer = 0;
/** Run (or take from the cache) and draw the scenario on screen; `fromInput`: a user's input asked for it (timed to its paint). */
async function schedule(fromInput = false) {
  for (const id of SLIDERS) $(id).closest('label').querySelector('.value').textContent = $(id).value;
  writeLater();
  const toml = currentToml();
  markFiguresStale(toml);
  if (fromInput === true) inputAt = inputAt || performance.now();
  const want = estimators();
  const missing = cache?.toml === toml ? want.filter((v) => !cache.tracks.has(v)) : want;
  let data;
  if (missing.length) {
    document.body.dataset.busy = 'true';
    clearTimeout(progressTimer);
    // a run that takes a while dims what it replaces and shows its progress; a quick one
    // (most slider steps) does neither: the dimming's transition alone composites a dozen
    // frames of the whole plot (measured: ~20 ms of software compositing per input)
    progressTimer = setTimeout(() => { setStale(true); $('progress').hidden = false; $('cancel').hidden = false; }, 150);
    try {
      data = await runs.request({ kind: 'run', toml, estimators: missing.join(','), points: POINTS });
    } catch (e) {
      // the newly ticked estimators alone, refused (the EKF over the page's budget, say):
      // the scenario on screen stays, their boxes say why
      const refused = cache?.toml === toml ? await refusedTracks(toml, missing) : null;
      if (refused) {
        data = { ...cache.base, tracks: refused, ms: 0 };
      } else {
        finishRun();
        showError(String(e.message ?? e), fromInput === 'button');
        setStale(true); // the plot is of an earlier scenario
        return;
      }
    }
    if (!data) return; // superseded by a later input, or cancelled
    if (cache?.toml !== toml) cache = { toml, base: data, tracks: new Map() };
    for (const tr of data.tracks) cache.tracks.set(tr.variant, tr);
    if (estimators().join(',') !== want.join(',')) return schedule(fromInput); // a box changed meanwhile
  }
  document.body.dataset.lastRun = missing.join(','); // what ran in the worker for this view ('' = the cache)
  for (const id of SLIDERS) $(`refusal-${id}`).hidden = true;
  done += 1;
  finishRun();
  showError(null);
  data = { ...compose(want), ms: data?.ms ?? 0, ran: missing };
  lastRun = data;
  const drawStart = performance.now();
  readout(data, !custom && presetName.startsWith('fig'));
  estimatorNotes(data.tracks);
  probe();
  const info = show(data);
  $('timing').dataset.renderMs = String(performance.now() - drawStart);
  const from = inputAt;
  inputAt = 0;
  // after the paint: the timing, the text alternative, the table and the phone's sparkline
  // (the URL and the text area follow once the inputs pause: writeLater above; a
  // history.replaceState per run cost ~4 ms of the main thread each during a drag)
  requestAnimationFrame(() => setTimeout(() => {
    if (from) {
      const ms = performance.now() - from;
      $('timing').dataset.inputToPaint = String(ms);
      $('paint-ms').textContent = `; input to paint ${ms.toFixed(0)} ms`;
    }
    if (lastRun === data) { describe(data, info); table(data); if (PHONE.matches) sparkline(data); }
  }));
}

/** Tracks for `variants` refused on `toml` (each with its reason), or null where one of them would run or the scenario itself is refused. */
async function refusedTracks(toml, variants) {
  let r;
  try {
    r = await checks.request({ kind: 'refusals', tomls: [toml], estimators: variants.join(','), each: true });
  } catch { return null; }
  if (!r || r.list.some((why) => !why.startsWith('not run'))) return null;
  return variants.map((variant, j) => ({ variant, error: r.list[j], divergedAt: null, divergedText: null, m: [], sd: [], final: [], finalSd: [] }));
}

let done = 0;
function finishRun() {
  document.body.dataset.busy = String(runs.busy);
  document.body.dataset.done = String(done);
  clearTimeout(progressTimer);
  $('progress').hidden = true;
  $('cancel').hidden = true;
  $('progress').value = 0;
  setStale(false);
}

function setCustom(on) {
  custom = on;
  $('custom-badge').hidden = !on;
  $('model-custom').hidden = !on;
  document.querySelector('.controls').classList.toggle('custom', on);
  for (const id of SLIDERS) $(id).disabled = on;
  document.querySelectorAll('[data-preset]').forEach((b) => { b.classList.toggle('active', !on && b.dataset.preset === presetName); b.setAttribute('aria-pressed', String(!on && b.dataset.preset === presetName)); });
  if (on) clearRefusals();
}

/** The title, the model text and the fit button of the preset (the paper's θ, or the dead-time plant). */
function describePreset() {
  const dead = presetName === 'deadtime';
  for (const id of SLIDERS) $(id).closest('label').hidden = !active().includes(id);
  $('title').textContent = dead ? 'Tracking a plant and locating its input dead time τ in a linear stochastic time-delay system' : 'Identifying an unknown parameter θ in a linear stochastic time-delay system';
  $('model-deadtime').hidden = !dead;
  $('model-paper').hidden = dead;
  $('fit-delay').textContent = dead ? 'fit the dead time' : 'fit the delay';
}

function applyPreset(name, values = PRESETS[name]) {
  presetName = name;
  clearRefusals();
  for (const id of active()) $(id).value = values[id] ?? PRESETS[name][id];
  describePreset();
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
    for (const id of active()) h.set(id, $(id).value);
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
  for (const id of PRESET_SLIDERS[name]) if (h.has(id) && Number.isFinite(Number(h.get(id)))) values[id] = Number(h.get(id));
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

// "fit the delay": the profile likelihood of each delay the scenario has (its state delay
// h, its input's dead time τ, or both) on the simulated record, computed in a worker of its
// own, each drawn with the true value marked, their results and warnings as the figure's
// caption.
async function fitDelay() {
  const toml = currentToml();
  const out = $('fit-result');
  $('fit-status').textContent = 'fitting…';
  delete out.dataset.estimate;
  let r;
  try {
    r = await fits.request({ kind: 'fit', toml });
  } catch (e) {
    $('fit-status').textContent = `no fit: ${pageWords(e.message)}`;
    return;
  }
  if (!r) return;
  $('fit-status').textContent = 'the profile is under the plot';
  const fmt = (v) => (Number.isNaN(v) ? 'open' : Number(v.toPrecision(4)));
  const lines = [], warned = [];
  r.profiles.forEach((p) => {
    const [sym, noun] = p.kind === 'input' ? ['τ', 'the input\'s dead time τ'] : ['h', 'the delay h'];
    const head = p.flat
      ? `${noun} is not identified by this record: the profile is flat over ${p.grid[0].toPrecision(3)}..${p.grid[p.grid.length - 1].toPrecision(3)} (true ${sym} = ${p.truth})`
      : `${sym}̂ = ${p.estimate.toPrecision(4)}, 95 % interval [${fmt(p.lower)}, ${fmt(p.upper)}], true ${sym} = ${p.truth} (${p.estimator} likelihood, the other constants at their true values, ${p.grid.length} candidates)`;
    const warnings = [...(p.excludesTruth ? [`the 95 % interval excludes the true ${sym} = ${p.truth}`] : []), ...p.warnings.map(pageWords)];
    lines.push(head, ...warnings.map((w) => `⚠ ${w}`));
    warned.push(...warnings);
  });
  lines.push('Dashed: the 95 % threshold (1.92 below the maximum); dotted: the true value; band: the interval; the curve is clipped at 12 below its maximum.');
  out.textContent = lines.join('\n');
  const p = r.profiles[0];
  Object.assign(out.dataset, { kind: r.profiles.map((x) => x.kind).join(','), estimate: String(p.estimate), lower: String(p.lower), upper: String(p.upper), truth: String(p.truth), flat: String(p.flat), excludesTruth: String(p.excludesTruth), warnings: String(warned.length) });
  $('announce').textContent = lines.slice(0, -1).join('. ');
  const f = $('profile-figure');
  f.hidden = false;
  f.dataset.toml = toml;
  markFiguresStale(currentToml());
  // a canvas per profile
  const canvases = [$('profile')];
  f.querySelectorAll('canvas.extra').forEach((c) => { if (r.profiles.length < 2) c.remove(); });
  while (canvases.length < r.profiles.length) {
    const c = f.querySelector('canvas.extra') ?? Object.assign(document.createElement('canvas'), { className: 'extra' });
    c.setAttribute('role', 'img');
    canvases[canvases.length - 1].after(c);
    canvases.push(c);
  }
  r.profiles.forEach((q, k) => { canvases[k].draw = (target = canvases[k], size) => drawProfile(target, q, lines.join(' '), size); canvases[k].draw(); });
  f.scrollIntoView({ block: 'nearest' });
}

// "run 100 seeds": the final estimate of every estimator on 100 simulations (seeds 1..100) of
// the scenario on screen, in a worker of its own, with progress and Cancel.
const SEEDS = 100;
function withSeed(toml, seed) {
  if (!custom) return scenarioToml({ ...sliderState(), seed });
  return /^\s*seed\s*=.*$/m.test(toml) ? toml.replace(/^(\s*)seed\s*=.*$/m, `$1seed = ${seed}`) : toml.replace(/^\[run\]\s*$/m, `[run]\nseed = ${seed}`);
}
async function manySeeds() {
  const toml = currentToml();
  const button = $('many-seeds');
  if (seedJobs.busy) { seedJobs.cancel(); button.textContent = 'run 100 seeds'; $('fit-status').textContent = 'cancelled the 100 seeds'; return; }
  button.textContent = 'cancel the 100 seeds';
  $('fit-status').textContent = `running ${SEEDS} seeds…`;
  let r;
  try {
    r = await seedJobs.request({ kind: 'seeds', tomls: Array.from({ length: SEEDS }, (_, k) => withSeed(toml, k + 1)), estimators: estimators().join(',') });
  } catch (e) {
    $('fit-status').textContent = `the seeds did not run: ${e.message}`;
    button.textContent = 'run 100 seeds';
    return;
  }
  button.textContent = 'run 100 seeds';
  if (!r) return;
  $('fit-status').textContent = `${SEEDS} seeds in ${(r.ms / 1000).toFixed(1)} s: under the plot`;
  const f = $('seeds-figure');
  f.hidden = false;
  f.dataset.toml = toml;
  markFiguresStale(currentToml());
  $('seeds').draw = (target = $('seeds'), size) => drawSeeds(target, r, size);
  const text = $('seeds').draw();
  $('seeds-result').textContent = text;
  $('seeds-result').dataset.seeds = String(r.seeds);
  $('announce').textContent = text.split('\n')[0];
  f.scrollIntoView({ block: 'nearest' });
}

/** A line saying what the figure is of: the preset and the sliders, or the typed scenario. */
function figureFooter() {
  if (custom) return `tdfilter · a custom scenario (its TOML: Copy TOML) · estimators ${estimators().join(', ')}`;
  const s = sliderState();
  return `tdfilter · preset ${presetName}: θ = ${s.theta}, h = ${s.delay}, b = ${s.bnoise}, B = ${s.obsnoise}, P₀ = ${s.prior}, seed ${s.seed} · estimators ${estimators().join(', ')}`;
}

// ---- start ---------------------------------------------------------------------------

async function start() {
  const url = new URL('./pkg/tdfilter_wasm_bg.wasm', import.meta.url);
  $('loading-text').textContent = `Loading the filter (WebAssembly, ${(MODULE_BYTES / 1e6).toFixed(1)} MB)…`;
  // the bytes as they arrive (decompressed, counted against the module's size)
  const counted = (response) => {
    let got = 0;
    const bar = $('load-progress');
    const body = response.body.pipeThrough(new TransformStream({ transform(chunk, c) { got += chunk.byteLength; bar.value = Math.min(1, got / MODULE_BYTES); c.enqueue(chunk); } }));
    return new Response(body, { headers: { 'Content-Type': 'application/wasm' } });
  };
  let module;
  try {
    module = await WebAssembly.compileStreaming(fetch(url).then(counted));
  } catch {
    module = await WebAssembly.compile(await (await fetch(url)).arrayBuffer());
  }
  const worker = new URL('./worker.js', import.meta.url);
  // (a quick run's progress bar stays hidden: no DOM write for it)
  runs = new Latest(worker, module, { onProgress: (f) => { if (!$('progress').hidden) $('progress').value = f; } });
  fits = new Latest(worker, module);
  probes = new Latest(worker, module);
  checks = new Latest(worker, module);
  exports = new Latest(worker, module);
  seedJobs = new Latest(worker, module, { onProgress: (f) => { $('fit-status').textContent = `running ${SEEDS} seeds… ${Math.round(f * SEEDS)} done`; } });
  listEstimators((await runs.request({ kind: 'estimators' })).table);

  for (const id of SLIDERS) $(id).addEventListener('input', () => schedule(true));
  for (const id of Object.values(CHECKS)) $(id).addEventListener('change', () => (id === 'full-range' && lastRun ? (flushWrites(), show(lastRun)) : schedule(true)));
  document.querySelectorAll('[data-preset]').forEach((b) => b.addEventListener('click', () => applyPreset(b.dataset.preset)));
  $('play').addEventListener('click', play);
  $('fit-delay').addEventListener('click', fitDelay);
  $('many-seeds').addEventListener('click', manySeeds);
  $('reset').addEventListener('click', () => applyPreset(presetName));
  $('cancel').addEventListener('click', () => { runs.cancel(); finishRun(); setStale(true); $('status').textContent = 'cancelled: the plot and the verdicts are of the previous run'; });
  $('toml').addEventListener('blur', writeToml);
  $('toml').addEventListener('input', () => { if (!custom) setCustom(true); });
  $('run-toml').addEventListener('click', () => schedule('button')); // typing marked the scenario custom
  $('download-csv').addEventListener('click', () => downloadCsv(exports, currentToml()));
  $('download-svg').addEventListener('click', () => downloadSvg(lastRun, figureFooter()));
  $('download-png').addEventListener('click', () => downloadPng(lastRun, figureFooter()));
  $('copy-toml').addEventListener('click', () => copyToml(flushWrites));
  PHONE.addEventListener('change', () => { if (PHONE.matches && lastRun) sparkline(lastRun); });
  // the plot's width, read here once per resize and not while drawing
  let resize = 0, width = 0;
  new ResizeObserver(([e]) => {
    if (Math.round(e.contentRect.width) === width) return; // its height follows the drawing
    width = Math.round(e.contentRect.width);
    setPlotWidth(width);
    cancelAnimationFrame(resize);
    resize = requestAnimationFrame(() => lastRun && show(lastRun));
  }).observe($('plot'));
  // the profile and seeds figures follow their width (drawn at the screen's pixel ratio)
  for (const id of ['profile-figure', 'seeds-figure']) {
    let w = 0;
    new ResizeObserver(([e]) => {
      if (Math.round(e.contentRect.width) === w) return;
      w = Math.round(e.contentRect.width);
      $(id).querySelectorAll('canvas').forEach((c) => c.draw?.());
    }).observe($(id));
  }
  // each figure's PNG at twice its size on the page
  document.querySelectorAll('.figure-png').forEach((b) => b.addEventListener('click', () => {
    const fig = $(`${b.dataset.figure}-figure`);
    fig.querySelectorAll('canvas').forEach((c, k) => {
      if (!c.draw) return;
      const out = document.createElement('canvas');
      c.draw(out, { width: c.clientWidth, scale: 2 });
      out.toBlob((png) => download(`tdfilter-${b.dataset.figure}${k ? `-${k + 1}` : ''}.png`, png));
    });
  }));
  // the time cursor: one line through every panel, the values at it
  $('plot').addEventListener('pointermove', (e) => {
    if (!lastRun || !lastInfo) return;
    const r = $('plot').getBoundingClientRect();
    cursorAt(lastRun, lastInfo, e.clientX - r.left, e.clientY - r.top);
  });
  $('plot').addEventListener('pointerleave', () => { $('cursor').hidden = true; $('cursor-values').hidden = true; });
  window.addEventListener('hashchange', readHash);
  if (!readHash()) applyPreset('fig1');
  $('loading-text').textContent = 'Running the first scenario…';
  await new Promise((resolve) => { const t = setInterval(() => { if (done > 0 || document.body.dataset.failed === 'true') { clearInterval(t); resolve(); } }, 20); });
  $('loading').hidden = true;
  document.body.dataset.ready = 'true';
}

start().catch((e) => {
  $('loading').textContent = `The filter did not load: ${e.message}`;
  $('loading').classList.add('problem');
});
