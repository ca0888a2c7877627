//! A model written without the fields it does not use (issue 44): no `delay` and
//! `a_delay` without delayed feedback, no `a0` (zeros), no `[run] horizon` where the record
//! gives the length. It means exactly the model with those fields written out.

use tdfilter::io::scenario::{Scenario, json_to_toml};
use tdfilter::run::Record;
use tdfilter::studies::fit::Problem;
use tdfilter::{Error, Estimator, EstimatorSpec};

/// A first-order plant with dead time, every field it does not use left out.
const MINIMAL: &str = r#"
[model]
a           = [["a"]]
b           = [[0.2]]
bu_delay    = [[0.5]]
input_delay = 0.3

[observation]
a         = [[1.0]]
noise_std = [0.1]
samples   = "point"

[parameters.a]
value = -0.5

[filter]
m0      = [0.0]
p0      = [[1.0]]
variant = "ekf"

[run]
dt = 0.1
"#;

/// The same with every field written: a delay of one step `dt` of the record's grid, a
/// zero `a_delay`, zero `a0`s.
fn explicit() -> String {
    MINIMAL
        .replace(
            "[model]\n",
            "[model]\ndelay = 0.1\na0 = [0.0]\na_delay = [[0.0]]\n",
        )
        .replace("[observation]\n", "[observation]\na0 = [0.0]\n")
        .replace("dt = 0.1\n", "dt = 0.1\nhorizon = 30.0\n")
}

fn with_truth(text: &str) -> String {
    format!(
        "{text}\n[truth]\nx0 = [0.0]\nhistory = [0.0]\n\n[input]\nkind = \"prbs\"\nperiod = 2.0\nseed = 3\n"
    )
}

fn ekf() -> EstimatorSpec {
    EstimatorSpec::new(Estimator::Ekf, 0)
}

#[test]
fn a_model_without_delay_a_delay_a0_and_horizon_filters_and_fits_as_the_explicit_one() {
    let full = Scenario::from_toml(&with_truth(&explicit()))
        .unwrap()
        .validate()
        .unwrap();
    let record = Record::simulated(&full, 7).unwrap();
    let minimal = Scenario::from_toml(MINIMAL).unwrap().validate().unwrap();
    assert_eq!(minimal.run.steps, None);
    assert_eq!(minimal.run.substeps, 5);
    assert_eq!(minimal.model, full.model, "the same extended model");
    assert_eq!(minimal.run.delays, full.run.delays);

    // the filter over the record: the same numbers, bit for bit
    let spec = ekf().horizon(record.steps());
    let (mut a, mut b) = (
        minimal.estimator(spec).unwrap(),
        full.estimator(spec).unwrap(),
    );
    for (k, y) in record.samples().enumerate() {
        let u = record.input(k).unwrap();
        a.set_input(u).unwrap();
        b.set_input(u).unwrap();
        a.step(y).unwrap();
        b.step(y).unwrap();
    }
    assert_eq!(a.m(), b.m());
    assert_eq!(a.loglik().to_bits(), b.loglik().to_bits());

    // the fit of `a`: the same estimate
    let constants = vec!["a".parse().unwrap()];
    let p = Problem::from_case(&minimal, record.clone(), ekf(), constants.clone()).unwrap();
    let q = Problem::from_case(&full, record, ekf(), constants).unwrap();
    assert_eq!(p.delay(), 0.1, "the delay no term reads: one step");
    let (fa, fb) = (
        p.maximise(p.delay()).unwrap(),
        q.maximise(q.delay()).unwrap(),
    );
    assert_eq!(fa.values, fb.values);
    assert!((fa.values[0] + 0.5).abs() < 0.3, "{:?}", fa.values);
}

#[test]
fn a_delay_without_its_delay_is_refused_naming_model_delay() {
    let text = MINIMAL.replace("[model]\n", "[model]\na_delay = [[0.1]]\n");
    let e = Scenario::from_toml(&text).unwrap().validate().unwrap_err();
    assert!(
        matches!(&e, Error::Invalid { what, message } if what == "model.delay" && message.contains("a_delay")),
        "{e}"
    );
    // with its delay it is the delayed term it says
    let text = text.replace("[model]\n", "[model]\ndelay = 0.5\n");
    let v = Scenario::from_toml(&text).unwrap().validate().unwrap();
    assert_eq!(v.model.delays.state, 0.5);
}

#[test]
fn a_simulation_without_a_horizon_is_refused_naming_run_horizon() {
    let v = Scenario::from_toml(&with_truth(MINIMAL))
        .unwrap()
        .validate()
        .unwrap();
    for e in [
        v.simulation(1).err().unwrap(),
        Record::simulated(&v, 1).unwrap_err(),
    ] {
        assert!(
            matches!(&e, Error::Invalid { what, .. } if what == "run.horizon"),
            "{e}"
        );
    }
}

#[test]
fn a_generated_scenario_s_errors_name_the_key_path_not_a_line() {
    let base = r#"{"model": {"a": [[-1.0]], "b": [[1.0]]},
        "observation": {"a": [[1.0]], "b": [[1.0]]},
        "filter": {"m0": [0.0], "p0": [[1.0]]}, "run": {"dt": 0.1}}"#;
    let message = |json: &str| {
        let text = json_to_toml(json).unwrap();
        Scenario::from_generated_toml(&text)
            .unwrap_err()
            .to_string()
    };
    assert!(Scenario::from_generated_toml(&json_to_toml(base).unwrap()).is_ok());
    for (json, starts) in [
        (
            base.replace(r#""dt": 0.1"#, r#""dt": 0.1, "horizn": 1.0"#),
            "run.horizn: unknown field `horizn`",
        ),
        (
            base.replace(r#""a": [[-1.0]]"#, r#""a": [[-1.0, [2.0]]]"#),
            "model.a[0][1]: invalid type",
        ),
        (
            base.replace(
                r#""observation": {"a": [[1.0]], "b": [[1.0]]}"#,
                r#""observation": {"a": [[1.0]], "c": [[1.0]]}"#,
            ),
            "observation.c: unknown field `c`",
        ),
        (
            base.replace(r#""run": {"dt": 0.1}"#, r#""run": {"seed": 1}"#),
            "run: missing field `dt`",
        ),
        (
            base.replace(r#", "run": {"dt": 0.1}"#, ""),
            "the scenario: missing field `run`",
        ),
    ] {
        let m = message(&json);
        assert!(m.starts_with(starts), "{m}");
        assert!(!m.contains("line"), "{m}");
    }
}
