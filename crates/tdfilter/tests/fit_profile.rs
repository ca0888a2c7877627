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

/// The ENSO model with two delays (examples/elnino-two-delays.toml) simulated at a = 0.2,
/// b = −0.3 (h = 1), c = −0.15 (h2 = 6) for 2,000 months, `a, b, c` to fit.
fn two_delay_problem() -> Problem {
    let text = include_str!("../../../examples/elnino-two-delays.toml")
        .replace("horizon = 731.0", "horizon = 1999.0")
        .replace(
            "history = [0.0]",
            "history = [0.0]\nparameters = { a = 0.2, b = -0.3, c = -0.15 }",
        );
    let scenario = Scenario::from_toml(&text).unwrap();
    let v = scenario.validate().unwrap();
    let record = Record::simulated(&v, 5).unwrap();
    let constants: Vec<FittedConstant> =
        ["a", "b", "c"].iter().map(|c| c.parse().unwrap()).collect();
    Problem::from_case(&v, record, EstimatorSpec::new(Estimator::Ekf, 0), constants).unwrap()
}

#[test]
fn newtons_climb_from_a_neighbours_optimum_reaches_the_simplexs_optimum_in_fewer_evaluations() {
    use tdfilter::studies::fit::DelayKind;
    let p = two_delay_problem();
    let at = |h2: f64| p.at_delay(DelayKind::Further(0), h2).unwrap();
    let neighbour = at(6.0).maximise(1.0).unwrap();
    assert!(p.has_full_covariance(&neighbour));
    for h2 in [7.0, 9.0] {
        let cell = at(h2);
        let e0 = p.evaluations();
        let near = cell
            .maximise_near(1.0, &neighbour, Some(&neighbour))
            .unwrap();
        let e1 = p.evaluations();
        let cold = cell.maximise(1.0).unwrap();
        let e2 = p.evaluations();
        // at least the simplex's optimum (which stops at a spread of 1e-7 in ℓ), a small
        // fraction of a standard error from it, with the same information
        assert!(
            near.evaluation.loglik >= cold.evaluation.loglik - 1e-7,
            "h2 = {h2}: {} against {}",
            near.evaluation.loglik,
            cold.evaluation.loglik
        );
        for i in 0..3 {
            let se = cold.se[i].unwrap();
            assert!(
                (near.values[i] - cold.values[i]).abs() < 0.01 * se,
                "h2 = {h2}, constant {i}"
            );
            let rel = (near.se[i].unwrap() - se).abs() / se;
            assert!(
                rel < 1e-3,
                "h2 = {h2}, constant {i}: se {} against {se}",
                near.se[i].unwrap()
            );
        }
        assert!(
            e1 - e0 < e2 - e1,
            "h2 = {h2}: {} evaluations against the simplex's {}",
            e1 - e0,
            e2 - e1
        );
    }
    // without a curvature the simplex climbs, from the neighbour's optimum
    let plain = at(7.0).maximise_near(1.0, &neighbour, None).unwrap();
    let warm = at(7.0).maximise_from(1.0, Some(&neighbour.values)).unwrap();
    assert_eq!(plain, warm);
}

#[cfg(feature = "parallel")]
#[test]
fn a_joint_profile_is_the_same_whatever_the_thread_count() {
    use tdfilter::studies::fit::DelayKind;
    let p = two_delay_problem();
    let on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            p.joint_profile(&[1.0, 2.0, 3.0], DelayKind::Further(0), &[5.0, 6.0, 7.0])
                .unwrap()
        })
    };
    let (one, two) = (on(1), on(2));
    // bit-identity is the point: each cell's start is its neighbour row's optimum
    assert_eq!(one.loglik, two.loglik);
    assert_eq!(one.report.mle.values, two.report.mle.values);
}
