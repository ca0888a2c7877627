//! The profile over several modes (model.md §9): a candidate's optimum is the maximum
//! over the constants, so no neighbour's optimum is more likely there.
#![cfg(feature = "optimise")]

use tdfilter::io::scenario::Scenario;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem, candidates};
use tdfilter::{Estimator, EstimatorSpec};

/// A profile is `max_θ ℓ(h, θ)` at each candidate, so no candidate's optimum is more likely
/// at a neighbour than the neighbour's own (model.md §9, "The profile over several modes").
/// The yearly oscillator of 300 samples (simulated with seed 1) has two modes in its
/// constants; its warm-started sweep alone leaves h = 1.6 and 1.7 in the lower one.
#[test]
fn no_candidates_optimum_is_more_likely_at_a_neighbour_than_the_neighbours_own() {
    let text = include_str!("../../../docs/data/coarse-oscillator.toml")
        .replace("horizon = 1999.0", "horizon = 299.0");
    let v = Scenario::from_toml(&text).unwrap().validate().unwrap();
    let record = Record::simulated(&v, 1).unwrap();
    let fit: Vec<FittedConstant> = ["a", "b", "s", "sigma_v"]
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let spec = EstimatorSpec::new(Estimator::Ekf, 0);
    let problem = Problem::from_case(&v, record, spec, fit).unwrap();
    let delays = candidates(1.5, 2.5, 0.1, v.delay_step(1.0)).unwrap();
    let profile = problem.profile(&delays).unwrap();
    let mle = |i: usize| profile[i].1.as_ref().unwrap();
    for i in 0..delays.len() {
        for j in [i.wrapping_sub(1), i + 1] {
            if j >= delays.len() {
                continue;
            }
            let there = problem.loglik(delays[i], &mle(j).values).unwrap().loglik;
            let own = mle(i).evaluation.loglik;
            assert!(
                there <= own + 1e-3,
                "at h = {}: the optimum of h = {} gives ℓ = {there}, its own {own}",
                delays[i],
                delays[j]
            );
        }
    }
}
