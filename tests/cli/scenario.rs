//! A scenario's checks when it is loaded (the same for every command; run through
//! `simulate`): each bad scenario refused with a message naming the file, the key and what
//! is wrong, a non-zero exit, no panic, and no output file created or overwritten.

use std::path::Path;

use crate::common::{assert_rejected, example, root, run, run_ok, scenario_with, stderr};

fn bad_scenario(from: &str, to: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), from, to);
    let out = dir.path().join("out.csv");
    let mut all = vec!["bad.toml"];
    all.extend_from_slice(needles);
    assert_rejected(&["simulate", path.to_str().unwrap()], &out, &all);
}

#[test]
fn toml_syntax_error() {
    bad_scenario("delay   = 5.0", "delay   = = 5.0", &["line 3", "column"]);
}

#[test]
fn missing_key() {
    bad_scenario("delay   = 5.0\n", "", &["missing field `delay`", "model"]);
}

#[test]
fn unknown_key() {
    bad_scenario(
        "delay   = 5.0",
        "delay   = 5.0\ndelya = 1.0",
        &["unknown field `delya`", "line 4"],
    );
}

#[test]
fn matrix_of_wrong_shape() {
    bad_scenario(
        "a_delay = [[0.0, 0.0], [0.0, \"theta\"]]",
        "a_delay = [[0.0, 0.0]]",
        &["model.a_delay", "expected a 2x2 matrix, found 1x2"],
    );
}

#[test]
fn observation_noise_not_positive_definite() {
    bad_scenario(
        "b  = [[1.0]]",
        "b  = [[0.0]]",
        &["observation.b", "not positive definite"],
    );
}

#[test]
fn delay_not_multiple_of_dt() {
    bad_scenario(
        "delay   = 5.0",
        "delay   = 5.0005",
        &["delay h = 5.0005", "not a whole number of steps"],
    );
    bad_scenario(
        "dt      = 0.001",
        "dt      = 0.003",
        &["not a whole number of steps", "dt = 0.003"],
    );
}

#[test]
fn non_positive_dt_or_horizon() {
    bad_scenario(
        "dt      = 0.001",
        "dt      = 0.0",
        &["dt must be positive, found 0"],
    );
    bad_scenario(
        "dt      = 0.001",
        "dt      = -0.001",
        &["dt must be positive"],
    );
    bad_scenario(
        "horizon = 10.0",
        "horizon = 0.0",
        &["run.horizon must be positive"],
    );
    bad_scenario(
        "horizon = 10.0",
        "horizon = -1.0",
        &["run.horizon must be positive"],
    );
}

#[test]
fn unknown_parameter_in_undelayed_matrix() {
    // a parameter with a term θ x(t): the paper's filter (the scenario's) refuses it, and
    // says what to do; the ekf takes it online (model.md §3, rule 3)
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(
        dir.path(),
        "a       = [[0.0, 1.0], [0.0, 0.0]]",
        "a       = [[0.0, \"omega\"], [0.0, 0.0]]",
    );
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("parameters = { theta = 0.1 }", "parameters = { theta = 0.1, omega = 1.0 }")
        .replace("m0                = [0.1, 0.1, 0.0]", "m0 = [0.1, 0.1, 0.0, 1.0]")
        .replace("history           = [0.1, 0.1, 0.0]", "history = [0.1, 0.1, 0.0, 1.0]")
        .replace(
            "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
            "p0 = [[100.0, 10.0, 0.0, 0.0], [10.0, 100.0, 0.0, 0.0], [0.0, 0.0, 100.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        )
        .replace(
            "cross_covariance0 = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
            "cross_covariance0 = [[100.0, 10.0, 0.0, 0.0], [10.0, 100.0, 0.0, 0.0], [0.0, 0.0, 100.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        );
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out.csv");
    assert_rejected(
        &["simulate", path.to_str().unwrap()],
        &out,
        &["bad.toml", "model.a", "θ x(t)", "--fit NAME", "ekf"],
    );
}

#[test]
fn parameter_without_true_value() {
    bad_scenario(
        "parameters = { theta = 0.1 }",
        "parameters = { }",
        &["truth.parameters", "no value for parameter `theta`"],
    );
    bad_scenario(
        "parameters = { theta = 0.1 }",
        "parameters = { theta = 0.1, phi = 2.0 }",
        &["`phi` is not a parameter"],
    );
}

#[test]
fn prior_of_wrong_length() {
    bad_scenario(
        "m0                = [0.1, 0.1, 0.0]",
        "m0                = [0.1, 0.1]",
        &["filter.m0", "expected 3 entries, found 2"],
    );
    bad_scenario(
        "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
        "p0                = [[100.0, 10.0], [10.0, 100.0]]",
        &["filter.p0", "expected a 3x3 matrix, found 2x2"],
    );
}

#[test]
fn p0_not_symmetric_positive_semi_definite() {
    bad_scenario(
        "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
        "p0                = [[100.0, 10.0, 0.0], [11.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
        &["filter.p0", "not symmetric"],
    );
    bad_scenario(
        "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
        "p0                = [[1.0, 10.0, 0.0], [10.0, 1.0, 0.0], [0.0, 0.0, 100.0]]",
        &["filter.p0", "negative eigenvalue"],
    );
}

#[test]
fn a_prior_the_first_euler_step_cannot_take_is_refused_with_the_dt_that_would_do() {
    // dt · λmax(P0 S) = 0.001 · 1e4 = 10 > 1: P would lose positive semi-definiteness at once.
    bad_scenario(
        "p0                = [[100.0,",
        "p0                = [[10000.0,",
        &["filter.p0", "λmax(P0 S) = 10 > 1", "run.dt <= 0.0001"],
    );
}

#[test]
fn times_below_the_resolution_of_t0_are_refused() {
    bad_scenario(
        "t0      = 0.0",
        "t0      = 1e15",
        &["run.dt", "below the resolution"],
    );
}

#[test]
fn a_numerically_singular_observation_noise_is_refused_at_load_time() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("tests/data/one-state-two-sensors.toml"))
        .unwrap()
        .replace(
            "b  = [[1.0, 0.0], [0.0, 2.0]]",
            "b  = [[1.0, 0.0], [1.0, 1e-7]]",
        );
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    assert_rejected(
        &["simulate", path.to_str().unwrap()],
        &dir.path().join("out.csv"),
        &["observation.b", "condition number", "above 1e12"],
    );
}

#[test]
fn numbers_in_messages_are_in_exponent_form() {
    bad_scenario(
        "dt      = 0.001",
        "dt      = -1e300",
        &["dt must be positive, found -1e300"],
    );
}

#[test]
fn a_noise_intensity_that_overflows_is_refused_not_run_with_zero_gain() {
    bad_scenario(
        "b  = [[1.0]]",
        "b  = [[1e160]]",
        &["observation.b", "overflows double precision"],
    );
}

/// A parameter's name is checked once, against every kind of column of the library's
/// tables (`tdfilter::run::Column`), with a message naming the name, where it stands and
/// the column it would be.
#[test]
fn parameter_names_are_identifiers_that_clash_with_no_column() {
    for (name, needle) in [
        ("y1", "(y1, y2, ..: the samples"),
        ("x2", "(x1, x2, ..: the true state"),
        ("u1", "(u1, u2, ..: the known input"),
        ("t", "(t: the grid time)"),
        ("m_theta", "(m_<name>: the estimates' means)"),
        ("var_x", "(var_<name>: the estimates' variances)"),
        ("loglik", "(loglik: the cumulative log-likelihood)"),
        ("min_eig_p", "(min_eig_p: a covariance diagnostic"),
        (
            "ptd_bound_ratio",
            "(ptd_bound_ratio: a covariance diagnostic",
        ),
        ("delay", "(delay: the state delay fit profiles"),
        ("input_delay", "(input_delay: the dead time fit profiles"),
        ("th,eta", "must be an identifier"),
        ("2theta", "must be an identifier"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let text = std::fs::read_to_string(example("paper-fig1.toml"))
            .unwrap()
            .replace("\"theta\"", &format!("\"{name}\""))
            .replace(
                "parameters = { theta = 0.1 }",
                &format!("parameters = {{ \"{name}\" = 0.1 }}"),
            )
            .replace("[parameters.theta]", &format!("[parameters.\"{name}\"]"));
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let o = run(&["simulate", path.to_str().unwrap()]);
        assert!(!o.status.success(), "{name} accepted");
        let err = stderr(&o);
        assert!(
            err.contains(&format!("parameter `{name}` in model.a_delay[1][1]"))
                && err.contains(needle),
            "{name}: {err}"
        );
    }
    // issue 40: a constant named u1 in the dead-time example was accepted, simulate wrote
    // two u1 columns and filter refused its output
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("dead-time.toml"))
        .unwrap()
        .replace("[[\"g\"]]", "[[\"u1\"]]")
        .replace("[parameters.g]", "[parameters.u1]");
    let path = dir.path().join("u1.toml");
    std::fs::write(&path, text).unwrap();
    let o = run(&["simulate", path.to_str().unwrap(), "-o", "/dev/null"]);
    assert!(!o.status.success(), "u1 accepted");
    assert!(
        stderr(&o).contains("parameter `u1` in model.bu_delay[0][0]")
            && stderr(&o).contains("the known input"),
        "{}",
        stderr(&o)
    );
}

/// issue 40, item 10: messages that misled. `simulate` suggested `simulate --input FILE`
/// (there is none); the derivative-form refusal with a noise per sample said to take a
/// smaller `run.dt` (dt · λmax is the same at every dt there); `input_delay < 0` said
/// "must be positive" (0 is allowed); `input_delay = 1e300` was printed with 300 digits;
/// a ragged matrix was "found 3x2".
/// `simulate PATH --estimator gaussian-closure -o /dev/null`.
fn closure_to_null(path: &Path) -> [&str; 6] {
    [
        "simulate",
        path.to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        "/dev/null",
    ]
}

#[test]
fn messages_say_what_works() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("dead-time.toml")).unwrap();
    let write = |name: &str, text: String| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let failing = |args: &[&str]| {
        let o = run(args);
        assert!(!o.status.success(), "{args:?} ran");
        stderr(&o)
    };
    // a model with an input and no [input]
    let i = text.find("[input]").unwrap();
    let j = text[i..].find("[truth]").unwrap() + i;
    let path = write("no-input.toml", format!("{}{}", &text[..i], &text[j..]));
    let e = failing(&["simulate", path.to_str().unwrap(), "-o", "/dev/null"]);
    assert!(
        !e.contains("--input") && e.contains("[input] table") && e.contains("u1..uL"),
        "{e}"
    );
    // derivative samples with a noise per sample: dt does not help, point samples do
    let path = write(
        "derivative.toml",
        text.replace("samples   = \"point\"", "samples   = \"derivative\""),
    );
    let e = failing(&closure_to_null(&path));
    assert!(
        e.contains("the same at every dt")
            && e.contains("samples = \"point\"")
            && !e.contains("take run.dt"),
        "{e}"
    );
    // the dead time: 0 is allowed, so the refusal of -1 says >= 0; 1e300 in 5 characters
    for (tau, needle) in [
        (
            "-1.0",
            "model.input_delay: -1 is not a dead time: τ must be finite and >= 0",
        ),
        ("1e300", "model.input_delay: 1e300 is not a dead time"),
    ] {
        let path = write(
            "tau.toml",
            text.replace("input_delay = 1.55", &format!("input_delay = {tau}")),
        );
        let e = failing(&["simulate", path.to_str().unwrap(), "-o", "/dev/null"]);
        assert!(
            e.contains(needle) && !e.contains("must be positive") && !e.contains("0000000000"),
            "{tau}: {e}"
        );
    }
    // a ragged matrix: which row has which length
    let fig1 = std::fs::read_to_string(example("paper-fig1.toml")).unwrap();
    // the summary's log-likelihood in a readable form (was 0.0000000000000568..., and
    // 5000...000 with 300 digits for a noise of 1e-150)
    let path = write(
        "quiet.toml",
        fig1.replacen(
            "b  = [[1.0]]\n",
            "noise_std = [1e150]\nsamples = \"point\"\n",
            1,
        )
        .replace("horizon = 10.0", "horizon = 0.5"),
    );
    let o = run_ok(&closure_to_null(&path));
    assert!(
        stderr(&o).contains("log-likelihood ") && !stderr(&o).contains("0.0000000000"),
        "{}",
        stderr(&o)
    );
    let path = write(
        "ragged.toml",
        fig1.replacen(
            "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0, 0.0], [0.0, 0.0, 100.0]]",
            "p0                = [[100.0, 10.0, 0.0], [10.0, 100.0], [0.0, 0.0, 100.0]]",
            1,
        ),
    );
    let e = failing(&["simulate", path.to_str().unwrap(), "-o", "/dev/null"]);
    assert!(
        e.contains(
            "filter.p0: expected a 3x3 matrix, found rows of different lengths: row 1 has 2"
        ),
        "{e}"
    );
}
