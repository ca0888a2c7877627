//! Information that rests on one sample (model.md §9): the samples' log-densities add up
//! to the likelihood, and `fit` says when one sample carries a constant's information.
#![cfg(feature = "optimise")]

use approx::assert_relative_eq;
use tdfilter::case::Validated;
use tdfilter::io::scenario::Scenario;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem, Report};
use tdfilter::{Estimator, EstimatorSpec};

/// The yearly delayed oscillator of the coarse-record study (2000 samples, `x(0) = 0`
/// exactly, so its prior is `p0 = 1e-6`).
fn oscillator() -> Validated {
    let text = include_str!("../../../docs/data/coarse-oscillator.toml");
    Scenario::from_toml(text).unwrap().validate().unwrap()
}

fn problem(v: &Validated, seed: u64) -> Problem {
    let record = Record::simulated(v, seed).unwrap();
    let fit: Vec<FittedConstant> = ["a", "b", "s", "sigma_v"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    Problem::from_case(v, record, EstimatorSpec::new(Estimator::Ekf, 0), fit).unwrap()
}

/// The fit at one delay, `h = 2.1`.
fn report(problem: &Problem) -> Report {
    let delays = [2.1];
    let points = problem.profile(&delays).unwrap();
    problem.report(&delays, &points).unwrap()
}

fn one_sample_warnings(report: &Report) -> Vec<&str> {
    report
        .warnings
        .iter()
        .map(|w| w.message.as_str())
        .filter(|m| m.contains("rests on one sample"))
        .collect()
}

/// `Σ_k ℓ_k` is the likelihood of the record (model.md §9), term by term from the
/// estimator's running `ℓ` and each sample's no-signal density.
#[test]
fn the_samples_log_densities_add_up_to_the_likelihood() {
    let v = oscillator();
    let problem = problem(&v, 21);
    let values = [-0.6, -0.3, 1.1, 0.4];
    let terms = problem.sample_logliks(2.1, &values).unwrap();
    let total = problem.loglik(2.1, &values).unwrap().loglik;
    assert_eq!(terms.len(), 2000);
    assert_relative_eq!(terms.iter().sum::<f64>(), total, max_relative = 1e-9);
    // the first sample is predicted by the prior alone: N(y_0; m0 = 0, p0 + σ_v²)
    let y0 = Record::simulated(&v, 21).unwrap().sample(0).unwrap()[0];
    let var = 1e-6 + 0.4 * 0.4;
    let first = -0.5 * ((2.0 * std::f64::consts::PI * var).ln() + y0 * y0 / var);
    assert_relative_eq!(terms[0], first, max_relative = 1e-9);
}

/// Seed 21 of the simulate → fit loop: its first sample `y_0 = −0.012` lies at the prior's
/// mean, so `N(y_0; 0, p0 + σ_v²)` alone puts `σ̂_v` at `|y_0|` (the rest of the record
/// barely tells observation from state noise) — a precise-looking `σ_v` interval against
/// a truth of 0.5 (docs/identification.md, "Coarse records"). `fit` must say so; seed 0,
/// whose `σ̂_v` the record locates, must not.
#[test]
fn a_constant_that_one_sample_measures_is_said_to_rest_on_it() {
    let v = oscillator();
    let warned = report(&problem(&v, 21));
    let sigma_v = warned.names.iter().position(|n| n == "sigma_v").unwrap();
    let y0 = Record::simulated(&v, 21).unwrap().sample(0).unwrap()[0];
    assert_relative_eq!(warned.mle.values[sigma_v], y0.abs(), max_relative = 0.05);
    let said = one_sample_warnings(&warned);
    assert_eq!(said.len(), 1, "{:?}", warned.warnings);
    assert!(said[0].starts_with("sigma_v = "), "{}", said[0]);
    assert!(said[0].contains("t = 0 carries") && said[0].contains("start = \"diffuse\""));

    let located = report(&problem(&v, 0));
    assert!(
        one_sample_warnings(&located).is_empty(),
        "{:?}",
        located.warnings
    );
}
