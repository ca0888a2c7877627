//! `fit`: the delay profile and its interval, constants by maximum likelihood, the JSON
//! schema, explicit candidates, `--list`, the residual checks and the model without the
//! delay, a known input's dead time alone and jointly with the state delay (and its
//! column, which cannot be missing).

use std::path::Path;

use crate::common::{
    assert_stderr_contains, assert_success, example, example_with, json, root, run, run_ok, run_on,
    run_on_ok, simulate_to, simulated, stderr,
};

/// Simulate `scenario` (with its seed) into a temporary record; `fit` it with `args`.
fn fit_on_simulated(scenario: &str, args: &[&str]) -> (std::process::Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let scenario = example(scenario);
    simulate_to(&scenario, &rec);
    let o = run_on("fit", &scenario, &rec, args);
    (o, dir)
}

#[test]
fn fit_recovers_a_simulated_delay_within_its_interval_and_prints_the_schema() {
    let (o, _dir) = fit_on_simulated(
        "delayed-feedback.toml",
        &["--estimator", "ekf", "--delay", "1.0:1.8:0.02", "--json"],
    );
    assert_success(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    assert_eq!(text.lines().count(), 1, "exactly one JSON object: {text}");
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "aic",
            "bic",
            "burn_in",
            "correlation",
            "delay",
            "estimator",
            "evaluations",
            "fitted",
            "loglik",
            "nobs",
            "parameters",
            "profiled",
            "seconds",
            "start",
            "warning_kinds",
            "warnings"
        ]
    );
    assert!(j["warnings"].is_array());
    assert_eq!(
        j["warning_kinds"].as_array().map(Vec::len),
        j["warnings"].as_array().map(Vec::len),
        "a kind per warning"
    );
    assert_eq!(
        j["profiled"], "delay",
        "the state delay h, not an input's dead time"
    );
    // the delay is the one fitted quantity (θ stays in the state); every sample counts
    assert_eq!(j["fitted"], 1);
    assert_eq!(j["start"], "constant");
    assert_eq!(j["burn_in"], 0);
    let (l, nobs) = (j["loglik"].as_f64().unwrap(), j["nobs"].as_f64().unwrap());
    assert!((j["aic"].as_f64().unwrap() - (2.0 - 2.0 * l)).abs() < 1e-9);
    assert!((j["bic"].as_f64().unwrap() - (nobs.ln() - 2.0 * l)).abs() < 1e-9);
    assert_eq!(j["estimator"], "ekf");
    let d = &j["delay"];
    let (lo, hi) = (
        d["ci95"][0].as_f64().unwrap(),
        d["ci95"][1].as_f64().unwrap(),
    );
    let h = d["estimate"].as_f64().unwrap();
    assert!(
        lo < 1.37 && 1.37 < hi && lo < h && h < hi,
        "h = 1.37 in [{lo}, {hi}], estimate {h}"
    );
    assert_eq!(d["grid"].as_array().unwrap().len(), 41);
    assert_eq!(d["loglik"].as_array().unwrap().len(), 41);
    // the best candidate is reported next to the refined estimate, within a step of it
    let best = d["grid_best"]["delay"].as_f64().unwrap();
    assert!(
        (best - h).abs() <= 0.02 + 1e-12,
        "best {best}, estimate {h}"
    );
    assert!(
        d["grid_best"]["loglik"].as_f64().unwrap() <= j["loglik"].as_f64().unwrap() + 1e-9
            || d["refined"] == false
    );
    let theta = &j["parameters"]["theta"];
    assert_eq!(theta["method"], "online");
    for k in ["estimate", "se"] {
        assert!(theta[k].is_f64(), "{k}");
    }
    assert_eq!(theta["ci95"].as_array().unwrap().len(), 2);
    assert!(j["evaluations"].as_u64().unwrap() >= 41);
    assert!(j["loglik"].is_f64() && j["seconds"].is_f64());
}

#[test]
fn fit_estimates_constants_by_maximum_likelihood_with_wald_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let profile = dir.path().join("profile.csv");
    let (o, _d) = fit_on_simulated(
        "delayed-feedback.toml",
        &[
            "--fit",
            "theta,observation.b",
            "--json",
            "-o",
            profile.to_str().unwrap(),
        ],
    );
    let j = json(&o);
    assert!(j["delay"].is_null());
    for (name, truth) in [("theta", -1.0), ("observation.b", 1.0)] {
        let p = &j["parameters"][name];
        assert_eq!(p["method"], "mle", "{name}");
        let (lo, hi) = (
            p["ci95"][0].as_f64().unwrap(),
            p["ci95"][1].as_f64().unwrap(),
        );
        assert!(lo < truth && truth < hi, "{name}: {truth} in [{lo}, {hi}]");
        assert!(p["se"].as_f64().unwrap() > 0.0);
    }
    let text = std::fs::read_to_string(&profile).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "delay,loglik,theta,observation.b"
    );
    assert_eq!(text.lines().count(), 2);
}

#[test]
fn fit_says_plainly_when_the_record_does_not_identify_the_delay() {
    // 0.5 s of record cannot tell delays of 2 to 3 apart: every candidate's prediction
    // is the initial function's.
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("short.toml");
    let text = std::fs::read_to_string(example("delayed-feedback.toml")).unwrap();
    assert!(text.contains("horizon = 50.0"));
    std::fs::write(&scenario, text.replace("horizon = 50.0", "horizon = 0.5")).unwrap();
    let rec = dir.path().join("rec.csv");
    simulate_to(&scenario, &rec);
    let o = run_on_ok("fit", &scenario, &rec, &["--delay", "2:3:0.1"]);
    assert_stderr_contains(&o, "the delay h is not identified");
    assert!(String::from_utf8_lossy(&o.stdout).contains("open (2)"));
}

#[test]
fn fit_takes_explicit_candidate_delays() {
    let (o, _dir) = fit_on_simulated(
        "delayed-feedback.toml",
        &["--delay", "1.47,1.27,1.37", "--json"],
    );
    let j = json(&o);
    let grid: Vec<f64> = j["delay"]["grid"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(grid.len(), 3);
    approx::assert_relative_eq!(grid[0], 1.27, max_relative = 1e-12);
    approx::assert_relative_eq!(grid[2], 1.47, max_relative = 1e-12);
    let (o, _dir) = fit_on_simulated("delayed-feedback.toml", &["--delay", "1.2:1.4,1.5"]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "not both");
}

#[test]
fn fit_with_the_papers_filter_on_its_example_says_its_moments_are_not_a_gaussian_laws() {
    let (o, _dir) = fit_on_simulated("paper-fig1.toml", &["--estimator", "paper", "--json"]);
    let j = json(&o);
    let warnings: Vec<&str> = j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("breaks the bound") && w.contains("not to be believed")),
        "{warnings:?}"
    );
    // the consistent closure on the same record: no such warning
    let (o, _dir) = fit_on_simulated(
        "paper-fig1.toml",
        &["--estimator", "gaussian-closure", "--json"],
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        !j["warnings"].to_string().contains("breaks the bound"),
        "{}",
        j["warnings"]
    );
}

#[test]
fn fit_lists_what_can_be_fitted_without_a_record() {
    let o = run_ok(&["fit", example("elnino.toml").to_str().unwrap(), "--list"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let names: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(names, ["b", "a", "s", "sigma_v"], "{text}");
    assert!(
        text.contains("b                    a constant in model.a_delay (it has a value)"),
        "{text}"
    );
    // without --list the record is needed
    let o = run(&["fit", example("elnino.toml").to_str().unwrap()]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "--observations");
}

#[test]
fn fit_reports_residual_checks_and_the_model_without_the_delay() {
    let (o, _dir) = fit_on_simulated(
        "elnino.toml",
        &[
            "--delay",
            "4:8:1",
            "--fit",
            "a,b",
            "--residuals",
            "--without-delay",
            "--json",
        ],
    );
    let j = json(&o);
    let r = &j["residuals"]["components"][0];
    assert_eq!(r["n"], 732);
    assert!(r["p_value"].as_f64().unwrap() > 0.0);
    let w = &j["without_delay"];
    assert_eq!((w["fitted"].as_u64(), w["df"].as_u64()), (Some(1), Some(2)));
    assert!(w["loglik"].as_f64().unwrap() <= j["loglik"].as_f64().unwrap() + 1e-9);
}

/// The joint profile over `(h, τ)` (model.md §12): each delay's interval with the other
/// maximised out; a state delay the model does not use (`a_delay = 0`) is flat and said
/// to be unidentified, the dead time is found.
#[test]
fn fit_profiles_the_state_delay_and_the_dead_time_jointly() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sim) = simulated(dir.path(), "dead-time.toml");
    let o = run_on(
        "fit",
        &scenario,
        &sim,
        &[
            "--delay",
            "0.1:0.3:0.1",
            "--input-delay",
            "1.4:1.7:0.05",
            "--json",
        ],
    );
    let j = json(&o);
    assert_eq!(j["profiled"], "delay,input_delay");
    assert_eq!(j["joint"]["loglik"].as_array().unwrap().len(), 7);
    assert_eq!(j["joint"]["loglik"][0].as_array().unwrap().len(), 3);
    let (lo, hi) = (
        j["input_delay"]["ci95"][0].as_f64().unwrap(),
        j["input_delay"]["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo <= 1.55 && 1.55 <= hi, "[{lo}, {hi}]");
    assert_eq!(j["delay"]["flat"], true, "a_delay = 0: h is not identified");
    assert_stderr_contains(&o, "not identified");
    // the pair: two fitted quantities
    assert_eq!(j["fitted"], 2);
}

/// A known input with its dead time (model.md §12), as a user runs it: `simulate` writes
/// the input's `u1` column next to `y1`, `filter` reads it back and gives simulate's
/// estimates bit for bit, and `fit --input-delay` finds the dead time with an interval.
#[test]
fn an_input_with_its_dead_time_is_simulated_filtered_and_fitted() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = example("dead-time.toml");
    let (sim, filtered) = (dir.path().join("sim.csv"), dir.path().join("f.csv"));
    simulate_to(&scenario, &sim);
    let text = std::fs::read_to_string(&sim).unwrap();
    assert!(
        text.starts_with("t,x1,y1,u1,m_x1,var_x1,loglik\n"),
        "{}",
        &text[..60]
    );
    run_on_ok(
        "filter",
        &scenario,
        &sim,
        &["-o", filtered.to_str().unwrap()],
    );
    let column = |path: &Path, name: &str| -> Vec<String> {
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let c = header.iter().position(|h| *h == name).unwrap();
        lines
            .map(|l| l.split(',').nth(c).unwrap().to_string())
            .collect()
    };
    for name in ["m_x1", "var_x1", "loglik"] {
        let (a, b) = (column(&sim, name), column(&filtered, name));
        assert_eq!(a[..], b[..a.len()], "{name}: bit for bit");
    }
    let o = run_on(
        "fit",
        &scenario,
        &sim,
        &["--input-delay", "1.3:1.8:0.02", "--fit", "a,g", "--json"],
    );
    let report = json(&o);
    assert_eq!(report["profiled"], "input_delay");
    let (lo, hi) = (
        report["delay"]["ci95"][0].as_f64().unwrap(),
        report["delay"]["ci95"][1].as_f64().unwrap(),
    );
    // between samples (15.5 steps): the interval is a fraction of a step, around the truth
    assert!(
        lo <= 1.55 && 1.55 <= hi && hi - lo < 0.1,
        "the true dead time 1.55 in [{lo}, {hi}]"
    );
}

#[test]
fn a_known_input_cannot_be_missing_and_a_constant_one_identifies_no_dead_time() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = example("dead-time.toml");
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, "t,u1,y1\n0.0,1.0,0.1\n0.1,,0.2\n0.2,1.0,0.3\n").unwrap();
    let o = run_on("filter", &scenario, &obs, &["-o", "/dev/null"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("line 3") && stderr(&o).contains("u1"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&obs, "t,u1,y1\n0.0,1.0,0.1\n0.2,1.0,0.3\n").unwrap();
    let o = run_on("filter", &scenario, &obs, &["-o", "/dev/null"]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "cannot be missing");
    // a constant input: the profile cannot tell the dead times apart, and fit says so
    let text: String = std::iter::once("t,u1,y1\n".to_string())
        .chain((0..200).map(|k| {
            format!(
                "{},1.0,{}\n",
                k as f64 * 0.1,
                1.0 + 0.01 * ((k * 7) % 5) as f64
            )
        }))
        .collect();
    std::fs::write(&obs, text).unwrap();
    let o = run_on_ok("fit", &scenario, &obs, &["--input-delay", "0.5:2.0:0.5"]);
    assert_stderr_contains(&o, "its dead time is not identified");
    // a model with an input cannot be simulated without one
    let no_input = dir.path().join("no-input.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    let i = text.find("[input]").unwrap();
    let j = text[i..].find("[truth]").unwrap() + i;
    std::fs::write(&no_input, format!("{}{}", &text[..i], &text[j..])).unwrap();
    let o = run(&["simulate", no_input.to_str().unwrap(), "-o", "/dev/null"]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "[input]");
}

/// The constants' intervals carry the profiled dead time's uncertainty (model.md §9, "The
/// constants' intervals with a profiled delay"): on the first-order plant, where the gain
/// and the time constant move with the dead time, the standard errors with the dead time
/// profiled are wider than with it held at its best candidate (the conditional errors).
#[test]
fn the_constants_intervals_carry_the_profiled_dead_times_uncertainty() {
    let dir = tempfile::tempdir().unwrap();
    // sampled once a time unit, the dead time 2.5 samples: docs/identification.md's
    let scenario = root().join("docs/data/coarse-fopdt.toml");
    let sim = dir.path().join("sim.csv");
    simulate_to(&scenario, &sim);
    let fit = |grid: &str| {
        json(&run_on_ok(
            "fit",
            &scenario,
            &sim,
            &["--input-delay", grid, "--fit", "a,g", "--json"],
        ))
    };
    let profiled = fit("2.3:2.7:0.02");
    // held at the best candidate, the conditional errors the profile's are built on
    let best = profiled["delay"]["grid_best"]["delay"].as_f64().unwrap();
    let held = fit(&format!("{best}"));
    for (name, wider) in [("a", 1.1), ("g", 1.1)] {
        let se = |j: &serde_json::Value| j["parameters"][name]["se"].as_f64().unwrap();
        eprintln!("{name}: {} against {}", se(&profiled), se(&held));
        assert!(
            se(&profiled) > wider * se(&held),
            "{name}: se {} with the dead time profiled, {} with it held",
            se(&profiled),
            se(&held)
        );
    }
}

/// docs/identification.md's yearly delayed oscillator (`docs/data/coarse-oscillator.toml`)
/// for `years` years, simulated into `dir`: the scenario's path and the record's.
fn yearly_oscillator(dir: &Path, years: usize) -> (std::path::PathBuf, std::path::PathBuf) {
    let text = std::fs::read_to_string(root().join("docs/data/coarse-oscillator.toml")).unwrap();
    assert!(text.contains("horizon = 1999.0"));
    let scenario = dir.join("yearly.toml");
    let horizon = format!("horizon = {}.0", years - 1);
    std::fs::write(&scenario, text.replace("horizon = 1999.0", &horizon)).unwrap();
    let sim = dir.join("sim.csv");
    simulate_to(&scenario, &sim);
    (scenario, sim)
}

/// On a record coarse against the model's rates, a Theorem 1 filter's fit says how far its
/// point form is from the exact filter, and that the `ekf` is exact on the integration
/// grid (model.md §4).
#[test]
fn a_theorem1_fit_on_a_coarse_record_says_how_far_its_point_form_is() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sim) = yearly_oscillator(dir.path(), 60);
    let o = run_on_ok(
        "fit",
        &scenario,
        &sim,
        &["--estimator", "gaussian-closure", "--fit", "a", "--json"],
    );
    let warnings = json(&o)["warnings"].to_string();
    assert!(
        warnings.contains("80 integration steps a sample")
            && warnings.contains("0.125 standard deviations"),
        "{warnings}"
    );
}

/// Where the record barely locates the delay, the constants' intervals are the profile
/// likelihood's over the delay (model.md §9): each holds its estimate, is wider than the one
/// with the delay held at its best candidate, and — the delay's interval reaching the
/// profiled range's end — a warning says the range bounds them too.
#[test]
fn the_constants_intervals_say_when_the_delays_range_bounds_them() {
    let dir = tempfile::tempdir().unwrap();
    // 400 years: h = 2 is not located within ±0.1
    let (scenario, sim) = yearly_oscillator(dir.path(), 400);
    let fit = |grid: &str| {
        json(&run_on_ok(
            "fit",
            &scenario,
            &sim,
            &["--delay", grid, "--fit", "b", "--json"],
        ))
    };
    let profiled = fit("1.9:2.1:0.1");
    let warnings = profiled["warnings"].to_string();
    assert!(
        warnings.contains("take the delay h over the profiled range only (1.9..2.1)"),
        "{warnings}"
    );
    let best = profiled["delay"]["grid_best"]["delay"].as_f64().unwrap();
    let held = fit(&format!("{best}"));
    let b = &profiled["parameters"]["b"];
    let (est, lo, hi) = (
        b["estimate"].as_f64().unwrap(),
        b["ci95"][0].as_f64().unwrap(),
        b["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo < est && est < hi, "{b}");
    let se = |j: &serde_json::Value| j["parameters"]["b"]["se"].as_f64().unwrap();
    assert!(
        se(&profiled) > se(&held),
        "{} against {}",
        se(&profiled),
        se(&held)
    );
}

/// In a joint profile of `(h, τ)` the constants' intervals carry both delays' uncertainty
/// (model.md §9): on the dead-time example (no delayed state term, so `h` changes
/// nothing) the gain's and the time constant's are those of the profile of `τ` alone, to
/// 2 %, wider than with `τ` held at its best candidate, and hold their estimates.
#[test]
fn a_joint_profiles_constants_carry_the_dead_times_uncertainty() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sim) = simulated(dir.path(), "dead-time.toml");
    let fit = |args: &[&str]| {
        let mut all = args.to_vec();
        all.extend(["--fit", "a,g", "--json"]);
        json(&run_on_ok("fit", &scenario, &sim, &all))
    };
    let grid = "1.45:1.65:0.02";
    let joint = fit(&["--delay", "0.1:0.3:0.1", "--input-delay", grid]);
    assert_eq!(joint["profiled"], "delay,input_delay");
    let alone = fit(&["--input-delay", grid]);
    let best = joint["input_delay"]["grid_best"]["delay"].as_f64().unwrap();
    let held = fit(&["--input-delay", &format!("{best}")]);
    for name in ["a", "g"] {
        let p = &joint["parameters"][name];
        let (est, lo, hi) = (
            p["estimate"].as_f64().unwrap(),
            p["ci95"][0].as_f64().unwrap(),
            p["ci95"][1].as_f64().unwrap(),
        );
        assert!(lo < est && est < hi, "{name}: {p}");
        let se = |j: &serde_json::Value| j["parameters"][name]["se"].as_f64().unwrap();
        approx::assert_relative_eq!(se(&joint), se(&alone), max_relative = 0.02);
        assert!(
            se(&joint) > 1.02 * se(&held),
            "{name}: se {} with (h, τ) profiled, {} with τ held",
            se(&joint),
            se(&held)
        );
    }
}

/// A fit is a fitted model (model.md §9, "The fitted model"): started from a wrong dead
/// time, `fit --save` writes the scenario at every fitted value — the dead time, the
/// constants, the estimator — with the fit's uncertainty in `[fit]`; `fit` on the saved
/// file has the fit's log-likelihood without fitting anything, and `forecast` on it is the
/// forecast of the scenario with those values written by hand. `--save -` is standard
/// output, alone there; the scenario is never overwritten.
#[test]
fn fit_saves_the_fitted_model_that_every_command_runs_on() {
    let dir = tempfile::tempdir().unwrap();
    let (truth, sim) = simulated(dir.path(), "dead-time.toml");
    let wrong = example_with(
        dir.path(),
        "dead-time.toml",
        "wrong.toml",
        &[("input_delay = 1.55", "input_delay = 0.9")],
    );
    let saved = dir.path().join("fitted.toml");
    let saved_arg = saved.to_str().unwrap();
    let fitted = json(&run_on_ok(
        "fit",
        &wrong,
        &sim,
        &[
            "--input-delay",
            "1.45:1.65:0.05",
            "--fit",
            "a,g,s,sigma_v",
            "--json",
            "--save",
            saved_arg,
        ],
    ));
    let text = std::fs::read_to_string(&saved).unwrap();
    let scenario: toml::Table = toml::from_str(&text).unwrap();
    // the same numbers (serde_json's reading of its own text may be an ulp off)
    let same = |toml: &toml::Value, json: &serde_json::Value| {
        approx::assert_relative_eq!(
            toml.as_float().unwrap(),
            json.as_f64().unwrap(),
            max_relative = 1e-15
        );
    };
    let tau = fitted["delay"]["grid_best"]["delay"].as_f64().unwrap();
    same(
        &scenario["model"]["input_delay"],
        &fitted["delay"]["grid_best"]["delay"],
    );
    assert!((tau - 1.55).abs() < 0.051, "τ = {tau}");
    for name in ["a", "g", "s", "sigma_v"] {
        let p = &fitted["parameters"][name];
        same(&scenario["parameters"][name]["value"], &p["estimate"]);
        let kept = &scenario["fit"]["estimates"][name];
        same(&kept["se"], &p["se"]);
        same(&kept["upper"], &p["ci95"][1]);
    }
    same(&scenario["fit"]["loglik"], &fitted["loglik"]);
    assert!(
        text.contains("# A first-order plant with dead time"),
        "the comments stay"
    );
    // the saved model's likelihood is the fit's
    let again = json(&run_on_ok("fit", &saved, &sim, &["--json"]));
    approx::assert_relative_eq!(
        again["loglik"].as_f64().unwrap(),
        fitted["loglik"].as_f64().unwrap(),
        max_relative = 1e-12
    );
    // its forecast is that of the same values written by hand
    let original = std::fs::read_to_string(&truth).unwrap();
    let saved_tau = scenario["model"]["input_delay"].as_float().unwrap();
    let mut by_hand = original.replacen(
        "input_delay = 1.55",
        &format!("input_delay = {saved_tau}"),
        1,
    );
    for (name, old) in [
        ("a", "-0.5"),
        ("g", "0.5"),
        ("s", "0.2"),
        ("sigma_v", "0.1"),
    ] {
        let v = scenario["parameters"][name]["value"].as_float().unwrap();
        let line = format!("[parameters.{name}]\nvalue = {old}\n");
        assert!(by_hand.contains(&line), "{line}");
        by_hand = by_hand.replacen(&line, &format!("[parameters.{name}]\nvalue = {v}\n"), 1);
    }
    let hand = dir.path().join("by-hand.toml");
    std::fs::write(&hand, by_hand).unwrap();
    let forecast = |s: &Path| run_on_ok("forecast", s, &sim, &["--horizon", "3", "-o", "-"]).stdout;
    assert_eq!(forecast(&saved), forecast(&hand));
    // `--save -`: the fitted model alone on standard output
    let out = run_on_ok(
        "fit",
        &wrong,
        &sim,
        &["--input-delay", "1.5,1.55", "--save", "-"],
    );
    let printed: toml::Table = toml::from_str(&String::from_utf8(out.stdout).unwrap()).unwrap();
    assert_eq!(printed["model"]["input_delay"].as_float(), Some(1.55));
    let refused = run_on("fit", &wrong, &sim, &["--save", "-", "--json"]);
    assert!(!refused.status.success());
    assert_stderr_contains(&refused, "both write standard output");
    let wrong_arg = wrong.to_str().unwrap();
    let overwrite = run_on("fit", &wrong, &sim, &["--save", wrong_arg]);
    assert!(!overwrite.status.success());
    assert_eq!(
        std::fs::read_to_string(&wrong).unwrap(),
        original.replacen("input_delay = 1.55", "input_delay = 0.9", 1)
    );
}
