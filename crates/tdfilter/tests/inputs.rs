//! A known input with its own dead time (model.md §12): the `ekf` with an input is the
//! Kalman filter of the augmented state with that input in its transition and its
//! measurement (an independent dense implementation, to 1e-12), every estimator takes the
//! input, and a model with an input is never stepped without one.

mod common;

use common::{TO_1E_12, assert_step_matches, dense_update, marginal};
use nalgebra::{DMatrix, DVector};
use tdfilter::Const;
use tdfilter::estimators::{DelayEkf, ErlangChain, ParticleFilter, RuntimeFilter};
use tdfilter::model::InputModel;
use tdfilter::{
    Bilinear, ConstantCoefficients, DelayModel, Filter, Grid, Matrix, Prior, Simulator,
    Theorem1Variant, Truth, Vector,
};

const DT: f64 = 0.01;
/// The state delay `h = 5 dt` and the input's dead time `τ = 3 dt`.
const D: usize = 5;
const TAU: usize = 3;

/// `dx1 = x2`, `dx2 = −0.3 x1 − 0.2 x2 − 0.5 x2(t−h) + 0.8 u(t) + 1.5 u(t−τ) + noise`,
/// `dy = (x1 + 0.4 u) dt + 0.5 dW`, `τ = TAU dt`.
fn model() -> DelayModel<Const<2>, Const<1>> {
    model_with_dead_time(TAU as f64)
}

/// [`model`] with the dead time `τ = tau_steps dt`, any `tau_steps >= 0`.
fn model_with_dead_time(tau_steps: f64) -> DelayModel<Const<2>, Const<1>> {
    let c = ConstantCoefficients {
        c0: Vector::<2>::new(0.1, 0.0),
        a1: Matrix::<2, 2>::new(0.0, 1.0, -0.3, -0.2),
        a1d: Matrix::<2, 2>::new(0.0, 0.0, 0.0, -0.5),
        g: Matrix::<2, 2>::new(0.2, 0.0, 0.0, 1.0),
        obs_a0: Vector::<1>::new(0.0),
        obs_a: Matrix::<1, 2>::new(1.0, 0.0),
        obs_b: Matrix::<1, 1>::new(0.5),
    };
    let input = InputModel {
        inputs: 1,
        bu: DMatrix::from_row_slice(2, 1, &[0.0, 0.8]),
        bu_delay: DMatrix::from_row_slice(2, 1, &[0.0, 1.5]),
        du: DMatrix::from_row_slice(1, 1, &[0.4]),
    };
    DelayModel::new(c, Bilinear::new(vec![], 2).unwrap(), D as f64 * DT, 0.0)
        .unwrap()
        .with_input(Some(input), tau_steps * DT)
        .unwrap()
}

fn prior() -> Prior<Const<2>> {
    Prior::gaussian(
        Vector::<2>::new(0.5, -0.5),
        Matrix::<2, 2>::new(1.0, 0.2, 0.2, 2.0),
    )
    .unwrap()
}

/// A pseudo-random binary sequence, switching every 20 steps on average (seeded).
fn prbs(steps: usize, seed: u64) -> Vec<f64> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut level = 1.0;
    (0..steps)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            if state.is_multiple_of(20) {
                level = -level;
            }
            level
        })
        .collect()
}

/// The record: the simulator driven by `u`.
fn simulate(u: &[f64], seed: u64) -> Vec<Vector<1>> {
    simulate_with_dead_time(u, seed, TAU as f64)
}

/// [`simulate`] with the dead time `tau_steps dt`.
fn simulate_with_dead_time(u: &[f64], seed: u64, tau_steps: f64) -> Vec<Vector<1>> {
    let truth = Truth::new(
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::new(1.0, 0.0),
        Vector::<2>::repeat(1.0),
    )
    .unwrap();
    let mut sim = Simulator::new(
        model_with_dead_time(tau_steps),
        &truth,
        Grid::new(0.0, DT).unwrap(),
        seed,
    )
    .unwrap();
    u.iter()
        .map(|uk| {
            sim.set_input(&[*uk]).unwrap();
            sim.step().unwrap().y
        })
        .collect()
}

/// The Kalman filter of `X_k = [x_k, .., x_{k-d}]` with explicit matrices and the input in
/// the transition, `X_{k+1} = Φ X_k + (c0 + bu u_k + bu_delay ū_k) dt` on `x`, and in
/// the measurement, `y_k = H X_k + du u_k + v_k` (`u = 0` before `t0`), written
/// independently of the library; `ū_k` is the mean of the held input `u(t − τ)` over
/// `[t_k, t_{k+1})` for `τ = tau_steps dt`, integrated here over the step's pieces.
fn dense_kf_with_input(
    u: &[f64],
    ys: &[Vector<1>],
    tau_steps: f64,
) -> Vec<(DVector<f64>, DMatrix<f64>, f64)> {
    let (n, l) = (2, D + 1);
    let nl = n * l;
    let mut phi = DMatrix::zeros(nl, nl);
    phi.view_mut((0, 0), (n, n))
        .copy_from(&DMatrix::from_row_slice(
            2,
            2,
            &[1.0, DT, -0.3 * DT, 1.0 - 0.2 * DT],
        ));
    phi[(1, D * n + 1)] += -0.5 * DT;
    for i in 1..l {
        phi.view_mut((i * n, (i - 1) * n), (n, n))
            .copy_from(&DMatrix::identity(n, n));
    }
    let mut q = DMatrix::zeros(nl, nl);
    q[(0, 0)] = 0.04 * DT;
    q[(1, 1)] = DT;
    let mut h = DMatrix::zeros(1, nl);
    h[(0, 0)] = 1.0;
    let r = 0.25 / DT;
    let p = prior();
    let mut x = DVector::from_fn(nl, |i, _| p.m_hist()[i % n]);
    x.rows_mut(0, n)
        .copy_from(&DVector::from_column_slice(p.m0().as_slice()));
    let mut s = DMatrix::from_fn(nl, nl, |i, j| p.p0()[(i % n, j % n)]);
    let mut out = vec![];
    let mut loglik = 0.0;
    for (k, y) in ys.iter().enumerate() {
        // ∫ over s in [k, k+1) of u(s − τ) ds, u(s) = u[floor(s)], zero before 0: split
        // at the whole numbers the shifted interval crosses
        let (a, b) = (k as f64 - tau_steps, k as f64 + 1.0 - tau_steps);
        let held = |j: f64| if j < 0.0 { 0.0 } else { u[j as usize] };
        let cut = a.floor() + 1.0;
        let delayed = if cut < b {
            held(a.floor()) * (cut - a) + held(cut) * (b - cut)
        } else {
            held(a.floor())
        };
        let nu = y[0] - 0.4 * u[k] - (&h * &x)[(0, 0)];
        dense_update(&mut x, &mut s, &h, r, y[0], nu, &mut loglik);
        x = &phi * &x;
        x[0] += 0.1 * DT;
        x[1] += (0.8 * u[k] + 1.5 * delayed) * DT;
        s = &phi * &s * phi.transpose() + &q;
        out.push(marginal(&x, &s, n, loglik));
    }
    out
}

#[test]
fn the_ekf_with_an_input_is_the_dense_kalman_filter_with_that_input() {
    let u = prbs(400, 3);
    let ys = simulate(&u, 5);
    let reference = dense_kf_with_input(&u, &ys, TAU as f64);
    let grid = Grid::new(0.0, DT).unwrap();
    // the fast phases and the full recursion alike
    for fast in [true, false] {
        let ekf = DelayEkf::new(model(), &prior(), grid)
            .unwrap()
            .with_steady_state(fast);
        assert_follows_the_reference(ekf, &u, &ys, &reference);
    }
}

/// Step `ekf` on the record `(u, ys)`: after each step its log-likelihood, mean and
/// covariance equal the reference's to 1e-12.
fn assert_follows_the_reference<O: tdfilter::estimators::RuntimeFilter>(
    mut ekf: O,
    u: &[f64],
    ys: &[Vector<1>],
    reference: &[(DVector<f64>, DMatrix<f64>, f64)],
) {
    for ((y, uk), step) in ys.iter().zip(u).zip(reference) {
        ekf.set_input(&[*uk]).unwrap();
        ekf.step(y.as_slice()).unwrap();
        assert_step_matches(
            ekf.loglik(),
            ekf.m(),
            |i, j| ekf.p()[i * 2 + j],
            step,
            TO_1E_12,
        );
    }
}

/// A dead time between samples (model.md §12), `τ = 3.4 dt`: the step's mean of the held
/// `u(t − τ)`, `0.6 u_{k-3} + 0.4 u_{k-4}`, in the simulator and the `ekf` alike, which
/// equals the dense Kalman filter that integrates the held input over the step.
#[test]
fn a_dead_time_between_samples_is_the_step_mean_of_the_held_input() {
    let tau = 3.4;
    let u = prbs(400, 4);
    let ys = simulate_with_dead_time(&u, 6, tau);
    let reference = dense_kf_with_input(&u, &ys, tau);
    let grid = Grid::new(0.0, DT).unwrap();
    let ekf = DelayEkf::new(model_with_dead_time(tau), &prior(), grid).unwrap();
    assert_follows_the_reference(ekf, &u, &ys, &reference);
    // the whole-step neighbours are other filters: the fraction is not rounded away
    for other in [3.0, 4.0] {
        let mut ekf = DelayEkf::new(model_with_dead_time(other), &prior(), grid).unwrap();
        for (y, uk) in ys.iter().zip(&u) {
            ekf.set_input(&[*uk]).unwrap();
            ekf.step(y).unwrap();
        }
        let last = reference.last().unwrap();
        assert!((ekf.mean()[1] - last.0[1]).abs() > 1e-6 || (ekf.loglik() - last.2).abs() > 1e-6);
    }
}

/// Every estimator takes the input (the same `c0(t)`, `A0(t)`, model.md §12): with it the
/// closure, the chain (one stage a step: 1e-14) and the particle filter stay near the exact
/// filter (measured: 0.16, 1e-14, 0.012 root mean square in `x2`), far nearer than the
/// same record filtered without the input (0.86); a model with an input is not stepped
/// without one, and one without an input refuses one.
#[test]
fn every_estimator_takes_the_input_and_none_runs_without_it() {
    let u = prbs(600, 8);
    let ys = simulate(&u, 9);
    let grid = Grid::new(0.0, DT).unwrap();
    let exact = {
        let mut ekf = DelayEkf::new(model(), &prior(), grid).unwrap();
        ys.iter()
            .zip(&u)
            .map(|(y, uk)| {
                ekf.set_input(&[*uk]).unwrap();
                ekf.step(y).unwrap();
                ekf.mean()[1]
            })
            .collect::<Vec<_>>()
    };
    let p = prior().cross_covariance(*prior().p0()).unwrap();
    let estimators: Vec<(&str, Box<dyn RuntimeFilter>)> = vec![
        (
            "closure",
            Box::new(
                Filter::with_variant(model(), &p, grid, Theorem1Variant::GaussianClosure).unwrap(),
            ),
        ),
        (
            "chain",
            Box::new(ErlangChain::new(model(), &p, grid, D).unwrap()),
        ),
        (
            "pf",
            Box::new(ParticleFilter::new(model(), &p, grid, 4000, 1).unwrap()),
        ),
    ];
    // a model without an input refuses one
    let plain = DelayModel::new(
        model().coefficients().clone(),
        Bilinear::new(vec![], 2).unwrap(),
        D as f64 * DT,
        0.0,
    )
    .unwrap();
    let mut ekf = DelayEkf::new(plain, &prior(), grid).unwrap();
    assert!(ekf.set_input(&[1.0]).is_err());
    // the same record filtered as if there were no input: how far off missing it puts x2
    // (root mean square from step 50 on, past the start's transient)
    let rms =
        |d: &[f64]| (d[50..].iter().map(|v| v * v).sum::<f64>() / (d.len() - 50) as f64).sqrt();
    let mut diffs = Vec::new();
    for (y, m) in ys.iter().zip(&exact) {
        ekf.step(y).unwrap();
        diffs.push(ekf.mean()[1] - m);
    }
    let without = rms(&diffs);
    assert!(without > 0.5, "the input matters: {without}");
    for (name, mut est) in estimators {
        let err = est
            .step(&[ys[0][0]])
            .expect_err("no input given")
            .to_string();
        assert!(err.contains("give u"), "{name}: {err}");
        let mut diffs = Vec::new();
        for ((y, uk), m) in ys.iter().zip(&u).zip(&exact) {
            est.set_input(&[*uk]).unwrap();
            est.step(&[y[0]]).unwrap();
            diffs.push(est.m()[1] - m);
        }
        let gap = rms(&diffs);
        assert!(
            gap < 0.25 * without,
            "{name}: {gap} (without the input {without})"
        );
    }
}
