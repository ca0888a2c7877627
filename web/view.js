// What the page shows of a run: the panels, the verdicts, the readout, the text alternative
// and the data table, each a function of the run's data.
import { drawPanels } from './plot.js';

const $ = (id) => document.getElementById(id);

// Okabe–Ito colours, and a dash per estimator: no curve depends on colour alone.
const STYLE = {
  truth: { color: '#000000', width: 2.4, dash: [] },
  input: { color: '#4D4D4D', width: 1.6, dash: [] }, // grey: the context of the estimates (7.9:1 on white)
  paper: { color: '#0072B2', dash: [], band: 'rgba(0,114,178,0.07)' },
  'gaussian-closure': { color: '#009E73', dash: [9, 4], band: 'rgba(0,158,115,0.07)' },
  'paper-held-ptd': { color: '#E69F00', dash: [2, 3, 8, 3], band: 'rgba(230,159,0,0.07)' },
  ekf: { color: '#CC79A7', dash: [2, 3], band: 'rgba(204,121,167,0.07)' },
  pf: { color: '#D55E00', dash: [14, 4], band: 'rgba(213,94,0,0.07)' },
};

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

export function panelsFor(data) {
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

export function panelHeight() {
  return Math.max(180, Math.min(260, Math.round(($('plot').clientWidth || 900) * 0.3)));
}

export function show(data, tMax = Infinity, paperPreset = false) {
  const panels = panelsFor(data);
  const info = drawPanels($('plot'), panels, [data.t[0], data.t[data.t.length - 1]], tMax, { panelHeight: panelHeight() });
  // the caption explains the paper's excursion on the paper's presets (its numbers are theirs)
  const paperOff = info[0].off.some((o) => o.label === 'paper');
  $('why-off').hidden = !(paperOff && paperPreset);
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
  const head = ['t', ...ids.flatMap((i) => [`true ${component(data, i).sym}`, ...tracks.flatMap((tr) => [`${label(data, tr.variant)} ${component(data, i).sym}̂`, '2σ'])]), ...inputs.map((_, i) => `u${i + 1}`)];
  const n = data.t.length;
  const rows = [];
  for (let r = 0; r <= 20; r++) {
    const k = Math.round((r / 20) * (n - 1));
    rows.push([data.t[k], ...ids.flatMap((i) => [data.truth[i][k], ...tracks.flatMap((tr) => [tr.m[i][k], 2 * tr.sd[i][k]])]), ...inputs.map((u) => u[k])]);
  }
  const cell = (v) => (Number.isFinite(v) ? Number(v.toPrecision(4)) : '–');
  $('data-table').innerHTML = `<thead><tr>${head.map((h) => `<th scope="col">${h}</th>`).join('')}</tr></thead><tbody>${rows.map((r) => `<tr>${r.map((v, j) => (j ? `<td>${cell(v)}</td>` : `<th scope="row">${cell(v)}</th>`)).join('')}</tr>`).join('')}</tbody>`;
}

export function readout(data) {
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
