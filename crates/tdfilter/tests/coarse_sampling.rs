//! Records coarse against their dynamics (model.md §4, "The integration grid" and "Exact
//! between samples"): the `ekf` is the exact filter of the continuous model whatever the
//! spacing, the simulator's truth is the continuous process, and a delay need not be a
//! whole number of samples.
#![cfg(feature = "scenario")]

use approx::assert_relative_eq;
use tdfilter::io::scenario::{Scenario, Validated};
use tdfilter::run::Record;
use tdfilter::{Estimator, EstimatorSpec};

fn validated(text: &str) -> Validated {
    Scenario::from_toml(text)
        .expect("a valid scenario")
        .validate()
        .expect("a valid model")
}

/// A first-order plant with a dead time between samples, sampled once a time unit:
/// `dx = (a x + g u(t − τ)) dt + s dW`, `y_k = x(t_k) + v_k`, `τ = 2.5`.
const FOPDT: &str = r#"
[model]
delay       = 1.0
a0          = [0.0]
a           = [[-0.5]]
a_delay     = [[0.0]]
b           = [[0.2]]
bu_delay    = [[0.5]]
input_delay = 2.5

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = [0.1]
samples   = "point"

[truth]
x0      = [0.0]
history = [0.0]

[filter]
m0      = [0.0]
p0      = [[1.0]]
variant = "ekf"

[run]
horizon = 300.0
dt      = 1.0
"#;

/// The input of sample `k`: a held ±1 switching every few samples (a fixed pattern).
fn input(k: usize) -> f64 {
    if (k / 3 + k / 7).is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

/// The Kalman filter of the exact zero-order-hold discretisation of [`FOPDT`], written
/// here from the closed form: over `[t_k, t_{k+1})` the delayed input is `u_{k-3}` for the
/// first half and `u_{k-2}` for the second (zero before `t0`), so
///
/// ```text
/// x_{k+1} = e^{a} x_k + g ((e^{a} − e^{a/2}) u_{k-3} + (e^{a/2} − 1) u_{k-2}) / a + w_k,
/// Var w_k = s² (e^{2a} − 1) / (2a)
/// ```
///
/// — `(m, P, ℓ)` after each sample, `ℓ` against the no-signal law (model.md §9).
fn exact_kalman(y: &[f64]) -> Vec<(f64, f64, f64)> {
    let (a, g, s, sv) = (-0.5_f64, 0.5, 0.2, 0.1);
    let (f, q, r) = (
        a.exp(),
        s * s * ((2.0 * a).exp() - 1.0) / (2.0 * a),
        sv * sv,
    );
    let u = |k: isize| if k < 0 { 0.0 } else { input(k as usize) };
    let (early, late) = (
        ((a).exp() - (a / 2.0).exp()) / a,
        ((a / 2.0).exp() - 1.0) / a,
    );
    let (mut m, mut p, mut l) = (0.0, 1.0, 0.0);
    let mut out = Vec::new();
    for (k, &yk) in y.iter().enumerate() {
        if !yk.is_nan() {
            let sk = p + r;
            let nu = yk - m;
            l += 0.5 * (yk * yk / r + r.ln() - nu * nu / sk - sk.ln());
            let gain = p / sk;
            m += gain * nu;
            p *= 1.0 - gain;
        }
        let k = k as isize;
        m = f * m + g * (early * u(k - 3) + late * u(k - 2));
        p = f * f * p + q;
        out.push((m, p, l));
    }
    out
}

/// The `ekf` on a record of spacing 1 with a dead time of two and a half samples is the
/// Kalman filter of the exact discretisation, written independently, to 1e-10, a gap of
/// missing samples included; so is the `ekf` on the same model with `[run] substeps` given
/// (it steps once a sample with the exact transition either way).
#[test]
fn the_ekf_on_a_coarse_record_is_the_kalman_filter_of_the_exact_discretisation() {
    let v = validated(FOPDT);
    assert!(v.model.exact_between_samples());
    let mut y: Vec<f64> = (0..300)
        .map(|k| (0.37 * k as f64).sin() * 0.8 + 0.1 * (1.3 * k as f64).cos())
        .collect();
    y[100..110].fill(f64::NAN);
    let want = exact_kalman(&y);
    for text in [
        FOPDT.to_string(),
        FOPDT.replace("dt      = 1.0", "dt      = 1.0\nsubsteps = 7"),
    ] {
        let v = validated(&text);
        let mut est = v.estimator(EstimatorSpec::new(Estimator::Ekf, 0)).unwrap();
        for (k, (yk, (m, p, l))) in y.iter().zip(&want).enumerate() {
            est.set_input(&[input(k)]).unwrap();
            est.step(&[*yk]).unwrap();
            assert_relative_eq!(est.m()[0], *m, epsilon = 1e-10, max_relative = 1e-10);
            assert_relative_eq!(est.p()[0], *p, epsilon = 1e-12, max_relative = 1e-10);
            assert_relative_eq!(est.loglik(), *l, epsilon = 1e-9, max_relative = 1e-10);
        }
    }
}

/// The chain steps its own linear system exactly between samples (model.md §4, "Exact
/// between samples"): with no delayed term it has no stages and is the Kalman filter of
/// the exact discretisation, written independently, to 1e-10 — whatever `[run] substeps`
/// says (it steps once a sample either way).
#[test]
fn the_chain_without_a_delayed_term_is_the_kalman_filter_of_the_exact_discretisation() {
    let y: Vec<f64> = (0..300).map(|k| (0.37 * k as f64).sin()).collect();
    let want = exact_kalman(&y);
    for text in [
        FOPDT.to_string(),
        FOPDT.replace("dt      = 1.0", "dt      = 1.0\nsubsteps = 1"),
    ] {
        let v = validated(&text);
        let mut est = v
            .estimator(EstimatorSpec::new(Estimator::ErlangChain, 0))
            .unwrap();
        for (k, (yk, (m, p, l))) in y.iter().zip(&want).enumerate() {
            est.set_input(&[input(k)]).unwrap();
            est.step(&[*yk]).unwrap();
            assert_relative_eq!(est.m()[0], *m, epsilon = 1e-10, max_relative = 1e-10);
            assert_relative_eq!(est.p()[0], *p, epsilon = 1e-12, max_relative = 1e-10);
            assert_relative_eq!(est.loglik(), *l, epsilon = 1e-9, max_relative = 1e-10);
        }
    }
}

/// `dx = (−0.5 x − 0.3 x(t − 2.5)) dt + dW`, `y_k = x(t_k) + v_k`: `@B@` the observation
/// noise factor, `@DT@` the record's spacing, `@SUB@` a `substeps` line or nothing.
const YEARLY: &str = r#"
[model]
delay   = 2.5
a0      = [0.0]
a       = [[-0.5]]
a_delay = [[-0.3]]
b       = [[1.0]]

[observation]
a0      = [0.0]
a       = [[1.0]]
b       = [[@B@]]
samples = "point"

[filter]
m0 = [0.0]
p0 = [[1.0]]

[run]
horizon = 60.0
dt      = @DT@
@SUB@
"#;

/// `spec` on the coarse record `coarse` consuming `y` against `spec` on `fine`, its
/// integration grid read at every step, the samples between missing: `m` and `P` to
/// `tolerance` (absolute, and a tenth of it relative), `ℓ` to 100 times it.
fn same_as_on_the_integration_grid(
    coarse: &Validated,
    fine: &Validated,
    spec: EstimatorSpec,
    y: &[f64],
    tolerance: f64,
) {
    let n = coarse.run.substeps;
    let (mut coarse, mut on_grid) = (
        coarse.estimator(spec).unwrap(),
        fine.estimator(spec).unwrap(),
    );
    for yk in y {
        coarse.step(&[*yk]).unwrap();
        on_grid.step(&[*yk]).unwrap();
        for _ in 1..n {
            on_grid.step(&[f64::NAN]).unwrap();
        }
        let close = |a: f64, b: f64, tol: f64| {
            assert_relative_eq!(a, b, epsilon = tol, max_relative = tol / 10.0)
        };
        close(coarse.m()[0], on_grid.m()[0], tolerance);
        close(coarse.p()[0], on_grid.p()[0], tolerance);
        close(coarse.loglik(), on_grid.loglik(), 100.0 * tolerance);
    }
}

/// `dx = (−0.5 x − 0.3 x(t − 2.5)) dt + dW` sampled yearly: the delay is two and a half
/// samples, a whole number of steps of the integration grid, and the `ekf` on the yearly
/// record *is* the `ekf` on that grid with the samples between missing — up to the
/// tolerance of its periodic steady state, which the other, not told the samples' period,
/// does not enter.
#[test]
fn a_state_delay_between_samples_is_the_ekf_on_the_integration_grid_with_the_samples_between_missing()
 {
    let v = validated(
        &YEARLY
            .replace("@B@", "0.5")
            .replace("@DT@", "1.0")
            .replace("@SUB@", ""),
    );
    let n = v.run.substeps;
    assert_eq!(
        n, 80,
        "ρ = 0.8: 80 steps a year, and 2.5 years whole steps of 1/80"
    );
    // the same system on the grid of 1/n, read at every step: b scaled so that a yearly
    // sample's noise is the same, R_fine / (1/n) = R / 1
    let b = format!("{:?}", 0.5 / (n as f64).sqrt());
    let dt = format!("{:?}", 1.0 / n as f64);
    let fine = validated(
        &YEARLY
            .replace("@B@", &b)
            .replace("@DT@", &dt)
            .replace("@SUB@", "substeps = 1"),
    );
    let y: Vec<f64> = (0..60).map(|k| (0.9 * k as f64).sin() * 1.5).collect();
    // the coarse one's gain converges to a periodic steady state (model.md §8), within its
    // tolerance of the full recursion
    same_as_on_the_integration_grid(&v, &fine, EstimatorSpec::new(Estimator::Ekf, 0), &y, 1e-10);
    // the chain steps its stages exactly: once a year, it is the chain stepped on the
    // integration grid with the samples between missing (e^{J} = (e^{J/n})^n), up to the
    // tolerance of its steady state
    same_as_on_the_integration_grid(
        &v,
        &fine,
        EstimatorSpec::new(Estimator::ErlangChain, 0),
        &y,
        1e-9,
    );
    // the Theorem 1 point form keeps the delay in whole samples, and says so
    let err = v
        .estimator(EstimatorSpec::new(Estimator::GaussianClosure, 0))
        .err()
        .expect("a delay of 2.5 samples")
        .to_string();
    assert!(err.contains("whole number of steps"), "{err}");
}

/// Stationary moments of an Ornstein–Uhlenbeck process simulated once a time unit: the
/// lag-one autocorrelation is `e^{a}` (Euler at the record's step would give `1 + a`),
/// and a fast stable rate (`a = −3`, where Euler at the step explodes as `(−2)^k`) stays
/// stable with variance `s² / (2|a|)`.
#[test]
fn the_simulation_of_a_coarse_record_is_the_continuous_process() {
    let ou = |a: f64| {
        format!(
            r#"
[model]
delay   = 1.0
a0      = [0.0]
a       = [[{a}]]
a_delay = [[0.0]]
b       = [[1.0]]

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = [0.1]
samples   = "point"

[truth]
x0      = [0.0]
history = [0.0]

[filter]
m0 = [0.0]
p0 = [[1.0]]
variant = "ekf"

[run]
horizon = 20000.0
dt      = 1.0
seed    = 11
"#
        )
    };
    for (a, tolerance) in [(-0.5_f64, 0.02), (-3.0, 0.01)] {
        let v = validated(&ou(a));
        let rec = Record::simulated(&v, 11).expect("a stable model stays stable");
        // the state column is not written to a record: the samples' noise is 0.1, so
        // estimate from y with its variance removed
        let y: Vec<f64> = rec.samples().map(|y| y[0]).collect();
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64;
        let cov1 = y
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (y.len() - 1) as f64;
        let x_var = var - 0.01;
        let stationary = 1.0 / (2.0 * a.abs());
        assert_relative_eq!(x_var, stationary, max_relative = 0.05);
        assert!(
            (cov1 / x_var - a.exp()).abs() < tolerance,
            "a = {a}: lag-one autocorrelation {} against e^a = {}",
            cov1 / x_var,
            a.exp()
        );
    }
}

/// The exact chain against the chain of Euler's steps on a fine grid — the same stages
/// discretised the other way, built directly ([`ErlangChain::new`], no exact transition)
/// with the samples between missing: it converges to the exact one at Euler's first order
/// (the distance falls fourfold from 200 to 800 steps a year) and comes within 0.01 sd.
#[test]
fn the_exact_chain_is_the_limit_of_the_euler_chain_on_finer_grids() {
    use tdfilter::estimators::{ErlangChain, RuntimeFilter};
    use tdfilter::nalgebra::Dyn;
    let coarse = validated(
        &YEARLY
            .replace("@B@", "0.5")
            .replace("@DT@", "1.0")
            .replace("@SUB@", ""),
    );
    let spec = EstimatorSpec::new(Estimator::ErlangChain, 0);
    let y: Vec<f64> = (0..60).map(|k| (0.9 * k as f64).sin() * 1.5).collect();
    let mut exact = coarse.estimator(spec).unwrap();
    let want: Vec<(f64, f64)> = y
        .iter()
        .map(|yk| {
            exact.step(&[*yk]).unwrap();
            (exact.m()[0], exact.p()[0])
        })
        .collect();
    let distance = |n: usize| {
        let fine = validated(
            &YEARLY
                .replace("@B@", &format!("{:?}", 0.5 / (n as f64).sqrt()))
                .replace("@DT@", &format!("{:?}", 1.0 / n as f64))
                .replace("@SUB@", "substeps = 1"),
        );
        let model = fine.model.to_model_in(Dyn(1), Dyn(1), 0.0).unwrap();
        let prior = fine.prior.resolved(fine.model.n).to_dim(Dyn(1)).unwrap();
        let grid = tdfilter::Grid::new(0.0, 1.0 / n as f64).unwrap();
        let mut euler = ErlangChain::new(model, &prior, grid, spec.stages()).unwrap();
        let mut worst = 0.0_f64;
        for (yk, (m, p)) in y.iter().zip(&want) {
            RuntimeFilter::step(&mut euler, &[*yk]).unwrap();
            for _ in 1..n {
                RuntimeFilter::step(&mut euler, &[f64::NAN]).unwrap();
            }
            worst = worst.max((RuntimeFilter::m(&euler)[0] - m).abs() / p.sqrt());
        }
        worst
    };
    let (d200, d800) = (distance(200), distance(800));
    eprintln!("the Euler chain from the exact one: {d200} sd at 200 steps a year, {d800} at 800");
    assert!(
        d800 < 0.01,
        "800 steps a year: {d800} sd from the exact chain"
    );
    assert!(
        d800 < d200 / 3.0,
        "Euler's first order: {d200} sd at 200 steps a year, {d800} at 800"
    );
}
