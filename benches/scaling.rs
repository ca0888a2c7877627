//! Scaling of the per-step cost: in the state dimension N (extended states with several
//! parameters), in the delay d = h/dt (the paper's filter against the delay-augmented
//! EKF), and across variants. Seeded inputs; setup (including running the filter past
//! k = d so that P(t,t-h) is integrated in every timed step) outside the timing.
//! Run: `cargo bench --bench scaling`. Memory per configuration is printed to stderr.

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use tdfilter::estimators::DelayEkf;
use tdfilter::model::{Entry, ParameterModel, extend};
use tdfilter::{Const, Grid};
use tdfilter::{Filter, Matrix, Prior, Simulator, Theorem1Variant, Truth, Vector};

/// The core crate's test fixtures: [`fixtures::system`] of the state equation and the observation.
#[path = "../crates/tdfilter/tests/common/mod.rs"]
mod fixtures;

const DT: f64 = 0.001;

/// `blocks` copies of the paper's structure, weakly coupled: N = 3 blocks, M = blocks.
/// Block b: dx_{2b} = x_{2b+1} dt, dx_{2b+1} = (θ_b x_{2b+1}(t-h) - 0.1 x_{2b+2}) dt + dW; y_b = x_{2b}.
fn chain(blocks: usize, delay: f64) -> tdfilter::ExtendedModel {
    let n = 2 * blocks;
    let k = |v: f64| Entry::Known(v);
    let mut a = vec![vec![k(0.0); n]; n];
    let mut a_delay = vec![vec![k(0.0); n]; n];
    let mut b = vec![vec![0.0; blocks]; n];
    let mut obs_a = vec![vec![0.0; n]; blocks];
    for blk in 0..blocks {
        let (i, j) = (2 * blk, 2 * blk + 1);
        a[i][j] = k(1.0);
        if i + 2 < n {
            a[j][i + 2] = k(-0.1);
        }
        a_delay[j][j] = Entry::Unknown(format!("theta{blk}"));
        b[j][blk] = 1.0;
        obs_a[blk][i] = 1.0;
    }
    extend(&fixtures::system(
        tdfilter::model::StateEquation {
            delay: Some(delay),
            a0: vec![k(0.0); n],
            a,
            a_delay,
            b: Entry::known_rows(b),
            bu: vec![],
            bu_delay: vec![],
            input_delay: None,
            delayed: vec![],
        },
        Entry::known(vec![0.0; blocks]),
        Entry::known_rows(obs_a),
        Entry::known_rows((0..blocks).map(|r| {
            (0..blocks)
                .map(|c| if r == c { 1.0 } else { 0.0 })
                .collect()
        })),
    ))
    .expect("valid chain")
}

/// A filter advanced `warm` steps and the next `steps` observations, for N, M.
fn setup<const N: usize, const M: usize>(
    ext: &tdfilter::ExtendedModel,
    warm: usize,
    steps: usize,
    variant: Theorem1Variant,
) -> (Filter<Const<N>, Const<M>>, Vec<Vector<M>>, Prior<Const<N>>) {
    let model = ext.to_model::<N, M>(0.0).expect("sizes");
    let rows = ext.noise_rows(ParameterModel::Constant);
    let mut z0 = Vector::<N>::zeros();
    for i in 0..ext.n {
        z0[i] = if i % 2 == 0 { 1.0 } else { -0.5 };
    }
    for i in ext.n..N {
        z0[i] = -0.5;
    }
    let truth = Truth::new(z0, z0, Vector::<N>::from_column_slice(rows.as_slice())).expect("truth");
    let p0 = Matrix::<N, N>::identity();
    let prior = Prior::gaussian(Vector::zeros(), p0)
        .unwrap()
        .history(Vector::zeros())
        .unwrap()
        .cross_covariance(p0)
        .expect("prior");
    let mut sim =
        Simulator::new(model.clone(), &truth, Grid::new(0.0, DT).unwrap(), 7).expect("sim");
    let ys: Vec<Vector<M>> = (0..warm + steps)
        .map(|_| sim.step().expect("finite").y)
        .collect();
    let mut f =
        Filter::with_variant(model, &prior, Grid::new(0.0, DT).unwrap(), variant).expect("filter");
    for y in &ys[..warm] {
        f.step(y).expect("the warm-up stays finite");
    }
    (f, ys[warm..].to_vec(), prior)
}

fn run_steps<const N: usize, const M: usize>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    f: &Filter<Const<N>, Const<M>>,
    ys: &[Vector<M>],
) {
    c.bench_function(id, |b| {
        b.iter_batched(
            || f.clone(),
            |mut f| {
                for y in ys {
                    black_box(f.step(black_box(y)).expect("finite"));
                }
                f
            },
            BatchSize::LargeInput,
        )
    });
}

/// `filter` stepped over `ys` by `step` (a fresh copy each batch), timed as `id`, its
/// throughput `ys.len()` steps.
fn run_clones<F: Clone>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    filter: &F,
    ys: &[Vector<1>],
    step: impl Fn(&mut F, &Vector<1>),
) {
    c.throughput(Throughput::Elements(ys.len() as u64));
    c.bench_function(id, |b| {
        b.iter_batched(
            || filter.clone(),
            |mut e| {
                for y in ys {
                    step(&mut e, y);
                }
                e
            },
            BatchSize::LargeInput,
        )
    });
}

/// One step of the delay-augmented EKF, which must stay finite.
fn ekf_step<const N: usize>(e: &mut DelayEkf<Const<N>, Const<1>>, y: &Vector<1>) {
    e.step(black_box(y)).expect("finite");
}

fn scaling_n(c: &mut Criterion) {
    const STEPS: usize = 5_000;
    let mut g = c.benchmark_group("scaling_N_d100");
    g.throughput(Throughput::Elements(STEPS as u64));
    macro_rules! size {
        ($blocks:expr, $n:expr, $m:expr) => {{
            let ext = chain($blocks, 100.0 * DT);
            let nnz = ext.a2.len();
            let (f, ys, _) = setup::<$n, $m>(&ext, 200, STEPS, Theorem1Variant::Paper);
            eprintln!(
                "N = {}, M = {}, a2 nnz = {nnz}, filter memory = {} bytes",
                $n,
                $m,
                f.memory_bytes()
            );
            run_steps(
                &mut g,
                BenchmarkId::new("paper", format!("N{}_M{}", $n, $m)),
                &f,
                &ys,
            );
            let (f, ys, _) = setup::<$n, $m>(&ext, 200, STEPS, Theorem1Variant::GaussianClosure);
            run_steps(
                &mut g,
                BenchmarkId::new("gaussian-closure", format!("N{}_M{}", $n, $m)),
                &f,
                &ys,
            );
        }};
    }
    size!(1, 3, 1);
    size!(2, 6, 2);
    size!(3, 9, 3);
    size!(4, 12, 4);
    g.finish();
}

fn scaling_delay(c: &mut Criterion) {
    const STEPS: usize = 5_000;
    let mut g = c.benchmark_group("scaling_delay_N3_M1");
    g.throughput(Throughput::Elements(STEPS as u64));
    for d in [10usize, 100, 1_000, 10_000, 100_000] {
        let ext = chain(1, d as f64 * DT);
        let (f, ys, prior) = setup::<3, 1>(&ext, d + 10, STEPS, Theorem1Variant::Paper);
        eprintln!("d = {d}: paper filter memory = {} bytes", f.memory_bytes());
        run_steps(&mut g, BenchmarkId::new("paper", d), &f, &ys);
        // The delay-augmented EKF: covariance (3 (d+1))² doubles.
        let cov_bytes = 8.0 * (3.0 * (d as f64 + 1.0)).powi(2);
        if d <= 1_000 {
            let model = ext.to_model::<3, 1>(0.0).expect("3x1");
            let ekf = DelayEkf::new(model, &prior, Grid::new(0.0, DT).unwrap()).expect("ekf");
            eprintln!("d = {d}: EKF memory = {} bytes", ekf.memory_bytes());
            let n = if d >= 1_000 { 50 } else { 500 };
            run_clones(&mut g, BenchmarkId::new("ekf", d), &ekf, &ys[..n], ekf_step);
            g.throughput(Throughput::Elements(STEPS as u64));
        } else {
            eprintln!(
                "d = {d}: EKF not run: its covariance alone would take {cov_bytes:.3e} bytes"
            );
        }
    }
    g.finish();
}

/// The delay-augmented EKF, the exact filter of the linear case, per step (model.md §8).
fn ekf_delay(c: &mut Criterion) {
    let mut g = c.benchmark_group("ekf_N3_M1");
    for d in [100usize, 1_000, 3_000] {
        let ext = chain(1, d as f64 * DT);
        let (_, ys, prior) = setup::<3, 1>(&ext, d + 10, 200, Theorem1Variant::Paper);
        let model = ext.to_model::<3, 1>(0.0).expect("3x1");
        let ekf = DelayEkf::new(model, &prior, Grid::new(0.0, DT).unwrap()).expect("ekf");
        eprintln!("d = {d}: EKF memory = {} bytes", ekf.memory_bytes());
        let n = if d >= 1_000 { 20 } else { 200 };
        run_clones(&mut g, BenchmarkId::new("ekf", d), &ekf, &ys[..n], ekf_step);
    }
    g.finish();
}

/// The delay-augmented EKF of a linear model (the block of [`chain`] with θ known, N = 2,
/// M = 1, r = 1): the full recursion per step, the Chandrasekhar step (a fresh filter's
/// first 1000 steps) and the steady-state step after the gain has converged (model.md §8),
/// at d = 100 and 1000.
fn ekf_steady(c: &mut Criterion) {
    let mut g = c.benchmark_group("ekf_linear_N2_M1");
    for d in [100usize, 1_000] {
        let delay = d as f64 * DT;
        let system = fixtures::system(
            tdfilter::model::StateEquation {
                delay: Some(delay),
                a0: vec![Entry::Known(0.0); 2],
                a: vec![
                    vec![Entry::Known(0.0), Entry::Known(1.0)],
                    vec![Entry::Known(0.0), Entry::Known(0.0)],
                ],
                a_delay: vec![
                    vec![Entry::Known(0.0), Entry::Known(0.0)],
                    vec![Entry::Known(0.0), Entry::Known(-1.0)],
                ],
                b: Entry::known_rows([vec![0.0], vec![1.0]]),
                bu: vec![],
                bu_delay: vec![],
                input_delay: None,
                delayed: vec![],
            },
            Entry::known([0.0]),
            Entry::known_rows([vec![1.0, 0.0]]),
            Entry::known_rows([vec![1.0]]),
        );
        let ext = extend(&system).expect("linear");
        let model = ext.to_model::<2, 1>(0.0).expect("2x1");
        let prior =
            Prior::gaussian(Vector::<2>::zeros(), Matrix::<2, 2>::identity()).expect("prior");
        let truth = Truth::new(
            Vector::<2>::new(1.0, -0.5),
            Vector::<2>::new(1.0, -0.5),
            Vector::<2>::zeros(),
        )
        .expect("truth");
        let grid = Grid::new(0.0, DT).unwrap();
        let mut sim = Simulator::new(model.clone(), &truth, grid, 7).expect("sim");
        let ys: Vec<Vector<1>> = (0..200_000)
            .map(|_| sim.step().expect("finite").y)
            .collect();
        let full = DelayEkf::new(model.clone(), &prior, grid)
            .expect("ekf")
            .with_steady_state(false);
        let mut steady = DelayEkf::new(model.clone(), &prior, grid).expect("ekf");
        let mut used = 0;
        while steady.steady_since().is_none() {
            steady.step(&ys[used]).expect("finite");
            used += 1;
            assert!(used < 150_000, "no steady state in 150000 steps at d = {d}");
        }
        eprintln!(
            "d = {d}: steady state from step {used}; memory {} bytes",
            steady.memory_bytes()
        );
        let rest = &ys[used..];
        // the Chandrasekhar phase: a fresh filter's first steps (long before convergence)
        let fresh = DelayEkf::new(model.clone(), &prior, grid).expect("ekf");
        g.throughput(Throughput::Elements(1_000));
        g.bench_function(BenchmarkId::new("chandrasekhar", d), |b| {
            b.iter_batched(
                || fresh.clone(),
                |mut e| {
                    for y in &ys[..1_000] {
                        e.step(black_box(y)).expect("finite");
                    }
                    assert!(e.steady_since().is_none());
                    e
                },
                BatchSize::LargeInput,
            )
        });
        for (name, ekf, n) in [("full", &full, 20usize), ("steady", &steady, 10_000)] {
            let n = if d >= 1_000 && name == "full" {
                n
            } else {
                n.min(rest.len())
            };
            run_clones(&mut g, BenchmarkId::new(name, d), ekf, &rest[..n], ekf_step);
        }
    }
    g.finish();
}

criterion_group! {
    name = ekf;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(4)).warm_up_time(std::time::Duration::from_secs(1));
    targets = ekf_delay, ekf_steady
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(15).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_secs(1));
    targets = scaling_n, scaling_delay
}
criterion_main!(benches, ekf);
