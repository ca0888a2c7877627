// What the page shows of a run: the panels, the verdicts, the readout, the text alternative
// and the data table, each a function of the run's data.
import { drawPanels, extent } from './plot.js';

const $ = (id) => document.getElementById(id);

// Okabe–Ito colours (and Tol's indigo), and a dash per estimator: no curve depends on colour alone.
export const STYLE = {
  truth: { color: '#000000', width: 2.4, dash: [] },
  input: { color: '#4D4D4D', width: 1.6, dash: [] }, // grey: the context of the estimates (7.9:1 on white)
  paper: { color: '#0072B2', dash: [], band: 'rgba(0,114,178,0.07)' },
  'gaussian-closure': { color: '#009E73', dash: [9, 4], band: 'rgba(0,158,115,0.07)' },
  'paper-held-ptd': { color: '#B07800', dash: [2, 3, 8, 3], band: 'rgba(176,120,0,0.07)' },
  ekf: { color: '#CC79A7', dash: [2, 3], band: 'rgba(204,121,167,0.07)' },
  pf: { color: '#D55E00', dash: [14, 4], band: 'rgba(213,94,0,0.07)' },
  'erlang-chain': { color: '#332288', dash: [6, 2, 1, 2], band: 'rgba(51,34,136,0.07)' }, // Tol's indigo: Okabe–Ito has no eighth
  other: { color: '#4D4D4D', dash: [1, 2], band: 'rgba(77,77,77,0.07)' }, // an estimator the page has no style for yet
};

/** The components the identification panels show: every parameter, or the first state when there is none. */
function identified(data) {
  const idx = [];
  for (let i = data.n; i < data.names.length; i++) idx.push(i);
  return idx.length ? idx : [0];
}

const GREEK = { alpha: 'α', beta: 'β', gamma: 'γ', delta: 'δ', theta: 'θ', kappa: 'κ', lambda: 'λ', mu: 'μ', rho: 'ρ', sigma: 'σ', tau: 'τ', phi: 'φ', omega: 'ω', eta: 'η' };

/** `sym` with a hat on its letter: θ̂, x̂1 (a hat on the first letter, not the digit); a longer name is "est. name". */
export function hat(sym) {
  if ([...sym].length === 1) return `${sym}\u0302`;
  const m = /^([A-Za-z])(\d+)$/.exec(sym);
  return m ? `${m[1]}\u0302${m[2]}` : `est. ${sym}`;
}

/** The symbol the page writes for a state or parameter name (θ for theta). */
export const symbol = (name) => GREEK[name] ?? name;

/** Display name and true value (parameter) or true final value (state) of component i. */
function component(data, i) {
  const name = data.names[i];
  const sym = symbol(name);
  const truth = i >= data.n ? data.params[i - data.n] : data.truth[i][data.truth[i].length - 1];
  return { name, sym, truth, isParameter: i >= data.n };
}

/** An estimator's name on the page: the EKF is the exact Kalman filter when nothing is unknown. */
function label(data, variant) {
  return variant === 'ekf' && data.params.length === 0 ? 'exact Kalman filter (ekf)' : variant;
}

/** An estimator's name in a sentence. */
function prose(data, variant) {
  return {
    paper: "the paper's filter",
    'gaussian-closure': 'the Gaussian-closure filter',
    'paper-held-ptd': 'the held-P(t,t−h) hypothesis',
    ekf: data.params.length === 0 ? 'the exact Kalman filter' : 'the EKF',
    pf: 'the particle filter',
  }[variant] ?? variant;
}

/** How many of its own σ an estimate may be from the truth before it is flagged as not to be trusted at all. */
const FAR = 10;

/** Why an estimate far outside its own band is so. */
function whyFar(data, variant) {
  if (variant === 'pf') return "its particles are drawn from the filter's prior and none lands near the true state (far from the prior's mean on this scenario), so the weights collapse onto a few wrong particles and its band describes them, not the truth";
  return 'its variance does not describe its error on this record';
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
    return { tr, est, sd, z, consistent: Number.isFinite(z) ? z <= 2 : null, far: Number.isFinite(z) && z > FAR };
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

export function panelsFor(data) {
  const full = $('full-range').checked;
  const panels = identified(data).map((i) => {
    const c = component(data, i);
    const series = [{ id: 'truth', t: data.t, y: data.truth[i], ...STYLE.truth, label: c.isParameter ? `true ${c.sym} = ${c.truth}` : `true ${c.sym}` }];
    for (const tr of data.tracks) {
      if (!drawn(tr)) continue;
      const st = STYLE[tr.variant] ?? STYLE.other;
      series.push({ id: tr.variant, t: data.t, y: tr.m[i], band: tr.sd[i].map((s) => 2 * s), color: st.color, dash: st.dash, bandColor: st.band, mark: tr.divergedAt, label: `${label(data, tr.variant)} ± 2σ${tr.divergedAt != null ? ` (diverged at t = ${tr.divergedText})` : ''}` });
    }
    const auto = c.isParameter && !full ? autoRange(data, i) : undefined;
    const title = c.isParameter
      ? `estimate of ${c.sym}(t) by each filter, against the true ${c.sym}${auto ? ` (scaled to the truth ± 4σ of ${label(data, auto.best)})` : ' (full range)'}`
      : `estimate of ${c.sym}(t) (the scenario has no unknown parameter)`;
    // t = h: before it every filter sees only the prior history; after it, the delayed
    // state is the system's own (where the paper's cross-covariance starts to grow)
    const marks = c.isParameter && data.delay != null ? [{ t: data.delay, label: 't = h' }] : [];
    return { title, yLabel: c.sym, series, yRange: auto?.range, best: auto?.best, component: i, marks };
  });
  // the paper's mechanism: its cross-covariance P(t,t−h) against the bound every covariance
  // obeys, |P_ij(t,t−h)| <= √(P_ii(t) P_jj(t−h)), as the largest ratio over the entries
  const ratios = data.tracks.filter((tr) => drawn(tr) && tr.ratio?.some(Number.isFinite));
  if (ratios.length) {
    const log = (r) => r.map((v) => (v > 0 ? Math.log10(v) : NaN));
    panels.push({
      title: '|P(t,t−h)| against its bound √(P(t) P(t−h)): the largest ratio over its entries, log₁₀ (above 0, no Gaussian law has these moments)',
      yLabel: 'log₁₀ ratio',
      series: [
        { id: 'bound', t: data.t, y: data.t.map(() => 0), color: '#000000', width: 1.4, dash: [4, 3], label: 'the bound (ratio 1)' },
        ...ratios.map((tr) => { const st = STYLE[tr.variant] ?? STYLE.other; return { id: tr.variant, t: data.t, y: log(tr.ratio), color: st.color, dash: st.dash, label: label(data, tr.variant) }; }),
      ],
      component: 'bound',
      marks: data.delay != null ? [{ t: data.delay, label: 't = h' }] : [],
      log: true,
    });
  }
  // an estimator far outside its own band (the particle filter on the paper's presets, its
  // x error ~1e5) does not set the error panels' scale: they fit the others, arrows mark it
  const far = new Set(verdicts(data, identified(data)[0]).filter((v) => v.far).map((v) => v.tr.variant));
  for (let i = 0; i < data.n; i++) {
    const kept = data.tracks.filter((tr) => drawn(tr) && !far.has(tr.variant));
    const yRange = far.size && kept.length ? extent(kept.flatMap((tr) => {
      const e = data.truth[i].map((v, k) => v - tr.m[i][k]);
      return [e.map((v, k) => v + 2 * tr.sd[i][k]), e.map((v, k) => v - 2 * tr.sd[i][k])];
    })) : undefined;
    panels.push({
      yRange,
      title: `estimation error ${data.names[i]} − m_${data.names[i]} (± 2σ of each filter)`,
      yLabel: `${data.names[i]} − m`,
      series: data.tracks.filter(drawn).map((tr) => {
        const st = STYLE[tr.variant] ?? STYLE.other;
        return { id: tr.variant, t: data.t, y: data.truth[i].map((v, k) => v - tr.m[i][k]), band: tr.sd[i].map((s) => 2 * s), color: st.color, dash: st.dash, bandColor: st.band, mark: tr.divergedAt, label: label(data, tr.variant) };
      }),
      component: i,
    });
  }
  // the known input (model.md §12), each column its own panel, below the estimates
  (data.inputs ?? []).forEach((u, i) => {
    panels.push({
      title: `known input u${i + 1}(t), held over each step (it reaches the state after its dead time)`,
      yLabel: `u${i + 1}`,
      series: [{ id: 'input', t: data.t, y: u, ...STYLE.input, label: `u${i + 1}` }],
      component: -1 - i,
    });
  });
  return panels;
}

/** The phone's compact result: θ̂(t) of the identifying estimator (else the paper's) and the truth, with its axes' ends labelled, at the screen's pixel ratio. */
export function sparkline(data) {
  const c = $('compact-spark');
  const i = identified(data)[0];
  const said = sentence(data);
  const tr = data.tracks.find((x) => x.variant === said.identified[0]) ?? data.tracks.find(drawn) ?? data.tracks[0];
  const dpr = window.devicePixelRatio || 1;
  const [W, H] = [c.clientWidth || 132, c.clientHeight || 52];
  if (c.width !== Math.round(W * dpr)) c.width = Math.round(W * dpr);
  if (c.height !== Math.round(H * dpr)) c.height = Math.round(H * dpr);
  const g = c.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, W, H);
  const range = autoRange(data, i)?.range ?? extent([tr.m[i], data.truth[i]]);
  const n = data.t.length;
  const [t0, t1] = [data.t[0], data.t[n - 1]];
  const box = { x: 30, y: 3, w: W - 33, h: H - 15 };
  const x = (k) => box.x + (k / (n - 1)) * box.w;
  const y = (v) => box.y + box.h - ((Math.max(range[0], Math.min(range[1], v)) - range[0]) / (range[1] - range[0])) * box.h;
  // axes: the frame's left and bottom edges, the range's ends and the time's
  const num = (v) => String(Number(v.toPrecision(2)));
  g.strokeStyle = '#888'; g.lineWidth = 1;
  g.beginPath(); g.moveTo(box.x, box.y); g.lineTo(box.x, box.y + box.h); g.lineTo(box.x + box.w, box.y + box.h); g.stroke();
  g.fillStyle = '#333'; g.font = '9px system-ui, sans-serif';
  g.textAlign = 'right'; g.fillText(num(range[1]), box.x - 3, box.y + 7); g.fillText(num(range[0]), box.x - 3, box.y + box.h);
  g.textAlign = 'left'; g.fillText(`t ${num(t0)}`, box.x, H - 1);
  g.textAlign = 'right'; g.fillText(num(t1), box.x + box.w, H - 1);
  g.save(); g.beginPath(); g.rect(box.x, box.y, box.w, box.h); g.clip();
  g.strokeStyle = STYLE.truth.color; g.lineWidth = 1; g.setLineDash([3, 2]);
  g.beginPath(); for (let k = 0; k < n; k += 4) (k ? g.lineTo(x(k), y(data.truth[i][k])) : g.moveTo(x(k), y(data.truth[i][k]))); g.stroke();
  g.setLineDash([]); g.strokeStyle = (STYLE[tr.variant] ?? STYLE.other).color; g.lineWidth = 1.6;
  g.beginPath(); let pen = false;
  for (let k = 0; k < n; k += 4) { const v = tr.m[i]?.[k]; if (!Number.isFinite(v)) { pen = false; continue; } if (pen) g.lineTo(x(k), y(v)); else { g.moveTo(x(k), y(v)); pen = true; } }
  g.stroke();
  g.restore();
  c.dataset.axes = `${num(range[0])}..${num(range[1])} over t ${num(t0)}..${num(t1)}`;
  c.setAttribute('aria-label', `${component(data, i).sym} estimated by ${label(data, tr.variant)} over time, against the truth`);
}

// The plot's width, kept by the page from a ResizeObserver: drawing reads no layout.
let plotWidth = 0;
export function setPlotWidth(w) { plotWidth = w; }
const widthOfPlot = () => plotWidth || $('plot').clientWidth || 900;

export function panelHeight() {
  return Math.max(180, Math.min(260, Math.round(widthOfPlot() * 0.3)));
}

export function show(data, tMax = Infinity, paperPreset = false) {
  const panels = panelsFor(data);
  const info = drawPanels($('plot'), panels, [data.t[0], data.t[data.t.length - 1]], tMax, { panelHeight: panelHeight(), width: widthOfPlot() });
  info.panels = panels; // for the time cursor
  // the caption explains the paper's excursion on the paper's presets (its numbers are
  // theirs), and the closure's part of it only when the closure is drawn
  const paperOff = info[0].off.some((o) => o.label === 'paper');
  $('why-off').hidden = !(paperOff && paperPreset);
  $('why-closure').hidden = !data.tracks.some((tr) => tr.variant === 'gaussian-closure' && drawn(tr));
  $('scale-note').hidden = !panels[0].yRange;
  const sym = component(data, identified(data)[0]).sym;
  if ($('scale-name').textContent !== sym) { $('scale-name').textContent = sym; $('full-range-name').textContent = sym; }
  const first = identified(data)[0];
  window.__demo = {
    truthTheta: component(data, first).truth,
    thetaHat: data.tracks[0].final[first],
    tracks: data.tracks.length,
    ms: data.ms,
    panels: panels.length,
    panelInfo: info.map((p, k) => ({ title: panels[k].title, yRange: p.yRange, off: p.off, component: panels[k].component, series: panels[k].series.map((s) => s.id), marks: panels[k].marks ?? [] })),
    panelHeight: panelHeight(),
  };
  // the best estimate's last fifth on the first panel (the test of "converging within the panel")
  const tr = data.tracks.find((x) => x.variant === panels[0].best);
  if (tr) window.__demo.tail = Array.from(tr.m[first].slice(Math.floor(0.8 * data.t.length)));
  return info;
}

/**
 * The time cursor at CSS position (x, y) on the plot: a line through every panel at that t,
 * and the values there of the θ panel and of the cross-covariance's panel (the two the
 * paper's mechanism links), or of the panel under the pointer. Hidden off the data.
 */
export function cursorAt(data, info, x, y) {
  const line = $('cursor'), box = $('cursor-values');
  const first = info?.[0]?.box;
  if (!first || x < first.x || x > first.x + first.w) { line.hidden = true; box.hidden = true; return null; }
  const [t0, t1] = [data.t[0], data.t[data.t.length - 1]];
  const t = t0 + ((x - first.x) / first.w) * (t1 - t0);
  const k = Math.max(0, Math.min(data.t.length - 1, Math.round(((t - t0) / (t1 - t0)) * (data.t.length - 1))));
  const at = data.t[k];
  const under = info.findIndex((p) => y >= p.box.y - 40 && y <= p.box.y + p.box.h + 40);
  const shown = [...new Set([0, info.panels.findIndex((p) => p.component === 'bound'), under].filter((i) => i >= 0))];
  const num = (v) => (Number.isFinite(v) ? String(Number(v.toPrecision(4))) : '–');
  const lines = [`t = ${num(at)}`];
  for (const i of shown) {
    const p = info.panels[i];
    lines.push(p.log ? 'ratio to the bound:' : `${p.yLabel}:`);
    for (const s of p.series) lines.push(`  ${s.label.replace(/ ± 2σ.*$/, '')}: ${p.log ? num(10 ** s.y[k]) : num(s.y[k])}${s.band && Number.isFinite(s.band[k]) ? ` ± ${num(s.band[k])} (2σ)` : ''}`);
  }
  line.style.left = `${x}px`;
  line.style.height = `${info[0].size[1]}px`;
  line.hidden = false;
  box.textContent = lines.join('\n');
  box.hidden = false;
  const w = box.offsetWidth;
  box.style.left = `${x + 12 + w > first.x + first.w ? x - 12 - w : x + 12}px`;
  box.style.top = `${Math.max(0, y - 20)}px`;
  box.dataset.t = String(at);
  return at;
}

export function describe(data, info) {
  const parts = identified(data).map((i, k) => {
    const c = component(data, i);
    const off = new Map(info[k].off.map((o) => [o.label, o]));
    const each = verdicts(data, i).filter((v) => !v.refused).map((v) => `${label(data, v.tr.variant)} ends at ${v.est.toPrecision(3)} ± ${v.sd.toPrecision(2)}${off.get(v.tr.variant)?.endsOff ? ' (off the panel)' : ''}`);
    return `Estimates of ${c.sym} for t from ${data.t[0]} to ${data.t[data.t.length - 1]}: true ${c.sym} ${c.truth.toPrecision(3)}; ${each.join('; ')}.`;
  });
  parts.push(`Below: the estimation error of ${data.names.slice(0, data.n).join(', ')} for each filter${data.inputs?.length ? `, then the known input${data.inputs.length > 1 ? 's' : ''} u1${data.inputs.length > 1 ? `..u${data.inputs.length}` : ''} that drove the system` : ''}. The table after the plot lists the values.`);
  $('plot').setAttribute('aria-label', parts.join(' '));
}

export function table(data) {
  const ids = identified(data);
  const tracks = data.tracks.filter((tr) => !tr.error);
  const inputs = data.inputs ?? [];
  const head = ['t', ...ids.flatMap((i) => [`true ${component(data, i).sym}`, ...tracks.flatMap((tr) => [`${label(data, tr.variant)} ${hat(component(data, i).sym)}`, '2σ'])]), ...inputs.map((_, i) => `u${i + 1}`)];
  const n = data.t.length;
  const rows = [];
  for (let r = 0; r <= 20; r++) {
    const k = Math.round((r / 20) * (n - 1));
    rows.push([data.t[k], ...ids.flatMap((i) => [data.truth[i][k], ...tracks.flatMap((tr) => [tr.m[i][k], 2 * tr.sd[i][k]])]), ...inputs.map((u) => u[k])]);
  }
  const cell = (v) => (Number.isFinite(v) ? Number(v.toPrecision(4)) : '–');
  $('data-table').innerHTML = `<thead><tr>${head.map((h) => `<th scope="col">${h}</th>`).join('')}</tr></thead><tbody>${rows.map((r) => `<tr>${r.map((v, j) => (j ? `<td>${cell(v)}</td>` : `<th scope="row">${cell(v)}</th>`)).join('')}</tr>`).join('')}</tbody>`;
}

/** `v ± sd` to the precision the sd warrants. */
function pm(v) {
  return `${v.est.toPrecision(3)} ± ${v.sd.toPrecision(2)}`;
}

/** "0.42" to the digits that matter. */
const short = (v) => String(Number(v.toPrecision(2)));

/**
 * What an estimate says about the truth, in two separate words: *consistent* (the truth
 * lies within its ±2σ) and *precise* (its ±2σ band against |truth|: a band wider than
 * |θ| does not determine even the sign of θ). E.g. "the Gaussian-closure filter is
 * consistent (0.199 ± 0.42, the truth 0.1 is 0.2σ away) but not precise: its ±2σ band,
 * ±0.84, is 8.4 × |θ|, so it does not determine even the sign of θ".
 */
function judged(data, v, c) {
  const who = prose(data, v.tr.variant);
  const away = `${v.z >= 10 ? v.z.toFixed(0) : v.z.toFixed(1)}σ away`;
  const band = 2 * v.sd;
  const ratio = c.truth !== 0 ? band / Math.abs(c.truth) : NaN;
  const sym = c.isParameter ? c.sym : `${c.sym}(T)`;
  let precise;
  if (!Number.isFinite(ratio)) precise = `its ±2σ band is ±${short(band)}`;
  else if (ratio < 0.5) precise = `precise: its ±2σ band, ±${short(band)}, is ${(100 * ratio).toFixed(0)} % of |${sym}|`;
  else if (ratio < 1) precise = `only roughly precise: its ±2σ band, ±${short(band)}, is ${(100 * ratio).toFixed(0)} % of |${sym}|, so it determines the sign of ${sym} and little more`;
  else precise = `not precise: its ±2σ band, ±${short(band)}, is ${ratio.toFixed(1)} × |${sym}|, so it does not determine even the sign of ${sym}`;
  if (v.consistent) {
    const joint = /^precise/.test(precise) ? 'and' : 'but';
    return `${cap(who)} is consistent (${pm(v)}, the truth ${Number(c.truth.toPrecision(3))} is ${away}) ${joint} ${precise}.`;
  }
  if (v.far) return `${cap(who)} is not consistent (${pm(v)}, the truth ${away}: far outside its own band, not to be trusted).`;
  return `${cap(who)} is not consistent (${pm(v)}, the truth ${away}); ${precise.replace(/^precise/, 'its band is narrow').replace(/^not precise/, 'nor precise').replace(/^only roughly precise/, 'and only roughly precise')}.`;
}

const cap = (t) => t.charAt(0).toUpperCase() + t.slice(1);

/**
 * The answer, one sentence per estimator, from the verdicts of the first identified
 * component: consistent or not, precise or not (judged above); who diverged.
 */
export function sentence(data) {
  const i = identified(data)[0];
  const c = component(data, i);
  const vs = verdicts(data, i);
  const parts = [];
  for (const v of vs) {
    if (v.diverged) parts.push(`${cap(prose(data, v.tr.variant))} diverged at t = ${v.diverged}.`);
    else if (!v.refused && v.consistent !== null) parts.push(judged(data, v, c));
  }
  if (!vs.some((v) => v.consistent)) parts.unshift(`No estimator is consistent with the true ${c.isParameter ? c.sym : `${c.sym}(T)`} = ${Number(c.truth.toPrecision(3))} here.`);
  // the phone's compact bar: a word pair per estimator
  const brief = vs.map((v) => {
    const name = label(data, v.tr.variant);
    if (v.diverged) return `${name}: diverged`;
    if (v.refused || v.consistent === null) return `${name}: not run`;
    const ratio = c.truth !== 0 ? (2 * v.sd) / Math.abs(c.truth) : NaN;
    return `${name}: ${v.consistent ? '✓ consistent' : `✗ ${v.z >= 10 ? v.z.toFixed(0) : v.z.toFixed(1)}σ off`}${Number.isFinite(ratio) ? (ratio < 0.5 ? ', precise' : ', not precise') : ''}`;
  });
  return { text: parts.join(' '), short: brief.join(' · '), identified: vs.filter((v) => v.consistent === true).map((v) => v.tr.variant), far: vs.filter((v) => v.far).map((v) => v.tr.variant) };
}

/** The paper's claim against what its equations do on this example (the paper's presets). */
function claim(data) {
  const i = identified(data)[0];
  const c = component(data, i);
  const v = verdicts(data, i).find((x) => x.tr.variant === 'paper');
  if (!c.isParameter || !v || v.refused) return '';
  const end = v.diverged ? `diverge at t = ${v.diverged}` : `end at θ̂(T) = ${pm(v)} against θ = ${Number(c.truth.toPrecision(3))}: ${v.consistent ? 'the truth within its ±2σ' : `the truth ${v.z >= 10 ? v.z.toFixed(0) : v.z.toFixed(1)}σ away`}`;
  return `The paper claims that θ̂ converges to θ within 10 time units (its Section 5); on this example its equations (20)–(22) ${end}.`;
}

/** The readout of a scenario that did not run: the reason, nothing else. */
export function notRun(reason) {
  $('claim').hidden = true;
  $('sentence').textContent = `Not run: ${reason}`;
  $('sentence').dataset.identified = '';
  $('compact-sentence').textContent = 'not run: the reason is beside the control';
  $('verdicts').innerHTML = '';
  document.querySelector('.readout .detail').hidden = true;
}

/** A message of the library in the page's words: no command-line flags, the page's controls named. */
export function pageWords(message) {
  let m = String(message).replace(/^estimators: no estimator chosen can run this scenario: /, '').replace(/^not run: /, '');
  const p0 = /filter\.p0: dt · λmax\(P0 S\) = ([0-9.e+-]+) > 1 \(S = Aᵀ R⁻¹ A\): the explicit step of the variance equation overshoots below zero at the first step; .*$/s.exec(m);
  if (p0) m = `the filter's first step would push its variance below zero: dt · P₀ · S = ${Number(Number(p0[1]).toPrecision(3))} must be at most 1 (S = Aᵀ R⁻¹ A, 1/B² for the paper's observation); a smaller prior variance P₀, a larger observation noise B or a smaller dt runs`;
  return m
    .replace(/; widen the range of candidates \(--(input-)?delay\)/g, ' (the page profiles half to one and a half times the scenario\'s value; the command-line tool\'s fit takes any range)')
    .replace(/\s*\(fit --without-delay[^)]*\)/g, '')
    .replace(/: fit (\S+) as a constant \(--fit [^)]*\)/g, ': the command-line tool\'s fit can take $1 as a constant,')
    .replace(/\s*\(--[a-z-]+[^)]*\)/g, '')
    .replace(/ --[a-z-]+(?= )/g, '')
    .replace(/run it with the CLI/g, 'run it with the command-line tool (tdfilter simulate)')
    .replace(/or the CLI\b/g, 'or the command-line tool');
}

export function readout(data, paperPreset = false) {
  const said = sentence(data);
  const claimed = paperPreset ? claim(data) : '';
  $('claim').textContent = claimed;
  document.querySelector('.readout .detail').hidden = false;
  $('claim').hidden = !claimed;
  $('sentence').textContent = said.text;
  $('sentence').dataset.identified = said.identified.join(',');
  $('compact-sentence').textContent = said.short;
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
  $('hat-name').textContent = `${hat(c.sym)}(T)`;
  $('err-name').textContent = `${hat(c.sym)}(T) − ${c.sym}${c.isParameter ? '' : '(T)'}`;
  // a verdict per estimator and identified component: how many of its own σ the truth is away
  const items = ids.flatMap((i) => {
    const ci = component(data, i);
    return verdicts(data, i).map((v) => {
      const name = label(data, v.tr.variant);
      if (v.diverged) return `<li data-variant="${v.tr.variant}" data-diverged="${v.diverged}">${name}: ${v.refused}</li>`;
      if (v.refused) return `<li data-variant="${v.tr.variant}" data-refused="true">${name}: ${v.refused}</li>`;
      const verdict = v.consistent === null ? 'no verdict (no variance)' : v.consistent ? 'consistent with the truth'
        : v.far ? `far outside its own band: not to be trusted here — ${whyFar(data, v.tr.variant)}`
          : `not consistent: the truth is outside its ±2σ${ci.isParameter ? ' (not identified)' : ''}`;
      return `<li data-variant="${v.tr.variant}" data-component="${ci.name}" data-sigmas="${v.z}" data-consistent="${v.consistent}"${v.far ? ' data-far="true"' : ''}>${name}: ${hat(ci.sym)}(T) = ${v.est.toPrecision(3)} ± ${v.sd.toPrecision(2)}, ${v.z.toFixed(1)}σ from the truth ${ci.truth.toPrecision(3)} — ${verdict}</li>`;
    });
  });
  $('verdicts').innerHTML = items.join('');
  const ms = data.ms;
  const ran = data.ran ?? data.tracks.map((tr) => tr.variant);
  const what = ran.length === data.tracks.length
    ? `simulation + ${data.tracks.length} estimator${data.tracks.length > 1 ? 's' : ''}`
    : ran.length ? `simulation + ${ran.join(', ')}; the other estimators kept from the previous run` : 'every estimator kept from the previous run: nothing recomputed';
  $('timing').textContent = `computed in ${ms.toFixed(1)} ms in a worker (${data.steps} steps of dt = ${data.dt}, ${what})`;
  $('timing').dataset.ms = String(ms);
  $('timing').dataset.steps = String(data.steps);
  // the one live region: a sentence per finished run, after the inputs settle
  clearTimeout(readout.timer);
  readout.timer = setTimeout(() => { $('announce').textContent = $('sentence').textContent; }, 700);
  $('ekf-label').textContent = data.params.length === 0
    ? 'exact Kalman filter (the delay-augmented EKF: exact when nothing is unknown)'
    : 'delay-augmented EKF (reference; costly for long delays)';
  const options = data.tracks.filter((tr) => !tr.error).map((tr) => tr.variant);
  const sel = $('csv-estimator');
  const keep = sel.value;
  sel.innerHTML = options.length
    ? options.map((v) => `<option value="${v}">${label(data, v)}</option>`).join('')
    : '<option value="">(no estimator ran to the end)</option>';
  sel.disabled = !options.length;
  $('download-csv').disabled = !options.length;
  if (options.includes(keep)) sel.value = keep;
}
