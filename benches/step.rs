//! Per-step cost of the paper's filter and of the simulator on the paper's example
//! (N = 3, M = 1, d = h/dt = 5000), fixed-size and through the runtime-dimension path.
//!
//! Each iteration runs 10,000 steps from a fresh clone (setup outside the timing) on
//! seeded observations; criterion reports the time per step via the throughput.
//! `BatchSize::PerIteration`: one clone, then its run, so the delay history (600 KB at
//! d = 5000) is in L2 as in a running filter. (With `LargeInput` criterion clones up to
//! eight filters before running them, ~5 MB, and the step is measured with its history
//! evicted from L2: about 60 ns instead of 47. The timer overhead of `PerIteration` is
//! ~0.1 % of a 10,000-step iteration.)
//! Run: `cargo bench --bench step`.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use tdfilter::Grid;
use tdfilter::Theorem1Variant;
use tdfilter::estimators::{RuntimeFilter, runtime_estimator};
use tdfilter::{Estimator, EstimatorSpec};

mod common;
use common::{DT, PaperExample, STEPS, bench_filter_steps};

fn bench(c: &mut Criterion) {
    let paper = PaperExample::new();
    let ext = &paper.ext;
    let simulator = paper.simulator(1);
    let ys = paper.observations();
    let filter = tdfilter::Filter::new(
        paper.model.clone(),
        &paper.prior,
        Grid::new(0.0, DT).unwrap(),
    )
    .expect("filter");
    let dyn_prior = paper.prior.to_dim(tdfilter::Dyn(3)).expect("prior");

    let mut g = c.benchmark_group("paper_example_N3_M1_d5000");
    g.throughput(Throughput::Elements(STEPS as u64));
    bench_filter_steps(&mut g, "filter_step_fixed", &filter, &ys);
    g.bench_function("filter_step_runtime_dims", |b| {
        b.iter_batched(
            || {
                runtime_estimator(
                    ext,
                    &dyn_prior,
                    Grid::new(0.0, DT).unwrap(),
                    EstimatorSpec::new(Estimator::Paper, 0),
                )
                .expect("filter")
            },
            |mut f: Box<dyn RuntimeFilter>| {
                for y in &ys {
                    f.step(black_box(y.as_slice())).expect("finite");
                    black_box(f.m());
                }
                f
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("simulator_step_fixed", |b| {
        b.iter_batched(
            || simulator.clone(),
            |mut s| {
                for _ in 0..STEPS {
                    black_box(s.step().expect("finite"));
                }
                s
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();

    // The browser demo's full run of the paper preset (simulate + the paper's filter,
    // 10,000 steps, 1500 plotted points), natively: the baseline of web/bench/wasm.mjs.
    let toml = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/paper-fig1.toml"
    ))
    .expect("scenario");
    let mut g = c.benchmark_group("demo_run_paper_fig1");
    g.bench_function("native", |b| {
        b.iter(|| {
            black_box(tdfilter_wasm::run(&toml, &[Theorem1Variant::Paper], 1500).expect("run"))
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
