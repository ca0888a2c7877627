//! A delay profile: restarted filters against fresh ones, warm starts against threads and
//! cold starts.
#![cfg(feature = "optimise")]

use tdfilter::io::scenario::Scenario;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem};
use tdfilter::{Estimator, EstimatorSpec};

#[test]
fn a_restarted_filter_gives_the_profile_of_one_built_per_delay_bit_for_bit() {
    let text = include_str!("../../../examples/consistent-h1.toml")
        .replace("horizon = 20.0", "horizon = 4.0");
    let scenario = Scenario::from_toml(&text).unwrap();
    let v = scenario.validate().unwrap();
    let simulated = Record::simulated(&v, 2).unwrap();
    let mut y: Vec<f64> = simulated.samples().flatten().copied().collect();
    y[7] = f64::NAN; // and a missing sample
    let record = Record::new(0.0, v.run.dt, 1, y).unwrap();
    for e in [Estimator::GaussianClosure, Estimator::Paper] {
        let p = Problem::from_case(
            &scenario.validate().unwrap(),
            record.clone(),
            EstimatorSpec::new(e, 0),
            vec![],
        )
        .unwrap();
        // longest first, then shorter and longer ones again
        let delays = [1.5, 0.5, 1.0, 1.25, 0.75, 1.5];
        let profile = p.profile(&delays).unwrap();
        for (h, r) in &profile {
            let fresh = p.loglik(*h, &[]).unwrap();
            let restarted = r.as_ref().unwrap();
            assert_eq!(restarted.evaluation, fresh, "{e} at h = {h}");
        }
    }
}

#[cfg(feature = "parallel")]
#[test]
fn a_warm_started_profile_is_the_same_whatever_the_thread_count_and_finds_the_cold_optima() {
    let text = include_str!("../../../examples/delayed-feedback.toml")
        .replace("horizon = 50.0", "horizon = 10.0");
    let scenario = Scenario::from_toml(&text).unwrap();
    let v = scenario.validate().unwrap();
    let record = Record::simulated(&v, 3).unwrap();
    let theta: FittedConstant = "theta".parse().unwrap();
    let p = Problem::from_case(
        &scenario.validate().unwrap(),
        record,
        EstimatorSpec::new(Estimator::Ekf, 0),
        vec![theta],
    )
    .unwrap();
    let delays: Vec<f64> = (0..12).map(|i| 1.2 + 0.02 * i as f64).collect();
    let on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| p.profile(&delays).unwrap())
    };
    let (one, two) = (on(1), on(2));
    for ((h, a), (_, b)) in one.iter().zip(&two) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        // bit-identity is the point: the runs, not the threads, decide the starts
        assert_eq!(a.values, b.values, "at h = {h}");
        assert_eq!(a.evaluation.loglik, b.evaluation.loglik, "at h = {h}");
        // a warm start finds the optimum a cold one finds (within the optimiser's
        // tolerance: a small fraction of the standard error)
        let cold = p.maximise(*h).unwrap();
        let se = cold.se[0].unwrap();
        assert!(
            (a.values[0] - cold.values[0]).abs() < 0.01 * se,
            "at h = {h}"
        );
        assert!(
            (a.evaluation.loglik - cold.evaluation.loglik).abs() < 1e-5,
            "at h = {h}"
        );
    }
}
