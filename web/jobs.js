// Latest-only jobs on a Web Worker: a new request replaces any request still waiting
// (inputs coalesce). Once the inputs pause for `pause` ms, the waiting request supersedes
// the running job unless that one is about to finish (its progress says less than `soon`
// ms remain). A superseded or cancelled job's worker is terminated — wasm cannot be
// interrupted otherwise — and a fresh one takes the next request (the module is compiled
// once, so a fresh worker is ready in milliseconds). The pause keeps a continuous drag
// from terminating and spawning a worker per input event, which costs the main thread
// 5-20 ms each (measured: web/bench/page.mjs).

export class Latest {
  /** Jobs on workers of `url`, instantiating the compiled wasm `module`. */
  constructor(url, module, { soon = 100, pause = 60, onProgress = () => {} } = {}) {
    Object.assign(this, { url, module, soon, pause, onProgress });
    this.timer = 0;
    this.worker = null;
    this.running = null;
    this.pending = null;
    this.seq = 0;
  }

  /** Resolves to the result, to `null` when superseded or cancelled; rejects with the error. */
  request(msg) {
    return new Promise((resolve, reject) => {
      if (this.pending) this.pending.resolve(null);
      this.pending = { msg, resolve, reject };
      if (!this.running) this.next();
      else {
        clearTimeout(this.timer);
        this.timer = setTimeout(() => this.maybeSupersede(), this.pause);
      }
    });
  }

  /** Stop the running job and drop the waiting one. */
  cancel() {
    clearTimeout(this.timer);
    if (this.pending) { this.pending.resolve(null); this.pending = null; }
    if (this.running) this.kill();
  }

  /** Whether a job is running or waiting. */
  get busy() { return Boolean(this.running || this.pending); }

  next() {
    const job = this.pending;
    this.pending = null;
    if (!job) return;
    if (!this.worker) this.spawn();
    job.id = ++this.seq;
    job.started = performance.now();
    job.fraction = 0;
    this.running = job;
    this.worker.postMessage({ ...job.msg, id: job.id });
  }

  spawn() {
    this.worker = new Worker(this.url, { type: 'module' });
    this.worker.postMessage({ kind: 'init', module: this.module });
    this.worker.onmessage = ({ data }) => this.message(data);
    this.worker.onerror = (e) => {
      const job = this.running;
      this.kill(false);
      if (job) job.reject(new Error(e.message || 'the worker failed'));
      this.next();
    };
  }

  kill(resolve = true) {
    this.worker?.terminate();
    this.worker = null;
    if (resolve && this.running) this.running.resolve(null);
    this.running = null;
  }

  /** Replace the running job by the waiting one unless the running one ends within `soon` ms. */
  maybeSupersede() {
    const job = this.running;
    if (!job || !this.pending) return;
    const elapsed = performance.now() - job.started;
    const remaining = job.fraction > 0 ? (elapsed * (1 - job.fraction)) / job.fraction : Infinity;
    if (remaining < this.soon) return; // the waiting request follows it
    this.kill();
    this.next();
  }

  message(data) {
    const job = this.running;
    if (!job || data.id !== job.id) return;
    if ('progress' in data) {
      job.fraction = data.progress;
      this.onProgress(data.progress, performance.now() - job.started);
      return;
    }
    this.running = null;
    if ('error' in data) {
      this.kill(false); // a fresh instance for the next request (a wasm trap can leave this one unusable)
      job.reject(new Error(data.error));
    } else {
      job.resolve(data.result);
    }
    this.next();
  }
}
