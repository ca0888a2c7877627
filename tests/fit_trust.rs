//! `fit` and `forecast` at the edges of the newest features (issue 40): the null model of
//! `--without-delay` fitted as fully as the model, the estimator `fit` chooses, the
//! limits that cover forecasts, dead times and joint grids, and messages that name what
//! is profiled.

mod common;

use common::{
    assert_stderr_contains, example_with, json, on_record, run, run_on, simulate_to, stderr,
};

/// The first-order plant with dead time (examples/dead-time.toml) with a delayed feedback
/// `b x(t - 1)` whose true value is 0, over 100 time units.
fn plant_with_feedback(dir: &std::path::Path, name: &str, tau_start: &str) -> std::path::PathBuf {
    example_with(
        dir,
        "dead-time.toml",
        name,
        &[
            ("delay       = 0.1", "delay       = 1.0"),
            ("a_delay     = [[0.0]]", "a_delay     = [[\"b\"]]"),
            ("input_delay = 1.55", &format!("input_delay = {tau_start}")),
            (
                "[parameters.g]",
                "[parameters.b]\nvalue = 0.0\n[parameters.g]",
            ),
            ("horizon = 200.0", "horizon = 100.0"),
        ],
    )
}

/// The test of the delayed term with the dead time profiled: the null model profiles the
/// dead time again over the same candidates, so the statistic does not depend on the
/// scenario's `τ` (only a start), and one coefficient is dropped: one degree of freedom.
#[test]
fn without_delay_profiles_the_dead_time_again_and_counts_one_coefficient() {
    let dir = tempfile::tempdir().unwrap();
    let truth = plant_with_feedback(dir.path(), "truth.toml", "1.55");
    let rec = dir.path().join("rec.csv");
    simulate_to(&truth, &rec);
    let test = |start: &str| {
        let scenario = plant_with_feedback(dir.path(), &format!("start-{start}.toml"), start);
        let o = run_on(
            "fit",
            &scenario,
            &rec,
            &[
                "--input-delay",
                "1.45:1.65:0.05",
                "--fit",
                "a,b,g",
                "--without-delay",
                "--json",
            ],
        );
        let j = json(&o);
        j["without_delay"].clone()
    };
    let (at_truth, at_half) = (test("1.55"), test("0.5"));
    for w in [&at_truth, &at_half] {
        assert_eq!(w["df"], 1, "one coefficient (b) dropped: {w}");
        assert_eq!(
            w["approximate"], false,
            "τ is identified in both models: {w}"
        );
        let tau = w["input_delay"].as_f64().unwrap();
        assert!((1.45 - 1e-9..=1.65 + 1e-9).contains(&tau), "{w}");
    }
    let (a, b) = (
        at_truth["lr_statistic"].as_f64().unwrap(),
        at_half["lr_statistic"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-6 * a.abs().max(1.0), "{a} against {b}");
    assert_eq!(at_truth["loglik"], at_half["loglik"]);
}

/// A record simulated from the plant: the scenario and the record's path.
fn plant_record(
    dir: &std::path::Path,
    edits: &[(&str, &str)],
) -> (std::path::PathBuf, std::path::PathBuf) {
    let scenario = example_with(dir, "dead-time.toml", "plant.toml", edits);
    let rec = dir.join("rec.csv");
    simulate_to(&scenario, &rec);
    (scenario, rec)
}

/// Without an estimator named (none asked for, none in the scenario), `fit` runs the `ekf`
/// where its likelihood is exact (every name fitted as a constant), says so in the table
/// and the JSON, and warns when the estimator asked for is approximate.
#[test]
fn fit_chooses_the_exact_filter_where_nothing_names_one_and_warns_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, rec) = plant_record(dir.path(), &[("variant = \"ekf\"", "")]);
    let fit = |extra: &[&str]| {
        let mut args = on_record("fit", &scenario, &rec, &["--fit", "a,g", "--json"]);
        args.extend_from_slice(extra);
        json(&run(&args))
    };
    let kinds = |j: &serde_json::Value| -> Vec<String> {
        j["warning_kinds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|k| k.as_str().unwrap().to_owned())
            .collect()
    };
    let chosen = fit(&[]);
    assert_eq!(chosen["estimator"], "ekf", "{chosen}");
    assert!(
        !kinds(&chosen).contains(&"approximation".to_string()),
        "{chosen}"
    );
    let asked = fit(&["--estimator", "gaussian-closure"]);
    assert_eq!(asked["estimator"], "gaussian-closure");
    let i = kinds(&asked)
        .iter()
        .position(|k| k == "approximation")
        .unwrap_or_else(|| panic!("no approximation warning: {asked}"));
    let text = asked["warnings"][i].as_str().unwrap();
    assert!(text.contains("the ekf is exact for this model"), "{text}");
}

/// A forecast is streamed (memory flat in the horizon: a long one runs under a memory
/// limit far below what keeping it would take), and one that must be kept (for its
/// figure) is refused against the limit before anything runs, not aborted.
#[test]
fn forecasts_stream_and_a_kept_one_is_sized_against_the_memory_limit() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, rec) = plant_record(dir.path(), &[("horizon = 200.0", "horizon = 10.0")]);
    let forecast = |horizon: &str, extra: &[&str]| {
        let mut args = on_record(
            "forecast",
            &scenario,
            &rec,
            &["--horizon", horizon, "--max-memory", "2000000"],
        );
        args.extend_from_slice(extra);
        run(&args)
    };
    // 10^5 steps kept would take about 10 MB
    let out = dir.path().join("f.csv");
    let o = forecast("10000", &["-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 1 + 100_001, "the header and t_R .. t_R + 10^5 dt");
    let fig = dir.path().join("f.svg");
    let o = forecast(
        "10000",
        &["-o", "/dev/null", "--plot", fig.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_stderr_contains(&o, "a forecast of 100000 steps kept in memory needs");
    assert!(!fig.exists());
    // 10^9 steps: refused at once, not an abort
    let o = forecast("1e8", &["-o", "/dev/null", "--plot", fig.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_stderr_contains(&o, "above the limit");
}

/// A dead time far longer than the record keeps only the record's inputs: a run of 101
/// rows with a dead time of 4·10¹⁰ steps (320 GB of history at full length) fits a limit
/// of 2 MB, in `simulate` and `filter` alike.
#[test]
fn a_dead_time_longer_than_the_record_keeps_only_the_record() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, rec) = plant_record(
        dir.path(),
        &[
            ("input_delay = 1.55", "input_delay = 4e9"),
            ("horizon = 200.0", "horizon = 10.0"),
            ("seed    = 1", "seed    = 1\nmax_memory = 2000000"),
        ],
    );
    let o = run_on("filter", &scenario, &rec, &["-o", "/dev/null"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A joint grid of 2·10¹⁰ pairs is refused before anything runs, naming its size.
#[test]
fn a_joint_grid_is_capped_like_each_axis() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, rec) = plant_record(dir.path(), &[("horizon = 200.0", "horizon = 10.0")]);
    let o = run_on(
        "fit",
        &scenario,
        &rec,
        &["--delay", "0.1:10000:0.1", "--input-delay", "0:999:0.005"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("100000 delays × 199801 dead times"), "{e}");
    assert!(
        e.contains("candidate pairs (h, τ), more than 1000000"),
        "{e}"
    );
}

/// Names in an input's coefficients are listed where they stand, and a profile of the
/// dead time is labelled as one: its column, its warnings and its figure's axis.
#[test]
fn a_dead_time_profile_is_labelled_as_the_dead_time() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, rec) = plant_record(dir.path(), &[("horizon = 200.0", "horizon = 50.0")]);
    let o = run(&["fit", scenario.to_str().unwrap(), "--list"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = String::from_utf8(o.stdout).unwrap();
    let g = list.lines().find(|l| l.starts_with("g ")).unwrap();
    assert!(g.contains("model.bu_delay"), "{list}");
    assert!(!g.contains("observation"), "{list}");
    let (csv, svg) = (dir.path().join("p.csv"), dir.path().join("p.svg"));
    let o = run_on(
        "fit",
        &scenario,
        &rec,
        &[
            "--input-delay",
            "1.2:1.4:0.1",
            "-o",
            csv.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with("input_delay,loglik"), "{header}");
    let e = stderr(&o);
    assert!(
        e.contains("the 95 % interval of the input's dead time τ is open at the upper end")
            && e.contains("(--input-delay)"),
        "{e}"
    );
    assert!(!e.contains("(--delay)"), "{e}");
    let figure = std::fs::read_to_string(&svg).unwrap();
    assert!(
        figure.contains("input&apos;s dead time τ") || figure.contains("input's dead time τ"),
        "axis"
    );
}
