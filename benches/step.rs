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
use tdfilter::dims::{DynPrior, RuntimeFilter, runtime_filter};
use tdfilter::extend::{LinearDelaySystem, ParameterModel, extend};
use tdfilter::{Filter, Matrix, Prior, Simulator, Truth, Variant, Vector};

const STEPS: usize = 10_000;
const DT: f64 = 0.001;

fn paper() -> tdfilter::ExtendedModel {
    extend(&LinearDelaySystem::paper_example(5.0)).expect("valid")
}

fn bench(c: &mut Criterion) {
    let ext = paper();
    let model = ext.to_model::<3, 1>(0.0).expect("3x1");
    let p0 = Matrix::<3, 3>::new(100.0, 10.0, 0.0, 10.0, 100.0, 0.0, 0.0, 0.0, 100.0);
    let m0 = Vector::<3>::new(0.1, 0.1, 0.0);
    let prior = Prior::new(m0, m0, p0, p0).expect("prior");
    let rows = ext.noise_rows(ParameterModel::Constant);
    let truth = Truth {
        z0: Vector::<3>::new(1000.0, 1000.0, 0.1),
        z_hist: Vector::<3>::new(1000.0, 1000.0, 0.1),
        noise_rows: Vector::<3>::from_column_slice(rows.as_slice()),
    };
    let simulator = Simulator::new(model.clone(), &truth, 0.0, DT, 1).expect("sim");
    let ys: Vec<Vector<1>> = {
        let mut s = simulator.clone();
        (0..STEPS).map(|_| s.step().expect("finite").y).collect()
    };
    let filter = Filter::new(model, &prior, 0.0, DT).expect("filter");
    let dyn_prior = DynPrior {
        m0: m0.as_slice().to_vec(),
        m_hist: m0.as_slice().to_vec(),
        p0: nalgebra::DMatrix::from_column_slice(3, 3, p0.as_slice()),
        rtd: nalgebra::DMatrix::from_column_slice(3, 3, p0.as_slice()),
    };

    let mut g = c.benchmark_group("paper_example_N3_M1_d5000");
    g.throughput(Throughput::Elements(STEPS as u64));
    g.bench_function("filter_step_fixed", |b| {
        b.iter_batched(
            || filter.clone(),
            |mut f| {
                for y in &ys {
                    black_box(f.step(black_box(y)).expect("finite"));
                }
                f
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("filter_step_runtime_dims", |b| {
        b.iter_batched(
            || runtime_filter(&ext, &dyn_prior, 0.0, DT, Variant::Paper).expect("filter"),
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
        b.iter(|| black_box(tdfilter_wasm::run(&toml, &[Variant::Paper], 1500).expect("run")))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = bench
}
criterion_main!(benches);
