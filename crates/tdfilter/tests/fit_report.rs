//! What `fit` reports, against what it must never say: an interval that excludes its own
//! estimate, an optimum on a refused edge reported as interior, a record's last sample
//! left out.
#![cfg(feature = "optimise")]

use proptest::prelude::*;
use tdfilter::io::scenario::Scenario;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem, delay_estimate};
use tdfilter::{Estimator, EstimatorSpec};

/// The profile's shapes that broke the interval before: plateaus, sharp peaks on coarse
/// grids, failed candidates, ties.
fn profiles() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (2usize..40).prop_flat_map(|n| {
        (
            prop::collection::vec(0.01f64..1.0, n),
            prop::collection::vec(
                prop_oneof![
                    6 => -50.0f64..0.0,
                    1 => Just(-3.0),
                    1 => Just(f64::NEG_INFINITY),
                ],
                n,
            ),
            0usize..n,
            0.0f64..40.0,
        )
            .prop_map(|(steps, mut l, peak, height)| {
                let mut h = Vec::with_capacity(steps.len());
                let mut x = 0.1;
                for s in steps {
                    x += s;
                    h.push(x);
                }
                // a peak that may sit far above its neighbours (a coarse grid)
                l[peak] = height;
                (h, l)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn the_estimate_lies_in_its_own_interval((delays, loglik) in profiles()) {
        let Some(e) = delay_estimate(&delays, &loglik) else {
            prop_assert!(loglik.iter().all(|l| !l.is_finite()));
            return Ok(());
        };
        let lo = e.ci95.0.unwrap_or(delays[0]);
        let hi = e.ci95.1.unwrap_or(delays[delays.len() - 1]);
        prop_assert!(lo <= e.estimate && e.estimate <= hi, "{lo} <= {} <= {hi}", e.estimate);
        prop_assert!(lo <= e.grid_best.0 && e.grid_best.0 <= hi);
        let top = loglik.iter().copied().filter(|l| l.is_finite()).fold(f64::NEG_INFINITY, f64::max);
        prop_assert_eq!(e.grid_best.1, top);
        prop_assert!(e.loglik >= top);
        // every candidate inside the interval is within the threshold of the reference
        for (h, l) in delays.iter().zip(&loglik) {
            if lo < *h && *h < hi {
                prop_assert!(*l >= e.loglik - tdfilter::studies::fit::HALF_CHI2_95, "{h}: {l}");
            }
        }
        if !e.refined {
            prop_assert_eq!(e.estimate, e.grid_best.0);
        }
    }
}

#[test]
fn a_peak_far_above_its_coarse_neighbours_is_reported_as_coarse_not_extrapolated() {
    // The sunspot case: a parabola through these would peak > 1.92 above every candidate.
    let delays = [1.2, 1.5, 1.8, 2.1, 2.4];
    let loglik = [-40.0, -20.0, -2.0, -21.0, -45.0];
    let e = delay_estimate(&delays, &loglik).unwrap();
    assert!(e.coarse && !e.refined);
    assert_eq!(e.estimate, 1.8);
    let (lo, hi) = (e.ci95.0.unwrap(), e.ci95.1.unwrap());
    assert!(lo < 1.8 && 1.8 < hi && lo > 1.5 && hi < 2.1, "[{lo}, {hi}]");
}

fn scenario(obs_b: &str) -> Scenario {
    let text = include_str!("../../../examples/consistent-h1.toml")
        .replace("horizon = 20.0", "horizon = 4.0")
        .replace("b  = [[1.0]]", &format!("b  = [[{obs_b}]]"));
    Scenario::from_toml(&text).unwrap()
}

/// The record simulated by `s` with `seed`: every row's sample.
fn record(s: &Scenario, seed: u64) -> Record {
    Record::simulated(&s.validate().unwrap(), seed).unwrap()
}

#[test]
fn an_optimum_on_the_explicit_steps_edge_names_the_constraint_and_has_no_standard_error() {
    // Sensor noise 0.01 in truth; the closure refuses observation.b scales below
    // sqrt(dt λmax(P0 S)) = sqrt(0.005) = 0.07 (its first explicit step overshoots), so its
    // maximum is on that edge. The EKF has no such step: an interior optimum near 0.01.
    let rec = record(&scenario("0.01"), 5);
    let nominal = scenario("1.0");
    let fit = |e: Estimator| {
        let p = Problem::from_case(
            &nominal.validate().unwrap(),
            rec.clone(),
            EstimatorSpec::new(e, 0),
            vec![
                FittedConstant::ObservationNoise,
                FittedConstant::Parameter("theta".into()),
            ],
        )
        .unwrap();
        let points = p.profile(&[nominal.model.delay.unwrap()]).unwrap();
        p.report(&[nominal.model.delay.unwrap()], &points).unwrap()
    };
    let closure = fit(Estimator::GaussianClosure);
    let m = &closure.mle;
    let why = m.boundary[0]
        .as_deref()
        .expect("observation.b is on the edge");
    assert!(why.contains("λmax(P0 S)"), "{why}");
    assert!(m.values[0] > 0.07 && m.values[0] < 0.1, "{}", m.values[0]);
    assert_eq!(m.se[0], None);
    assert_eq!(m.ci95[0], None);
    assert!(m.refused.0 > 0);
    assert!(
        closure
            .warnings
            .iter()
            .any(|w| w.message.contains("observation.b") && w.message.contains("on a boundary")),
        "{:?}",
        closure.warnings
    );
    assert!(
        closure
            .warnings
            .iter()
            .any(|w| w.message.contains("refused")),
        "{:?}",
        closure.warnings
    );

    let ekf = fit(Estimator::Ekf);
    let m = &ekf.mle;
    assert_eq!(m.boundary, vec![None, None], "{:?}", ekf.warnings);
    let (lo, hi) = m.ci95[0].unwrap();
    assert!(0.0 < lo && lo < m.values[0] && m.values[0] < hi);
    assert!(
        lo < 0.012 && 0.008 < hi,
        "observation.b scale in [{lo}, {hi}]"
    );
}

#[test]
fn every_sample_counts_in_the_likelihood() {
    let s = scenario("1.0");
    let rec = record(&s, 3);
    let rows = rec.steps();
    let ll = |r: Record| {
        Problem::from_case(
            &s.validate().unwrap(),
            r,
            EstimatorSpec::new(Estimator::Ekf, 0),
            vec![],
        )
        .unwrap()
        .loglik(s.model.delay.unwrap(), &[])
        .unwrap()
        .loglik
    };
    let values = |r: &Record| -> Vec<f64> { r.samples().flatten().copied().collect() };
    let mut y = values(&rec);
    let base = ll(rec.clone());
    // the last sample moves the likelihood
    y[rows - 1] += 1.0;
    assert_ne!(ll(Record::new(0.0, 0.005, 1, y.clone()).unwrap()), base);
    // a last sample that is missing adds nothing: the record without it
    y[rows - 1] = f64::NAN;
    let without = Record::new(0.0, 0.005, 1, y[..rows - 1].to_vec()).unwrap();
    assert_eq!(ll(Record::new(0.0, 0.005, 1, y).unwrap()), ll(without));
}

#[test]
fn an_intensity_that_runs_to_zero_is_on_its_bound_and_the_others_keep_their_errors() {
    // θ is constant in truth: the maximum-likelihood intensity of its random walk is 0
    let s = scenario("1.0");
    let rec = record(&s, 11);
    let p = Problem::from_case(
        &s.validate().unwrap(),
        rec,
        EstimatorSpec::new(Estimator::GaussianClosure, 0),
        vec![
            FittedConstant::Intensity("theta".into()),
            FittedConstant::ModelNoise,
        ],
    )
    .unwrap();
    let points = p.profile(&[s.model.delay.unwrap()]).unwrap();
    let report = p.report(&[s.model.delay.unwrap()], &points).unwrap();
    let m = &report.mle;
    assert!(m.values[0] < 1e-4, "{}", m.values[0]);
    let why = m.boundary[0].as_deref().expect("on its bound");
    assert!(why.contains("lower bound 0"), "{why}");
    assert_eq!((m.se[0], m.ci95[0]), (None, None));
    // model.b is interior, with a finite, positive interval around it
    assert_eq!(m.boundary[1], None);
    let (lo, hi) = m.ci95[1].expect("model.b has an interval");
    assert!(0.0 < lo && lo < m.values[1] && m.values[1] < hi && hi.is_finite());
    assert!(
        report
            .warnings
            .iter()
            .all(|w| !w.message.contains("not positive definite")),
        "the others are not blamed: {:?}",
        report.warnings
    );
}
