//! The edges of the joint profile and of the limits (issue 40): a joint grid with cells
//! where the estimator fails says so, and only where the failure is real; a known input's
//! dead-time history is sized by the run and counted in the memory limit.
#![cfg(feature = "optimise")]

#[macro_use]
mod common;

use tdfilter::io::scenario::Scenario;
use tdfilter::run::Record;
use tdfilter::studies::fit::{FittedConstant, Problem, WarningKind};
use tdfilter::{Error, Estimator, EstimatorSpec};

/// `dx = (a x + b x(t-h) + g u(t-τ)) dt + s dW` with `a = -0.1`, `b = -1`: stable for
/// `h` below about 1.68 (the root of `λ = a + b e^{-λh}` crosses the imaginary axis at
/// `ω = 0.995`, `ωh = arccos(-0.1)`), so the stationary start is refused above it.
const FEEDBACK: &str = concat!(
    r#"
[model]
delay       = 1.0
a0          = [0.0]
a           = [[-0.1]]
a_delay     = [[-1.0]]
b           = [[0.3]]
bu_delay    = [["g"]]
input_delay = 0.6

[observation]
a0        = [0.0]
a         = [[1.0]]
noise_std = [0.1]

[parameters.g]
value = 0.5

[input]
kind   = "prbs"
period = 2.0
seed   = 3

"#,
    scalar_stationary_ekf!(),
    r#"
[run]
horizon = 60.0
dt      = 0.2
seed    = 4
"#
);

#[test]
fn a_joint_grid_with_holes_says_so_and_every_hole_is_a_real_failure() {
    let s = Scenario::from_toml(FEEDBACK).unwrap();
    let v = s.validate().unwrap();
    let record = Record::simulated(&v, 4).unwrap();
    let g = vec!["g".parse::<FittedConstant>().unwrap()];
    let problem = Problem::from_case(
        &s.validate().unwrap(),
        record.clone(),
        EstimatorSpec::new(Estimator::Ekf, 0),
        g.clone(),
    )
    .unwrap();
    let (hs, taus) = ([0.4, 1.0, 2.2], [0.4, 0.8]);
    let joint = problem
        .joint_profile(&hs, tdfilter::studies::fit::DelayKind::Input, &taus)
        .unwrap();
    let holes: Vec<(f64, f64)> = taus
        .iter()
        .enumerate()
        .flat_map(|(i, &tau)| {
            let row = &joint.loglik[i];
            hs.iter()
                .enumerate()
                .filter(move |&(j, _)| !row[j].is_finite())
                .map(move |(_, &h)| (h, tau))
        })
        .collect();
    assert_eq!(
        holes,
        [(2.2, 0.4), (2.2, 0.8)],
        "the unstable delay's cells are the holes: {:?}",
        joint.loglik
    );
    let said: Vec<&str> = joint
        .report
        .warnings
        .iter()
        .filter(|w| w.kind == WarningKind::Grid && w.message.contains("candidate pairs (h, τ)"))
        .map(|w| w.message.as_str())
        .collect();
    assert_eq!(said.len(), 1, "{:?}", joint.report.warnings);
    assert!(
        said[0].starts_with(&format!(
            "{} of {} candidate pairs",
            holes.len(),
            hs.len() * taus.len()
        )),
        "{}",
        said[0]
    );
    // a hole fails from the scenario's values too: no cell was given up on a bad warm start
    for &(h, tau) in &holes {
        let text = FEEDBACK.replace("input_delay = 0.6", &format!("input_delay = {tau}"));
        let at = Scenario::from_toml(&text).unwrap();
        let alone = Problem::from_case(
            &at.validate().unwrap(),
            record.clone(),
            EstimatorSpec::new(Estimator::Ekf, 0),
            g.clone(),
        )
        .unwrap();
        assert!(alone.maximise(h).is_err(), "({h}, {tau}) fits alone");
    }
}

#[test]
fn a_dead_time_history_is_sized_by_the_run_and_counted_in_the_limit() {
    let long = FEEDBACK
        .replace("input_delay = 0.6", "input_delay = 4000.0")
        .replace("horizon = 60.0", "horizon = 2000.0");
    let v = Scenario::from_toml(&long).unwrap().validate().unwrap();
    let spec = |steps: usize| {
        EstimatorSpec::new(Estimator::Ekf, 0)
            .horizon(steps)
            .max_memory(60_000)
    };
    // 10,000 steps: 10,002 inputs of 8 bytes, above a limit of 60 kB
    match v.estimator(spec(10_000)) {
        Err(Error::MemoryLimit { what, needed, .. }) => {
            assert!(what.contains("history of the known input"), "{what}");
            assert!(needed >= 80_016, "{needed}");
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
    // 100 steps: 102 inputs, whatever the dead time (the 20,000 steps of 4000 / 0.2)
    assert!(v.estimator(spec(100)).is_ok());
    let bytes = tdfilter::estimators::input_history_bytes(&v.model, v.grid(), Some(100)).unwrap();
    assert_eq!(bytes, 102 * 8);
}

/// A fit cancelled (an interrupt) while its optimiser evaluates its first simplex stops
/// with `Cancelled`: argmin's Nelder–Mead unwraps the costs of its first simplex, so a
/// cost that failed there was a panic on a worker thread.
#[test]
fn a_fit_cancelled_in_its_first_simplex_is_cancelled_not_a_panic() {
    let s = Scenario::from_toml(FEEDBACK).unwrap();
    let record = Record::simulated(&s.validate().unwrap(), 4).unwrap();
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let problem = Problem::from_case(
        &s.validate().unwrap(),
        record,
        EstimatorSpec::new(Estimator::Ekf, 0),
        vec!["g".parse().unwrap()],
    )
    .unwrap()
    .cancel_on(flag);
    assert!(matches!(problem.maximise(1.0), Err(Error::Cancelled)));
    let points = problem.profile(&[0.4, 1.0]).unwrap();
    assert!(
        points
            .iter()
            .all(|(_, r)| matches!(r, Err(Error::Cancelled)))
    );
}

/// `fit`'s default estimator is the `ekf` only where its augmented covariance at the
/// longest delay it will run with fits the memory limit (it grows with the square of the
/// delay); otherwise the scenario's default, whose likelihood the report calls approximate.
#[test]
fn the_default_ekf_is_sized_at_the_longest_candidate_delay() {
    let text = FEEDBACK.replace("variant = \"ekf\"\n", "");
    let s = Scenario::from_toml(&text).unwrap();
    let v = s.validate().unwrap();
    assert!(!v.estimator_named);
    let g = vec!["g".parse::<FittedConstant>().unwrap()];
    let spec = EstimatorSpec::new(v.estimator, 0).max_memory(1 << 20);
    let at = |longest: f64| {
        tdfilter::studies::fit::fit_spec(spec, false, &s.system(), &g, v.run.dt, longest)
            .unwrap()
            .estimator
    };
    // 1 + 5 lags at h = 1: kilobytes; 1 + 10,000 lags at h = 2000: hundreds of megabytes
    assert_eq!(at(1.0), Estimator::Ekf);
    assert_eq!(at(2000.0), Estimator::Paper);
    // an estimator named is kept whatever its memory
    let named = tdfilter::studies::fit::fit_spec(spec, true, &s.system(), &g, v.run.dt, 1.0);
    assert_eq!(named.unwrap().estimator, Estimator::Paper);
}
