//! The point-sample form of the Theorem 1 filters (model.md §4, "Point samples"): on
//! yearly samples they run, reduce to the exact Kalman filter of a sampled
//! Ornstein–Uhlenbeck process, and stay within the distance model.md states of the exact
//! filter of the delay system (the `ekf` on a fine grid, the samples between missing).
#![cfg(feature = "scenario")]

use tdfilter::io::scenario::{Scenario, Validated};
use tdfilter::run::Record;
use tdfilter::{Estimator, EstimatorSpec};

/// `dx = (a x + b x(t-h)) dt + s dW`, `y_k = x(t_k) + v_k`, `sd v_k = 0.5`, sampled yearly
/// (`dt = 1`), `h = 2` years: rates of order one against the spacing.
const YEARLY: &str = r#"
[model]
delay   = 2.0
a0      = [0.0]
a       = [[-0.5]]
a_delay = [[-0.3]]
b       = [[1.0]]

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = [0.5]
samples   = "point"

[truth]
x0      = [0.0]
history = [0.0]

[filter]
m0 = [0.0]
p0 = [[1.0]]

[run]
horizon = 200.0
dt      = 1.0
seed    = 1
"#;

/// The Theorem 1 filters.
const THEOREM1: [Estimator; 3] = [
    Estimator::Paper,
    Estimator::GaussianClosure,
    Estimator::PaperHeldPtd,
];

fn validated(text: &str) -> Validated {
    Scenario::from_toml(text)
        .expect("a valid scenario")
        .validate()
        .expect("a valid model")
}

/// The same model on the grid `dt = 1 / per_year`.
fn fine(text: &str, per_year: usize) -> Validated {
    validated(&text.replace(
        "dt      = 1.0",
        &format!("dt      = {}", 1.0 / per_year as f64),
    ))
}

/// A yearly record of the continuous system: simulated on the grid of `per_year` steps a
/// year (the truth's Euler step then small), every `per_year`-th sample kept.
fn yearly_record(text: &str, per_year: usize, seed: u64) -> Record {
    let full = Record::simulated(&fine(text, per_year), seed).unwrap();
    let y: Vec<f64> = full.samples().step_by(per_year).map(|y| y[0]).collect();
    Record::new(0.0, 1.0, 1, y).unwrap()
}

/// `(m, P, ℓ)` after each sample of `record` (the prediction of the next sample's time).
fn run(v: &Validated, estimator: Estimator, record: &Record) -> Vec<(f64, f64, f64)> {
    let mut est = v
        .estimator(EstimatorSpec::new(estimator, 0))
        .expect("built");
    record
        .samples()
        .map(|y| {
            est.step(y).expect("no divergence");
            (est.m()[0], est.p()[0], est.loglik())
        })
        .collect()
}

/// The same samples for the `ekf` on the fine grid: each yearly sample at its time, the
/// `per_year - 1` grid times between missing; read at the yearly times.
fn exact(text: &str, per_year: usize, record: &Record) -> Vec<(f64, f64, f64)> {
    let v = fine(text, per_year);
    let mut est = v.estimator(EstimatorSpec::new(Estimator::Ekf, 0)).unwrap();
    record
        .samples()
        .map(|y| {
            est.step(y).unwrap();
            for _ in 1..per_year {
                est.step(&[f64::NAN]).unwrap();
            }
            (est.m()[0], est.p()[0], est.loglik())
        })
        .collect()
}

#[test]
fn the_derivative_form_cannot_read_yearly_samples_and_the_point_form_can() {
    let derivative = validated(&YEARLY.replace("samples   = \"point\"\n", ""));
    let err = derivative
        .estimator(EstimatorSpec::new(Estimator::GaussianClosure, 0))
        .err()
        .expect("the explicit step must overshoot")
        .to_string();
    assert!(err.contains("overshoots"), "{err}");
    let v = validated(YEARLY);
    let record = yearly_record(YEARLY, 50, 3);
    for e in THEOREM1 {
        let out = run(&v, e, &record);
        assert_eq!(out.len(), record.steps(), "{e}: every sample used");
        assert!(
            out.iter()
                .all(|(m, p, l)| m.is_finite() && *p > 0.0 && l.is_finite()),
            "{e}"
        );
    }
}

/// With no delayed term, `dx = a x dt + s dW` sampled every `dt` is the AR(1) process
/// `x_{k+1} = e^{a dt} x_k + w_k`, `Var w = s² (e^{2 a dt} − 1) / (2a)`: its Kalman filter,
/// written here in closed form, is the exact filter, and every point-sample form must
/// equal it, gaps included, up to the sub-steps' error (`ρ δ = 1e-3`; measured: 3.6e-4 of a standard deviation in `m`, 4.4e-4 relative in
/// `P`, 5.4e-3 in `ℓ` after 200 samples).
#[test]
fn without_the_delayed_term_the_point_form_is_the_kalman_filter_of_the_sampled_process() {
    let text = YEARLY.replace("a_delay = [[-0.3]]", "a_delay = [[0.0]]");
    let v = validated(&text);
    // a gap of five years: pure predictions (model.md §10)
    let mut y: Vec<f64> = yearly_record(&text, 50, 7)
        .samples()
        .map(|y| y[0])
        .collect();
    y[20..25].fill(f64::NAN);
    let record = Record::new(0.0, 1.0, 1, y).unwrap();
    let (a, s2, r) = (-0.5_f64, 1.0, 0.25);
    let (f, q) = (a.exp(), s2 * ((2.0 * a).exp() - 1.0) / (2.0 * a));
    let (mut m, mut p, mut l) = (0.0, 1.0, 0.0);
    let mut kalman = Vec::new();
    for y in record.samples() {
        if y[0].is_nan() {
            (m, p) = (f * m, f * f * p + q);
            kalman.push((m, p, l));
            continue;
        }
        let s = p + r;
        let nu = y[0] - m;
        // the log-density against the no-signal law N(0, r) (model.md §9)
        l += 0.5 * (y[0] * y[0] / r + r.ln() - nu * nu / s - s.ln());
        let g = p / s;
        m = f * (m + g * nu);
        p = f * f * (1.0 - g) * p + q;
        kalman.push((m, p, l));
    }
    for e in THEOREM1 {
        let out = run(&v, e, &record);
        for (k, ((m, p, l), (mk, pk, lk))) in out.iter().zip(&kalman).enumerate() {
            assert!(
                (m - mk).abs() <= 1e-3 * pk.sqrt(),
                "{e} m at {k}: {m} vs {mk}"
            );
            assert!((p / pk - 1.0).abs() <= 1e-3, "{e} P at {k}: {p} vs {pk}");
            assert!(
                (l - lk).abs() <= 1e-3 * (k + 1) as f64,
                "{e} ℓ at {k}: {l} vs {lk}"
            );
        }
    }
}

/// The distance to the exact filter of the delay system that model.md §4 states,
/// measured over 20 seeds of 200 yearly samples, from `t = 2h` on: the root-mean-square
/// of the means' difference in the exact filter's standard deviations, the largest
/// relative difference of the variances, and the log-likelihood's difference per sample
/// (measured: 0.125–0.126, 1.5–1.7 %, 0.019–0.021; the same with 100 steps a year). The
/// `ekf` on the record's own spacing (`[run] substeps = 1`), whose Euler transition is one
/// year long, is farther; on its integration grid (model.md §4, the default) it is the
/// exact filter up to the grid's error (measured: 0.0003, 0.09 %, 5e-5).
#[test]
fn the_point_form_stays_within_its_stated_distance_of_the_exact_filter() {
    let v = validated(YEARLY);
    let on_its_spacing = validated(&YEARLY.replace("seed    = 1", "seed    = 1\nsubsteps = 1"));
    let per_year = 50;
    let distance = |v: &Validated, e: Estimator| {
        let (mut sq, mut count, mut var_max, mut loglik_max) = (0.0, 0usize, 0.0_f64, 0.0_f64);
        for seed in 0..20 {
            let record = yearly_record(YEARLY, per_year, seed);
            let (point, truth) = (run(v, e, &record), exact(YEARLY, per_year, &record));
            for ((m, p, _), (me, pe, _)) in point.iter().zip(&truth).skip(4) {
                sq += ((m - me) / pe.sqrt()).powi(2);
                count += 1;
                var_max = var_max.max((p / pe - 1.0).abs());
            }
            let (l, le) = (point.last().unwrap().2, truth.last().unwrap().2);
            loglik_max = loglik_max.max((l - le).abs() / record.steps() as f64);
        }
        let rms = (sq / count as f64).sqrt();
        eprintln!("{e}: rms {rms:.4}, variance {var_max:.4}, loglik/sample {loglik_max:.5}");
        (rms, var_max, loglik_max)
    };
    let coarse = distance(&on_its_spacing, Estimator::Ekf);
    let (rms, var_max, loglik_max) = distance(&v, Estimator::Ekf);
    assert!(
        rms <= 0.01 && var_max <= 0.01 && loglik_max <= 1e-3,
        "the ekf on its integration grid: {rms}, {var_max}, {loglik_max}"
    );
    for e in THEOREM1 {
        let (rms, var_max, loglik_max) = distance(&v, e);
        assert!(rms <= 0.15, "{e}: rms {rms}");
        assert!(var_max <= 0.03, "{e}: variance {var_max}");
        assert!(loglik_max <= 0.03, "{e}: loglik {loglik_max}");
        assert!(
            rms < coarse.0 && loglik_max < coarse.2,
            "{e} is closer than the ekf at the record's spacing: {rms} vs {coarse:?}"
        );
    }
}
