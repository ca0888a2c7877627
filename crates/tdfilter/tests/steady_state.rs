//! The fast phases of the linear Kalman filters (model.md §8, "Linear models: the
//! Chandrasekhar and steady-state phases") against the full recursion they replace: on
//! random stable models, with and without missing samples, the `ekf` (Chandrasekhar, then
//! steady state) and the `erlang-chain` (steady state) give the full recursion's means and
//! variances to 1e-10 (relative to the largest variance) and its log-likelihood to 1e-8,
//! at every step.

mod common;

use proptest::prelude::*;
use tdfilter::estimators::{DelayEkf, ErlangChain};
use tdfilter::{
    Bilinear, ConstantCoefficients, DelayModel, Matrix, Prior, Simulator, Truth, Vector,
};
use tdfilter::{Const, Grid};

const DT: f64 = 0.01;

/// `dx1 = x2 dt + 0.2 dW1`, `dx2 = (−a x1 − b x2 − c x2(t−h)) dt + dW2`, `y = x1 + noise`:
/// stable for `b > c > 0`, `a > 0` (a damped oscillator with delayed damping).
fn model(a: f64, b: f64, c: f64, d: usize, noise: f64) -> DelayModel<Const<2>, Const<1>> {
    let coefficients = ConstantCoefficients {
        c0: Vector::<2>::new(0.1, 0.0),
        a1: Matrix::<2, 2>::new(0.0, 1.0, -a, -b),
        a1d: Matrix::<2, 2>::new(0.0, 0.0, 0.0, -c),
        g: Matrix::<2, 2>::new(0.2, 0.0, 0.0, 1.0),
        obs_a0: Vector::<1>::new(0.3),
        obs_a: Matrix::<1, 2>::new(1.0, 0.0),
        obs_b: Matrix::<1, 1>::new(noise),
    };
    DelayModel::new(
        coefficients,
        Bilinear::new(vec![], 2).unwrap(),
        d as f64 * DT,
        0.0,
    )
    .unwrap()
}

fn prior() -> Prior<Const<2>> {
    let p0 = Matrix::<2, 2>::new(1.0, 0.2, 0.2, 2.0);
    Prior::gaussian(Vector::<2>::new(0.5, -0.5), p0)
        .unwrap()
        .history(Vector::<2>::new(0.4, -0.3))
        .unwrap()
}

fn record(
    m: &DelayModel<Const<2>, Const<1>>,
    steps: usize,
    seed: u64,
    missing: &[usize],
) -> Vec<Vector<1>> {
    let truth = Truth::new(
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::repeat(1.0),
    )
    .unwrap();
    let mut sim = Simulator::new(m.clone(), &truth, Grid::new(0.0, DT).unwrap(), seed).unwrap();
    let mut ys: Vec<Vector<1>> = (0..steps).map(|_| sim.step().unwrap().y).collect();
    for &k in missing {
        if k < steps {
            ys[k] = Vector::<1>::new(f64::NAN);
        }
    }
    ys
}

/// A filter's step: its mean, covariance, log-likelihood and steady-state start after it.
type Step<'a> = &'a mut dyn FnMut(&Vector<1>) -> (Vector<2>, Matrix<2, 2>, f64, Option<usize>);

/// Step both through `ys`, comparing at every step; the step the fast one first froze.
fn agree(fast: Step<'_>, full: Step<'_>, ys: &[Vector<1>]) -> Result<Option<usize>, TestCaseError> {
    let mut first = None;
    for (k, y) in ys.iter().enumerate() {
        let (ma, pa, la, sa) = fast(y);
        let (mb, pb, lb, _) = full(y);
        let scale = pb.amax().max(1.0);
        for i in 0..2 {
            prop_assert!(
                (ma[i] - mb[i]).abs() <= 1e-10 * scale.sqrt().max(mb[i].abs()),
                "mean {i} at step {k}: {} vs {}",
                ma[i],
                mb[i]
            );
            for j in 0..2 {
                prop_assert!(
                    (pa[(i, j)] - pb[(i, j)]).abs() <= 1e-10 * scale,
                    "covariance ({i}, {j}) at step {k}: {} vs {}",
                    pa[(i, j)],
                    pb[(i, j)]
                );
            }
        }
        prop_assert!((la - lb).abs() <= 1e-8, "loglik at step {k}: {la} vs {lb}");
        first = first.or(sa);
    }
    Ok(first)
}

fn ekf_pair(
    m: &DelayModel<Const<2>, Const<1>>,
) -> (DelayEkf<Const<2>, Const<1>>, DelayEkf<Const<2>, Const<1>>) {
    let grid = Grid::new(0.0, DT).unwrap();
    let fast = DelayEkf::new(m.clone(), &prior(), grid).unwrap();
    let full = DelayEkf::new(m.clone(), &prior(), grid)
        .unwrap()
        .with_steady_state(false);
    (fast, full)
}

macro_rules! stepper {
    ($f:expr) => {
        &mut |y: &Vector<1>| {
            $f.step(y).unwrap();
            (
                $f.mean().clone(),
                $f.cov().clone(),
                $f.loglik(),
                $f.steady_since(),
            )
        }
    };
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn the_fast_ekf_is_the_full_recursion(
        a in 0.2f64..2.0, b in 0.6f64..1.5, c in 0.0f64..0.5, d in 1usize..40,
        noise in 0.05f64..1.0, seed in 0u64..1000,
        missing in proptest::collection::vec(0usize..4000, 0..4),
    ) {
        let m = model(a, b, c, d, noise);
        // the missing samples lie in the first 4000 steps; the slowest models of the range
        // (a = 0.2, b = 0.6) need more than 1500 uninterrupted steps to converge, so the
        // record runs 6000 steps past the last one
        let ys = record(&m, 10_000, seed, &missing);
        let (mut fast, mut full) = ekf_pair(&m);
        let frozen = agree(stepper!(fast), stepper!(full), &ys)?;
        prop_assert!(full.steady_since().is_none());
        // the test means something: the fast phases ran, and the steady state was reached
        prop_assert!(frozen.is_some(), "no steady state in 10000 steps");
    }

    /// From the stationary law the Chandrasekhar factors have rank M (model.md §2, §8).
    #[test]
    fn the_fast_ekf_from_the_stationary_law_is_the_full_recursion(
        a in 0.2f64..2.0, b in 0.6f64..1.5, c in 0.0f64..0.5, d in 1usize..40,
        noise in 0.05f64..1.0, seed in 0u64..1000,
        missing in proptest::collection::vec(0usize..2000, 0..4),
    ) {
        let m = model(a, b, c, d, noise);
        let ys = record(&m, 4000, seed, &missing);
        let grid = Grid::new(0.0, DT).unwrap();
        let prior = prior().with_start(tdfilter::model::Start::Stationary);
        let mut fast = DelayEkf::new(m.clone(), &prior, grid).unwrap();
        let mut full = DelayEkf::new(m, &prior, grid).unwrap().with_steady_state(false);
        // the start is the stationary law, not the prior's numbers
        prop_assert!((fast.cov()[(0, 0)] - prior.p0()[(0, 0)]).abs() > 1e-6);
        agree(stepper!(fast), stepper!(full), &ys)?;
    }

    #[test]
    fn the_steady_erlang_chain_is_the_full_recursion(
        a in 0.2f64..2.0, b in 0.6f64..1.5, c in 0.0f64..0.5, d in 5usize..40,
        stages in 1usize..8, seed in 0u64..1000,
        missing in proptest::collection::vec(0usize..3000, 0..3),
    ) {
        let m = model(a, b, c, d, 0.5);
        // the missing samples lie in the first 3000 steps, the record runs 5000 past them
        let ys = record(&m, 8000, seed, &missing);
        let grid = Grid::new(0.0, DT).unwrap();
        let mut fast = ErlangChain::new(m.clone(), &prior(), grid, stages).unwrap();
        let mut full = ErlangChain::new(m, &prior(), grid, stages).unwrap().with_steady_state(false);
        let frozen = agree(stepper!(fast), stepper!(full), &ys)?;
        prop_assert!(frozen.is_some(), "no steady state in 8000 steps");
    }
}

#[test]
fn a_missing_sample_in_each_phase_returns_to_the_full_recursion_and_back() {
    // d = 20: the Chandrasekhar phase lasts a few hundred steps; samples missing in it
    // (step 50), once steady (2500, 2501) and at the very start (0) of a second record
    let m = model(1.0, 0.8, 0.3, 20, 0.3);
    for missing in [vec![50, 2500, 2501], vec![0, 3000]] {
        let ys = record(&m, 5000, 3, &missing);
        let (mut fast, mut full) = ekf_pair(&m);
        let mut phases = Vec::new();
        let mut last = None;
        for (k, y) in ys.iter().enumerate() {
            fast.step(y).unwrap();
            full.step(y).unwrap();
            if fast.steady_since() != last {
                phases.push((k, fast.steady_since()));
                last = fast.steady_since();
            }
            let scale = full.cov().amax();
            assert!(
                (fast.mean() - full.mean()).amax() <= 1e-10 * scale.sqrt().max(1.0),
                "mean at {k}"
            );
            assert!(
                (fast.cov() - full.cov()).amax() <= 1e-10 * scale,
                "cov at {k}"
            );
            assert!(
                (fast.loglik() - full.loglik()).abs() <= 1e-8,
                "loglik at {k}"
            );
        }
        // steady, left at the missing sample, steady again
        let left: Vec<usize> = phases
            .iter()
            .filter(|p| p.1.is_none())
            .map(|p| p.0)
            .collect();
        assert!(phases.len() >= 3, "{phases:?}");
        assert!(
            left.contains(&missing[missing.len() - 1]) || left.contains(&missing[1]),
            "{phases:?}"
        );
        assert!(fast.steady_since().is_some(), "{phases:?}");
    }
}

#[test]
fn a_bilinear_model_never_freezes() {
    // θ unknown in the state (the paper's example): the linearisation changes every step
    let ext = tdfilter::model::extend(&common::system(
        tdfilter::model::StateEquation {
            delay: Some(5.0 * DT),
            a0: vec![tdfilter::model::Entry::Known(0.0)],
            a: vec![vec![tdfilter::model::Entry::Known(0.0)]],
            a_delay: vec![vec![tdfilter::model::Entry::Unknown("theta".into())]],
            b: tdfilter::model::Entry::known_rows([vec![0.5]]),
            bu: vec![],
            bu_delay: vec![],
            input_delay: None,
            delayed: vec![],
        },
        tdfilter::model::Entry::known([0.0]),
        tdfilter::model::Entry::known_rows([vec![1.0]]),
        tdfilter::model::Entry::known_rows([vec![0.2]]),
    ))
    .unwrap();
    let model = ext.to_model::<2, 1>(0.0).unwrap();
    let prior = Prior::gaussian(Vector::<2>::new(0.0, -0.5), Matrix::<2, 2>::identity()).unwrap();
    let mut ekf = DelayEkf::new(model, &prior, Grid::new(0.0, DT).unwrap()).unwrap();
    for k in 0..3000 {
        ekf.step(&Vector::<1>::new((k as f64 * 0.01).sin()))
            .unwrap();
        assert!(ekf.steady_since().is_none());
    }
}

#[test]
fn an_unstable_model_observed_enough_converges_and_agrees() {
    // positive delayed feedback and negative damping: x grows (the paper's growing regime
    // with its parameter known); observed through x1 the filter still converges
    for (a, b, c) in [(0.5, -0.2, 0.0), (1.0, 0.1, -0.6), (-0.2, 0.3, -0.3)] {
        let m = model(a, b, c, 25, 0.3);
        let ys = record(&m, 3000, 11, &[]);
        let (mut fast, mut full) = ekf_pair(&m);
        for (k, y) in ys.iter().enumerate() {
            fast.step(y).unwrap();
            full.step(y).unwrap();
            let scale = full.cov().amax().max(1.0);
            let mean_scale = full.mean().amax().max(scale.sqrt());
            assert!(
                (fast.mean() - full.mean()).amax() <= 1e-10 * mean_scale,
                "mean at {k} for {a} {b} {c}: {} vs {}",
                fast.mean(),
                full.mean()
            );
            assert!(
                (fast.cov() - full.cov()).amax() <= 1e-10 * scale,
                "cov at {k}"
            );
            let l = full.loglik().abs().max(1.0);
            assert!(
                (fast.loglik() - full.loglik()).abs() <= 1e-8 * l,
                "loglik at {k}"
            );
        }
    }
}
