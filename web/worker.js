// The page's computations, off the main thread: one wasm instance per worker, compiled once
// by the page and passed in ({kind: 'init', module}). Requests {id, kind, ...}:
//   run: {toml, estimators, points} -> the run's series (Float64Arrays, transferred),
//        with {id, progress} on the way (at most one per 8 ms);
//   fit: {toml}                     -> the profile log-likelihood of each delay the scenario
//        has (its state delay, its input's dead time), around its value;
//   refusals: {tomls, estimators, each} -> {list}: per scenario "" where it would run, else
//        why not (nothing simulated); `each`: per estimator of the one scenario instead;
//   csv: {toml, estimator}          -> `tdfilter simulate`'s CSV text;
//   seeds: {tomls, estimators}      -> each estimator's final estimate and σ of the first
//        parameter (or the first state's final error) on each scenario, with progress
//        (`name` the component's, `parameter` whether it is one).
// Answers {id, result} or {id, error}. A superseded request is never answered: the page
// terminates the worker (jobs.js).
import init, { run_scenario, fit_delays_around, refusals_of, simulate_csv_text, estimator_names, estimator_helps } from './pkg/tdfilter_wasm.js';

let ready = null;

function runResult(run) {
  const names = run.names();
  const tracks = [];
  for (let j = 0; j < run.tracks(); j++) {
    tracks.push({
      variant: run.variant(j),
      m: names.map((_, i) => run.estimate(j, i)),
      sd: names.map((_, i) => run.sd(j, i)),
      final: names.map((_, i) => run.final_estimate(j, i)),
      finalSd: names.map((_, i) => run.final_sd(j, i)),
      error: run.error(j) ?? null,
      divergedAt: Number.isNaN(run.diverged_at(j)) ? null : run.diverged_at(j),
      divergedText: run.diverged_text(j) ?? null,
      ratio: run.bound_ratio(j),
    });
  }
  const inputs = Array.from({ length: run.inputs() }, (_, i) => run.input(i));
  const data = { names, n: run.states(), t: run.t(), truth: names.map((_, i) => run.truth(i)), inputs, params: Array.from(run.parameters()), tracks, dt: run.dt(), steps: run.steps(), delay: Number.isNaN(run.delay()) ? null : run.delay() };
  run.free();
  const buffers = [data.t, ...data.truth, ...inputs, ...tracks.flatMap((tr) => [...tr.m, ...tr.sd, tr.ratio])].map((a) => a.buffer);
  return [data, buffers];
}

/** The final estimates over the scenarios `tomls` (one per seed). */
function seedsResult(tomls, estimators, progress) {
  let variants = null, name = '', parameter = false, truth = NaN;
  const est = [], sd = [];
  tomls.forEach((toml, k) => {
    const run = run_scenario(toml, estimators, 2);
    try {
      const names = run.names();
      const params = Array.from(run.parameters());
      const i = params.length ? run.states() : 0;
      if (!variants) {
        variants = Array.from({ length: run.tracks() }, (_, j) => run.variant(j));
        variants.forEach(() => { est.push([]); sd.push([]); });
        [name, parameter] = [names[i], params.length > 0];
        truth = params.length ? params[0] : 0;
      }
      const t = run.truth(i);
      for (let j = 0; j < variants.length; j++) {
        const ok = !run.error(j);
        const v = run.final_estimate(j, i);
        est[j].push(ok ? (params.length ? v : t[t.length - 1] - v) : NaN);
        sd[j].push(ok ? run.final_sd(j, i) : NaN);
      }
    } finally {
      run.free();
    }
    progress((k + 1) / tomls.length);
  });
  return { variants, name, parameter, truth, est, sd, seeds: tomls.length };
}

function fitResult(p) {
  const profile = { kind: p.kind(), estimator: p.estimator(), grid: Array.from(p.grid()), loglik: Array.from(p.loglik()), estimate: p.estimate(), lower: p.lower(), upper: p.upper(), flat: p.flat(), truth: p.truth(), warnings: p.warnings(), excludesTruth: p.excludes_truth() };
  p.free();
  return profile;
}

self.onmessage = async ({ data: msg }) => {
  if (msg.kind === 'init') { ready = init({ module_or_path: msg.module }); return; }
  const { id } = msg;
  try {
    await (ready ??= init());
    const t0 = performance.now();
    let result, transfer = [];
    if (msg.kind === 'run') {
      let last = t0;
      const progress = (f) => {
        const now = performance.now();
        if (now - last >= 8) { last = now; self.postMessage({ id, progress: f }); } // at most one message per 8 ms
      };
      [result, transfer] = runResult(run_scenario(msg.toml, msg.estimators, msg.points, progress));
    } else if (msg.kind === 'fit') {
      result = { profiles: fit_delays_around(msg.toml, 'gaussian-closure').map(fitResult) };
    } else if (msg.kind === 'refusals') {
      result = { list: msg.each ? msg.estimators.split(',').map((e) => refusals_of([msg.tomls[0]], e)[0]) : refusals_of(msg.tomls, msg.estimators) };
    } else if (msg.kind === 'seeds') {
      result = seedsResult(msg.tomls, msg.estimators, (f) => self.postMessage({ id, progress: f }));
    } else if (msg.kind === 'estimators') {
      const helps = estimator_helps();
      result = { table: estimator_names().map((name, i) => ({ name, help: helps[i] })) };
    } else if (msg.kind === 'csv') {
      result = { text: simulate_csv_text(msg.toml, msg.estimator) };
    } else {
      throw new Error(`unknown request ${msg.kind}`);
    }
    result.ms = performance.now() - t0;
    self.postMessage({ id, result }, transfer);
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message ? e.message : e) });
  }
};
