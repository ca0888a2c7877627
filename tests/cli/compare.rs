//! `compare`: deterministic across thread counts, its options and filters checked, a filter
//! that diverges or cannot be built, the report times, a model with an input.

use crate::common::{assert_success, bin, example, run, run_ok, scenario_with, stderr};

/// The summary CSV without its wall-time column (the only non-deterministic field).
fn without_timing(csv: &str) -> String {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let drop = header.iter().position(|h| *h == "seconds_per_run").unwrap();
    csv.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != drop)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn compare_is_deterministic_across_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("consistent-h1.toml"))
        .unwrap()
        .replace("horizon = 20.0", "horizon = 2.0");
    let scenario = dir.path().join("short.toml");
    std::fs::write(&scenario, text).unwrap();
    let run_with = |threads: &str| {
        let out = dir.path().join(format!("summary-{threads}.csv"));
        let o = bin()
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "compare",
                scenario.to_str().unwrap(),
                "--runs",
                "6",
                "--particles",
                "300",
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_success(&o);
        std::fs::read_to_string(out).unwrap()
    };
    let (one, two) = (run_with("1"), run_with("2"));
    assert!(
        one.starts_with("filter,component,rmse_t=1,rmse_t=2,rmse_horizon"),
        "{one}"
    );
    assert_eq!(
        one.lines().count(),
        1 + 3 * 3,
        "three filters x three components"
    );
    assert_eq!(without_timing(&one), without_timing(&two));
}

#[test]
fn compare_rejects_unknown_filters() {
    let o = run(&[
        "compare",
        example("consistent-h1.toml").to_str().unwrap(),
        "--filters",
        "paper,kalman",
    ]);
    assert_eq!(o.status.code(), Some(2), "a usage error");
    let err = stderr(&o);
    assert!(err.contains("invalid value 'kalman'"), "{err}");
    // The list comes from the one name table.
    let names: Vec<&str> = tdfilter::Estimator::ALL.iter().map(|e| e.name()).collect();
    assert!(
        err.contains(&format!("possible values: {}", names.join(", "))),
        "{err}"
    );
}

#[test]
fn compare_reports_no_rmse_for_a_filter_that_diverged_in_every_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "dt      = 0.001", "dt      = 0.01");
    let out = dir.path().join("summary.csv");
    run_ok(&[
        "compare",
        path.to_str().unwrap(),
        "--runs",
        "2",
        "--filters",
        "paper",
        "-o",
        out.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[col("diverged_fraction")], "1.0", "{line}");
        assert_eq!(
            f[col("rmse_horizon")],
            "NaN",
            "no run survived: no RMSE, not 0 ({line})"
        );
        assert_eq!(f[col("final_mean")], "NaN", "{line}");
    }
}

#[test]
fn compare_treats_an_estimator_it_cannot_build_as_an_error() {
    // d = 50,000 at dt = 1e-4: the EKF's augmented covariance would be 150,003² doubles.
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "dt      = 0.001", "dt      = 0.0001");
    let o = run(&[
        "compare",
        path.to_str().unwrap(),
        "--runs",
        "1",
        "--filters",
        "paper,ekf",
    ]);
    assert!(!o.status.success(), "not 100 % divergence with exit 0");
    let err = stderr(&o);
    assert!(
        err.contains("cannot build the ekf estimator") && err.contains("above the limit"),
        "{err}"
    );
}

#[test]
fn compare_options_are_bounded() {
    for (flag, value) in [
        ("--runs", "18446744073709551615"),
        ("--runs", "0"),
        ("--particles", "0"),
        ("--particles", "1"),
    ] {
        let o = run(&[
            "compare",
            example("consistent-h1.toml").to_str().unwrap(),
            flag,
            value,
        ]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn compare_reports_at_exactly_the_times_asked_and_refuses_repeats() {
    let s = example("delayed-feedback.toml");
    let s = s.to_str().unwrap();
    let o = run_ok(&[
        "compare",
        s,
        "--runs",
        "2",
        "--filters",
        "gaussian-closure",
        "--times",
        "1.37,1.3,1.49",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    for t in ["rmse t=1.37", "rmse t=1.3 ", "rmse t=1.49"] {
        assert!(out.contains(t), "`{t}` in\n{out}");
    }
    for (args, needle) in [
        (vec!["--times", "1.3,1.3"], "given twice"),
        (vec!["--times", "1.305"], "not a grid time"),
        (vec!["--filters", "ekf,ekf"], "named twice"),
    ] {
        let mut all = vec!["compare", s, "--runs", "2"];
        if !args.contains(&"--filters") {
            all.extend(["--filters", "ekf"]);
        }
        all.extend(&args);
        let o = run(&all);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

/// `compare` on a model with an input: every run driven by the scenario's `[input]`
/// (model.md §12), the same input in every run, each estimator given it.
#[test]
fn compare_runs_a_model_with_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(example("dead-time.toml"))
        .unwrap()
        .replace("horizon = 200.0", "horizon = 20.0");
    let scenario = dir.path().join("short.toml");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.path().join("summary.csv");
    run_ok(&[
        "compare",
        scenario.to_str().unwrap(),
        "--runs",
        "4",
        "--filters",
        "ekf,gaussian-closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    let summary = std::fs::read_to_string(out).unwrap();
    assert!(
        summary.lines().any(|l| l.starts_with("ekf,x1,")),
        "{summary}"
    );
    assert!(
        summary
            .lines()
            .any(|l| l.starts_with("gaussian-closure,x1,")),
        "{summary}"
    );
}
