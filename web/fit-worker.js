// The "fit the delay" button's work, off the main thread: the wasm module's fit_delay on
// the page's current scenario. Messages in: {id, toml, lo, hi, step}; out: {id, profile}
// or {id, error}.
import init, { fit_delay } from './pkg/tdfilter_wasm.js';

const ready = init();

self.onmessage = async (event) => {
  const { id, toml, lo, hi, step } = event.data;
  try {
    await ready;
    const t = performance.now();
    const p = fit_delay(toml, lo, hi, step, 'gaussian-closure');
    const profile = {
      grid: Array.from(p.grid()),
      loglik: Array.from(p.loglik()),
      estimate: p.estimate(),
      lower: p.lower(),
      upper: p.upper(),
      flat: p.flat(),
      truth: p.truth(),
      ms: performance.now() - t,
    };
    p.free();
    self.postMessage({ id, profile });
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message ? e.message : e) });
  }
};
