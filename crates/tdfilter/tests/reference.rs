//! Reference filters: the delay-augmented Kalman filter against an independent dense
//! implementation (so the shift structure is checked), against a plain Kalman filter
//! when nothing is delayed, and the particle filter's convergence and determinism.

mod common;

use approx::assert_relative_eq;
use common::{Entries, TO_1E_12, Tolerances, assert_step_matches};
use nalgebra::{DMatrix, DVector};
use tdfilter::estimators::{DelayEkf, ParticleFilter};
use tdfilter::{
    Bilinear, ConstantCoefficients, DelayModel, Matrix, Prior, Simulator, Truth, Vector,
};
use tdfilter::{Const, Grid};

const DT: f64 = 0.01;

/// The dense filter's log-likelihood to 1e-9, its moments to 1e-10 (absolute) and 1e-9
/// (relative), the whole covariance.
const WHOLE: Tolerances = Tolerances {
    loglik: (1e-9, 1e-9),
    moments: (1e-10, 1e-9),
    entries: Entries::All,
};
/// [`WHOLE`] on the covariance's diagonal.
const DIAGONAL: Tolerances = Tolerances {
    entries: Entries::Diagonal,
    ..WHOLE
};

/// [`assert_step_matches`] of a filter's (the EKF's, the chain's) log-likelihood, mean and
/// covariance after a step against the dense reference's `step`.
macro_rules! assert_filter_step {
    ($f:expr, $step:expr, $tol:expr) => {
        assert_step_matches(
            $f.loglik(),
            $f.mean().as_slice(),
            |i, j| $f.cov()[(i, j)],
            $step,
            $tol,
        )
    };
}

/// Step `filter` on `ys`, [`assert_filter_step!`] after each step against `reference`.
macro_rules! assert_follows {
    ($f:expr, $ys:expr, $reference:expr, $tol:expr) => {
        for (y, step) in $ys.iter().zip($reference) {
            $f.step(y).unwrap();
            assert_filter_step!($f, step, $tol);
        }
    };
}

/// A stable linear delay system: N = 2, M = 1, dx1 = x2, dx2 = -0.5 x2(t-h) - 0.3 x1 + noise.
fn linear(delay: f64, a1d_on: bool) -> DelayModel<Const<2>, Const<1>> {
    let c = ConstantCoefficients {
        c0: Vector::<2>::new(0.1, 0.0),
        a1: Matrix::<2, 2>::new(0.0, 1.0, -0.3, -0.2),
        a1d: if a1d_on {
            Matrix::<2, 2>::new(0.0, 0.0, 0.0, -0.5)
        } else {
            Matrix::zeros()
        },
        g: Matrix::<2, 2>::new(0.2, 0.0, 0.0, 1.0),
        obs_a0: Vector::<1>::new(0.0),
        obs_a: Matrix::<1, 2>::new(1.0, 0.0),
        obs_b: Matrix::<1, 1>::new(0.5),
    };
    DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), delay, 0.0).unwrap()
}

fn prior() -> Prior<Const<2>> {
    common::two_state_prior()
}

fn observations(model: &DelayModel<Const<2>, Const<1>>, steps: usize, seed: u64) -> Vec<Vector<1>> {
    let truth = Truth::new(
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::repeat(1.0),
    )
    .unwrap();
    let mut sim = Simulator::new(model.clone(), &truth, Grid::new(0.0, DT).unwrap(), seed).unwrap();
    (0..steps).map(|_| sim.step().unwrap().y).collect()
}

/// Independent dense Kalman filter of X = [z_k, .., z_{k-d}] with explicit transition matrices.
fn dense_augmented_kf(
    model: &DelayModel<Const<2>, Const<1>>,
    d: usize,
    ys: &[Vector<1>],
) -> Vec<(DVector<f64>, DMatrix<f64>, f64)> {
    dense_augmented_kf_from(model, d, ys, &prior())
}

/// [`dense_augmented_kf`] from `p` ([`common::dense_delay_kf`] of the one delayed term).
fn dense_augmented_kf_from(
    model: &DelayModel<Const<2>, Const<1>>,
    d: usize,
    ys: &[Vector<1>],
    p: &Prior<Const<2>>,
) -> Vec<(DVector<f64>, DMatrix<f64>, f64)> {
    let c = model.coefficients();
    let a1d = DMatrix::from_column_slice(2, 2, c.a1d.as_slice());
    common::dense_delay_kf(c, &[(d, a1d)], DT, ys, p)
}

#[test]
fn augmented_kf_matches_an_independent_dense_implementation() {
    for d in [1usize, 3, 7] {
        let model = linear(d as f64 * DT, true);
        let ys = observations(&model, 300, 5);
        let reference = dense_augmented_kf(&model, d, &ys);
        let mut ekf = DelayEkf::new(model, &prior(), Grid::new(0.0, DT).unwrap()).unwrap();
        assert_follows!(ekf, ys, &reference, WHOLE);
    }
}

/// The independent start (model.md §2): the initial function `N(m_hist, P0)` with the
/// covariance `Rtd` with `z(t0)` (0: independent). The EKF against the dense filter from
/// that augmented prior, the chain with one stage per step close to it, and the
/// particle filter drawing `(z(t0), φ)` from their joint law close to it.
#[test]
fn the_independent_start_is_the_augmented_prior_with_rtd_between_now_and_the_past() {
    use tdfilter::estimators::ErlangChain;
    use tdfilter::model::Start;
    let d = 5;
    let model = linear(d as f64 * DT, true);
    let ys = observations(&model, 300, 9);
    let grid = Grid::new(0.0, DT).unwrap();
    let p0 = *prior().p0();
    for rtd in [Matrix::<2, 2>::zeros(), p0 * 0.5] {
        let p = prior()
            .history(Vector::<2>::new(-1.0, 0.5))
            .unwrap()
            .cross_covariance(rtd)
            .unwrap()
            .with_start(Start::Independent);
        let reference = dense_augmented_kf_from(&model, d, &ys, &p);
        let constant =
            dense_augmented_kf_from(&model, d, &ys, &p.clone().with_start(Start::Constant));
        let mut ekf = DelayEkf::new(model.clone(), &p, grid).unwrap();
        let mut chain = ErlangChain::new(model.clone(), &p, grid, d).unwrap();
        for (k, (y, step)) in ys.iter().zip(&reference).enumerate() {
            ekf.step(y).unwrap();
            chain.step(y).unwrap();
            assert_filter_step!(ekf, step, DIAGONAL);
            let s = &step.1;
            if k == d {
                // the start matters: the constant start's filter differs by then
                let sc = &constant[k].1;
                assert!((s - sc).norm() > 1e-2 * s.norm(), "{s} vs {sc}");
            }
        }
        assert!(
            (chain.loglik() - ekf.loglik()).abs() < 0.5,
            "{} vs {}",
            chain.loglik(),
            ekf.loglik()
        );
        let mut pf = ParticleFilter::new(model.clone(), &p, grid, 20_000, 3).unwrap();
        for y in &ys[..2 * d] {
            pf.step(y).unwrap();
        }
        let exact = &reference[2 * d - 1].0;
        let sd = reference[2 * d - 1].1.trace().sqrt();
        let gap = ((pf.mean()[0] - exact[0]).powi(2) + (pf.mean()[1] - exact[1]).powi(2)).sqrt();
        assert!(gap < 0.05 * sd, "pf {gap} vs sd {sd}");
    }
    // a cross-covariance that no joint law has is refused, naming it
    let bad = prior()
        .cross_covariance(p0 * 3.0)
        .unwrap()
        .with_start(Start::Independent);
    let err = bad.initial_law().expect_err("refused").to_string();
    assert!(err.contains("cross_covariance0"), "{err}");
}

#[test]
fn with_missing_samples_the_augmented_kf_is_the_kalman_filter_with_those_updates_skipped() {
    let d = 4;
    let model = linear(d as f64 * DT, true);
    let mut ys = observations(&model, 300, 6);
    for k in [0, 37, 38, 150, 299] {
        ys[k] = Vector::<1>::new(f64::NAN);
    }
    let reference = dense_augmented_kf(&model, d, &ys);
    let mut ekf = DelayEkf::new(model, &prior(), Grid::new(0.0, DT).unwrap()).unwrap();
    assert_follows!(ekf, ys, &reference, TO_1E_12);
}

#[test]
fn without_delayed_terms_the_augmented_kf_is_the_plain_kf() {
    // d = 0 cannot be stated (h > 0 is a whole number of steps); with no delayed coupling
    // the augmented filter's z_k marginal must be the plain KF whatever d is.
    let model = linear(0.2, false);
    let ys = observations(&model, 300, 8);
    let plain = dense_augmented_kf(&linear(DT, false), 1, &ys);
    let mut ekf = DelayEkf::new(model, &prior(), Grid::new(0.0, DT).unwrap()).unwrap();
    for (y, (x, s, _)) in ys.iter().zip(&plain) {
        ekf.step(y).unwrap();
        assert_relative_eq!(ekf.mean()[0], x[0], epsilon = 1e-10, max_relative = 1e-9);
        assert_relative_eq!(
            ekf.cov()[(1, 1)],
            s[(1, 1)],
            epsilon = 1e-10,
            max_relative = 1e-9
        );
    }
}

#[test]
fn particle_filter_approaches_the_kalman_estimate_as_particles_grow() {
    let model = linear(0.1, true);
    let ys = observations(&model, 200, 3);
    let mut ekf = DelayEkf::new(model.clone(), &prior(), Grid::new(0.0, DT).unwrap()).unwrap();
    for y in &ys {
        ekf.step(y).unwrap();
    }
    let err = |particles| {
        let mut pf = ParticleFilter::new(
            model.clone(),
            &prior(),
            Grid::new(0.0, DT).unwrap(),
            particles,
            11,
        )
        .unwrap();
        for y in &ys {
            pf.step(y).unwrap();
        }
        (pf.mean() - ekf.mean()).norm()
    };
    let (e_small, e_large) = (err(100), err(20_000));
    let sd = ekf.cov().trace().sqrt();
    assert!(
        e_large < 0.1 * sd,
        "20,000 particles: error {e_large} vs posterior sd {sd}"
    );
    assert!(e_large < e_small, "no improvement: {e_small} -> {e_large}");
}

#[test]
fn particle_filter_is_deterministic_whatever_the_thread_count() {
    let model = linear(0.05, true);
    let ys = observations(&model, 100, 2);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut pf = ParticleFilter::new(
                model.clone(),
                &prior(),
                Grid::new(0.0, DT).unwrap(),
                3000,
                42,
            )
            .unwrap();
            ys.iter()
                .map(|y| {
                    pf.step(y).unwrap();
                    (*pf.mean(), *pf.cov())
                })
                .collect::<Vec<_>>()
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "results differ between 1 and 2 threads");
}

/// The EKF on the paper's example (a2 != 0, d = 100) against values recorded from the
/// first (dense-slot) implementation, to 1e-12: a rewrite for speed must not change them.
/// `TDFILTER_WRITE_GOLDEN=1` writes the file instead (only ever from a trusted version).
#[test]
fn augmented_kf_on_the_paper_example_is_unchanged() {
    use std::fmt::Write as _;
    let (dt, d, steps) = (0.001, 100, 400);
    let ext = common::paper_extended(d as f64 * dt);
    let model = common::paper_model(d as f64 * dt);
    let grid = Grid::new(0.0, dt).unwrap();
    let mut sim = Simulator::new(model.clone(), &common::paper_truth(&ext), grid, 9).unwrap();
    let mut ekf = DelayEkf::new(model, &common::paper_prior(), grid).unwrap();
    let mut text = String::new();
    for k in 0..steps {
        let mut y = sim.step().unwrap().y;
        if k % 7 == 3 {
            y[0] = f64::NAN; // and the missing-sample path
        }
        ekf.step(&y).unwrap();
        let values: Vec<f64> = ekf
            .mean()
            .iter()
            .chain(ekf.cov().iter())
            .copied()
            .chain([ekf.loglik()])
            .collect();
        writeln!(
            text,
            "{}",
            values
                .iter()
                .map(|v| format!("{v:?}"))
                .collect::<Vec<_>>()
                .join(",")
        )
        .unwrap();
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ekf-paper-d100.csv");
    if std::env::var_os("TDFILTER_WRITE_GOLDEN").is_some() {
        std::fs::write(path, &text).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(path).unwrap();
    assert_eq!(golden.lines().count(), steps);
    for (k, (now, then)) in text.lines().zip(golden.lines()).enumerate() {
        for (a, b) in now.split(',').zip(then.split(',')) {
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert_relative_eq!(a, b, epsilon = 1e-12, max_relative = 1e-12);
            let _ = k;
        }
    }
}

#[test]
fn without_delayed_terms_the_erlang_chain_is_the_plain_kf() {
    use tdfilter::estimators::ErlangChain;
    let model = linear(0.2, false);
    let ys = observations(&model, 300, 8);
    let plain = dense_augmented_kf(&linear(DT, false), 1, &ys);
    let mut chain = ErlangChain::new(model, &prior(), Grid::new(0.0, DT).unwrap(), 7).unwrap();
    assert_follows!(chain, ys, &plain, DIAGONAL);
}

#[test]
fn the_erlang_chain_approaches_the_exact_delay_filter_as_its_stages_grow() {
    // The chain's delay is Erlang with variance h²/k: its estimate and likelihood tend to
    // those of the exact augmented Kalman filter as k grows, and are visibly off for small k.
    use tdfilter::estimators::ErlangChain;
    let d = 20;
    let model = linear(d as f64 * DT, true);
    let ys = observations(&model, 600, 12);
    let grid = Grid::new(0.0, DT).unwrap();
    let mut exact = DelayEkf::new(model.clone(), &prior(), grid).unwrap();
    for y in &ys {
        exact.step(y).unwrap();
    }
    let gap = |stages: usize| {
        let mut chain = ErlangChain::new(model.clone(), &prior(), grid, stages).unwrap();
        let mut worst: f64 = 0.0;
        for y in &ys {
            chain.step(y).unwrap();
        }
        for i in 0..2 {
            worst = worst.max((chain.mean()[i] - exact.mean()[i]).abs());
        }
        (worst, (chain.loglik() - exact.loglik()).abs())
    };
    let (coarse, fine) = (gap(2), gap(d));
    assert!(
        fine.0 < coarse.0 && fine.1 < coarse.1,
        "{coarse:?} vs {fine:?}"
    );
    // k = d stages of one step each: a shift register, close to the exact delay
    assert!(fine.0 < 0.05 && fine.1 < 0.5, "{fine:?}");
}

#[test]
fn a_particle_filter_for_a_run_shorter_than_its_delay_keeps_only_that_history_and_the_same_numbers()
{
    // d = 1.0 / DT steps, a run of 40: the short ring reads only the initial function, as
    // the full one does over those steps
    let model = linear(1.0, true);
    let d = (1.0 / DT).round() as usize;
    let steps = 40;
    assert!(steps < d);
    let ys = observations(&model, steps, 9);
    let grid = Grid::new(0.0, DT).unwrap();
    let mut full = ParticleFilter::new(model.clone(), &prior(), grid, 300, 4).unwrap();
    let mut short =
        ParticleFilter::with_horizon(model.clone(), &prior(), grid, 300, 4, Some(steps)).unwrap();
    // two rings per particle, (d + 1) - (steps + 1) slots fewer, each of at least one value
    assert!(
        full.memory_bytes() - short.memory_bytes() >= 2 * 300 * (d - steps) * 8,
        "{} vs {}",
        short.memory_bytes(),
        full.memory_bytes()
    );
    for y in &ys {
        full.step(y).unwrap();
        short.step(y).unwrap();
        assert_eq!(
            (full.mean(), full.cov()),
            (short.mean(), short.cov()),
            "bit for bit"
        );
        assert_eq!(full.loglik(), short.loglik());
    }
    assert!(
        short.step(&ys[0]).is_err(),
        "no step past the horizon it was built for"
    );
}
