//! Integration tests of the `tdfilter` binary: golden files, the simulate -> filter
//! round trip, and one test for every bad input (message content, non-zero exit, no
//! panic, and no output file created or overwritten).
//!
//! Regenerate the golden files with `UPDATE_GOLDEN=1 cargo test --test cli`.

use clap::CommandFactory;
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{bin, example, root, run, simulate_to, stderr};

/// Compare with (or, with UPDATE_GOLDEN=1, write) a golden file.
fn golden(name: &str, actual: &str) {
    let path = root().join("tests/golden").join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, actual).unwrap();
        return;
    }
    let expected = std::fs::read_to_string(&path)
        .unwrap_or_else(|_| panic!("missing golden file {}", path.display()));
    assert!(
        expected == actual,
        "{} differs from the golden file (UPDATE_GOLDEN=1 to regenerate)",
        path.display()
    );
}

/// The header and every 100th row of a CSV (the golden sample of a 10,001-row run).
fn sample(csv: &str) -> String {
    let mut lines = csv.lines();
    let mut out = String::new();
    out.push_str(lines.next().unwrap());
    out.push('\n');
    let mut count = 0;
    for (k, line) in lines.enumerate() {
        count += 1;
        if k % 100 == 0 {
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(&format!("# rows: {count}\n"));
    out
}

#[test]
fn clap_definition_is_consistent() {
    tdfilter_cli::Cli::command().debug_assert();
}

#[test]
fn help_explains_model_and_formats() {
    for cmd in ["simulate", "filter", "extend", "plot"] {
        let o = run(&[cmd, "--help"]);
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.len() > 300, "{cmd} --help is too short: {text}");
    }
    let text = String::from_utf8_lossy(&run(&["--help"]).stdout).into_owned();
    assert!(
        text.contains("dx = (a0 + a x(t) + a_delay x(t-h)) dt + b dW1"),
        "{text}"
    );
    let text = String::from_utf8_lossy(&run(&["simulate", "--help"]).stdout).into_owned();
    assert!(text.contains("m_x1..m_xn"), "{text}");
}

#[test]
fn simulate_golden_on_bundled_scenarios() {
    for name in ["paper-fig1", "paper-fig2"] {
        let o = run(&[
            "simulate",
            example(&format!("{name}.toml")).to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = String::from_utf8(o.stdout).unwrap();
        assert_eq!(csv.lines().count(), 10_002, "header + rows k = 0..=10000");
        assert!(
            csv.starts_with("t,x1,x2,theta,y1,m_x1,m_x2,m_theta,var_x1,var_x2,var_theta,loglik\n")
        );
        golden(&format!("{name}.sample.csv"), &sample(&csv));
    }
}

#[test]
fn seed_flag_overrides_the_scenario() {
    let path = example("paper-fig1.toml");
    let a = run(&["simulate", path.to_str().unwrap(), "--seed", "7"]);
    let b = run(&["simulate", path.to_str().unwrap(), "--seed", "7"]);
    let c = run(&["simulate", path.to_str().unwrap()]);
    assert_eq!(a.stdout, b.stdout);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn extend_golden_text_and_json() {
    let path = example("paper-fig1.toml");
    let o = run(&["extend", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    golden(
        "paper-fig1.extend.txt",
        &String::from_utf8(o.stdout).unwrap(),
    );
    let o = run(&["extend", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let json = String::from_utf8(o.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["parameters"][0], "theta");
    assert_eq!(v["a2"][0]["j"], 2);
    golden("paper-fig1.extend.json", &json);
}

#[test]
fn a_quoted_record_and_its_plain_copy_filter_to_the_same_bytes() {
    // a record and its copy with every cell quoted (as R's write.csv quotes): one answer,
    // and one error text naming the same line (a blank line before it included)
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    let scenario = example("paper-fig2.toml");
    simulate_to(&scenario, &sim);
    let text = std::fs::read_to_string(&sim).unwrap();
    let y1 = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "y1")
        .unwrap();
    let mut plain = String::new();
    let mut quoted = String::new();
    for (i, line) in text.lines().take(3000).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        // a missing cell, and a blank line
        let y = if i == 1234 { "NA" } else { f[y1] };
        plain += &format!("{},{y}\n", f[0]);
        quoted += &format!("\"{}\",\"{y}\"\n", f[0]);
        if i == 2000 {
            plain += "\n";
            quoted += "\n";
        }
    }
    let (p, q) = (dir.path().join("plain.csv"), dir.path().join("quoted.csv"));
    std::fs::write(&p, &plain).unwrap();
    std::fs::write(&q, &quoted).unwrap();
    let filtered = |obs: &Path, out: &str| {
        let out = dir.path().join(out);
        let o = run(&[
            "filter",
            scenario.to_str().unwrap(),
            "--observations",
            obs.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        (o, std::fs::read(&out).ok())
    };
    let ((a, fa), (b, fb)) = (filtered(&p, "a.csv"), filtered(&q, "b.csv"));
    assert!(
        a.status.success() && b.status.success(),
        "{}{}",
        stderr(&a),
        stderr(&b)
    );
    assert_eq!(fa.unwrap(), fb.unwrap());
    // a bad cell: the same message, naming the same line, whichever reader meets it
    let bad = |text: &str| {
        text.replace("\n2.5,", "\n2.5,x")
            .replace("\n\"2.5\",\"", "\n\"2.5\",\"x")
    };
    std::fs::write(&p, bad(&plain)).unwrap();
    std::fs::write(&q, bad(&quoted)).unwrap();
    let ((a, _), (b, _)) = (filtered(&p, "c.csv"), filtered(&q, "d.csv"));
    assert!(!a.status.success() && !b.status.success());
    let tail = |o: &Output| {
        let e = stderr(o);
        e[e.find("line ").unwrap()..].to_string()
    };
    assert_eq!(tail(&a), tail(&b));
}

#[test]
fn simulate_then_filter_round_trip_is_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    let filt = dir.path().join("filt.csv");
    let scenario = example("paper-fig2.toml");
    simulate_to(&scenario, &sim);
    let o = run(&[
        "filter",
        scenario.to_str().unwrap(),
        "--observations",
        sim.to_str().unwrap(),
        "-o",
        filt.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let a = std::fs::read_to_string(&sim).unwrap();
    let b = std::fs::read_to_string(&filt).unwrap();
    let (ha, hb): (Vec<&str>, Vec<&str>) = (
        a.lines().next().unwrap().split(',').collect(),
        b.lines().next().unwrap().split(',').collect(),
    );
    assert_eq!(
        hb,
        vec![
            "t",
            "m_x1",
            "m_x2",
            "m_theta",
            "var_x1",
            "var_x2",
            "var_theta",
            "loglik"
        ]
    );
    let cols: Vec<usize> = hb
        .iter()
        .map(|h| ha.iter().position(|x| x == h).unwrap())
        .collect();
    let (la, lb): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    for (ra, rb) in la.iter().zip(&lb).skip(1) {
        let fa: Vec<&str> = ra.split(',').collect();
        let expected: Vec<&str> = cols.iter().map(|&c| fa[c]).collect();
        assert_eq!(rb.split(',').collect::<Vec<_>>(), expected); // bit for bit (shortest round-trip text)
    }
    final_row_uses_the_last_sample(&la, &lb);
}

/// `filter` has one row more than the record it read: the state at `t_K + dt` after the
/// last sample `y_K`, whose likelihood differs from the last record row's.
fn final_row_uses_the_last_sample(record: &[&str], filtered: &[&str]) {
    assert_eq!(filtered.len(), record.len() + 1);
    let cell = |row: &str, j: usize| row.split(',').nth(j).unwrap().parse::<f64>().unwrap();
    let (last, fin) = (record[record.len() - 1], filtered[filtered.len() - 1]);
    let dt = cell(last, 0) - cell(record[record.len() - 2], 0);
    approx::assert_relative_eq!(cell(fin, 0), cell(last, 0) + dt, max_relative = 1e-9);
    let ll = |row: &str| row.rsplit(',').next().unwrap().parse::<f64>().unwrap();
    assert_ne!(
        ll(fin),
        ll(filtered[filtered.len() - 2]),
        "the last sample changes the likelihood"
    );
}

#[test]
fn plot_writes_an_svg_with_the_paper_panels() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let svg = dir.path().join("fig.svg");
    let svg2 = dir.path().join("fig2.svg");
    let scenario = example("paper-fig1.toml");
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["plot", csv.to_str().unwrap(), "-o", svg2.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for path in [&svg, &svg2] {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(text.starts_with("<svg"));
        for title in [
            "estimation error x1 - m_x1",
            "estimation error x2 - m_x2",
            "estimate m_theta of theta",
            "estimate m_theta on [9.99, 10.00]",
            "true value",
        ] {
            assert!(text.contains(title), "{} lacks {title}", path.display());
        }
    }
    let files: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(files.len(), 3, "no temporary files left: {files:?}");
}

// ---------------------------------------------------------------- bad input

/// Write the paper scenario with one edit to a temporary directory.
fn scenario_with(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(example("paper-fig1.toml")).unwrap();
    assert!(text.contains(from), "fixture edit `{from}` not found");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

/// Run `simulate` on a bad scenario: non-zero exit, no panic, no output, message has all `needles`.
fn assert_rejected(args: &[&str], out: &Path, needles: &[&str]) {
    std::fs::write(out, "previous content\n").unwrap();
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["-o", out.to_str().unwrap()]);
    let o = run(&full);
    let err = stderr(&o);
    assert!(!o.status.success(), "accepted: {args:?}");
    assert!(!err.contains("panicked"), "a panic: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`:\n{err}");
    }
    assert_eq!(
        std::fs::read_to_string(out).unwrap(),
        "previous content\n",
        "output was overwritten"
    );
    let dir = out.parent().unwrap();
    let temps: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(temps.is_empty(), "temporary file left behind");
}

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

/// Write an observation CSV and run `filter` on it, expecting rejection.
fn bad_observations(csv: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, csv).unwrap();
    let out = dir.path().join("out.csv");
    let scenario = example("paper-fig1.toml");
    let mut all = vec!["obs.csv"];
    all.extend_from_slice(needles);
    assert_rejected(
        &[
            "filter",
            scenario.to_str().unwrap(),
            "--observations",
            obs.to_str().unwrap(),
        ],
        &out,
        &all,
    );
}

#[test]
fn observation_csv_missing_column() {
    bad_observations("t,x1\n0.0,1.0\n0.001,2.0\n", &["missing column `y1`"]);
}

#[test]
fn observation_csv_not_a_number() {
    bad_observations(
        "t,y1\n0.0,1.0\n0.001,abc\n",
        &["line 3", "`abc` is not a number"],
    );
}

#[test]
fn observation_csv_infinity_is_an_error_not_a_missing_value() {
    for inf in ["inf", "-inf", "infinity"] {
        bad_observations(
            &format!("t,y1\n0.0,1.0\n0.001,{inf}\n"),
            &[
                "line 3",
                "not a finite number",
                "missing value is an empty cell",
            ],
        );
    }
    bad_observations(
        "t,y1\n0.0,1.0\nNaN,1.0\n",
        &["line 3", "column `t`", "not a finite number"],
    );
}

#[test]
fn observation_csv_times_off_the_grid_repeated_or_decreasing() {
    bad_observations(
        "t,y1\n0.0,1.0\n0.001,1.0\n0.0025,1.0\n",
        &["line 4", "not on the grid", "dt = 0.001"],
    );
    bad_observations(
        "t,y1\n0.0,1.0\n0.001,1.0\n0.001,1.0\n",
        &["line 4", "repeats the previous row's time"],
    );
    bad_observations(
        "t,y1\n0.0,1.0\n0.002,1.0\n0.001,1.0\n",
        &["line 4", "before the previous row's time"],
    );
}

#[test]
fn every_rows_time_is_checked_whatever_the_last_line_says() {
    // The number of steps comes from the last line; a row out of order before it is
    // still found, named by its line, and no output is kept.
    bad_observations(
        "t,y1\n0.0,1.0\n0.002,1.0\n0.001,1.0\n0.003,1.0\n",
        &["line 4", "before the previous row's time"],
    );
    bad_observations(
        "t,y1\n0.0,1.0\n0.001,1.0\n0.001,1.0\n0.002,1.0\n",
        &["line 4", "repeats the previous row's time"],
    );
    // a row past the last line's time: the rows after it are read and the first out of
    // order named (not left unread)
    bad_observations(
        "t,y1\n0.0,1.0\n0.003,1.0\n0.001,1.0\n0.002,1.0\n",
        &["line 4", "before the previous row's time"],
    );
    bad_observations(
        "t,y1\n0.0,1.0\n0.0015,1.0\n0.002,1.0\n",
        &["line 3", "not on the grid"],
    );
    // a last line that is not plain (quoted, blank, wide) reads as any other
    for (record, rows) in [
        ("t,y1\n0.0,1.0\n0.001,2.0\n\"0.002\",\"3.0\"\n", 4),
        ("t,y1\n0.0,1.0\n0.001,2.0\n\n , \n,\n", 3),
        ("t,y1\n0.0,1.0\n\"0.003\",\"2.0\"\n", 5),
    ] {
        let (o, out) = filter_record(record);
        assert!(o.status.success(), "{record:?}: {}", stderr(&o));
        assert_eq!(
            out.len(),
            1 + rows,
            "{record:?}: a row per grid time and the end"
        );
    }
    let wide = format!("t,y1,note\n0.0,1.0,a\n0.001,2.0,{}\n", "x".repeat(20_000));
    let (o, out) = filter_record(&wide);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(out.len(), 1 + 3);
}

/// `filter` on `record` (written to a file) with the paper's scenario; the output's rows.
fn filter_record(record: &str) -> (std::process::Output, Vec<Vec<String>>) {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, record).unwrap();
    let out = dir.path().join("out.csv");
    let o = run(&[
        "filter",
        example("paper-fig1.toml").to_str().unwrap(),
        "--observations",
        obs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let rows = std::fs::read_to_string(&out)
        .unwrap_or_default()
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (o, rows)
}

#[test]
fn a_record_with_gaps_has_an_output_row_for_every_grid_time() {
    // Grid times 0.002 and 0.004..0.006 have no row; y is missing at 0.003 (empty), 0.007
    // (NA) and 0.008 (NaN, nan).
    let record = "t,y1\n0.0,1.0\n0.001,2.0\n0.003,\n0.007,NA\n0.008,NaN\n0.009,nan\n0.010,3.0\n";
    let (o, rows) = filter_record(record);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        rows.len(),
        1 + 12,
        "a header, one row per grid time 0..=0.010 and the final row at 0.011 (after y(0.010))"
    );
    let t: Vec<f64> = rows[1..].iter().map(|r| r[0].parse().unwrap()).collect();
    for (k, t) in t.iter().enumerate() {
        assert!((t - k as f64 * 0.001).abs() < 1e-12, "row {k}: t = {t}");
    }
    assert!(
        stderr(&o).contains("4 of 11 grid times have no row, 4 cells of the 7 rows are missing"),
        "{}",
        stderr(&o)
    );
    // A missing sample is a prediction: the likelihood does not move over it.
    let loglik = |k: usize| rows[1 + k].last().unwrap().parse::<f64>().unwrap();
    assert_eq!(loglik(3), loglik(2), "nothing observed at 0.002");
    assert_eq!(loglik(10), loglik(7), "nothing observed at 0.007..0.009");
    assert_ne!(loglik(2), loglik(1), "y observed at 0.001");
    assert_ne!(loglik(11), loglik(10), "the last sample, y(0.010), is used");
}

#[test]
fn quoted_crlf_bom_records_with_extra_columns_in_any_order_are_read() {
    let plain = "t,y1\n0.0,1.0\n0.001,2.0\n0.002,1.5\n";
    let excel =
        "\u{feff}\"note\",\"y1\",\"t\"\r\n\"a, b\",1.0,0.0\r\nx,2.0,0.001\r\n,1.5,0.002\r\n";
    let (a, rows_a) = filter_record(plain);
    let (b, rows_b) = filter_record(excel);
    assert!(a.status.success() && b.status.success(), "{}", stderr(&b));
    assert_eq!(rows_a, rows_b);
}

#[test]
fn divergence_writes_rows_so_far_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "dt      = 0.001", "dt      = 0.01");
    let out = dir.path().join("out.csv");
    let o = run(&[
        "simulate",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(!o.status.success());
    assert!(!err.contains("panicked"));
    assert!(
        err.contains("diverged at step")
            && err.contains("(t = ")
            && (err.contains("is not finite") || err.contains("negative variance")),
        "{err}"
    );
    let text = std::fs::read_to_string(&out).expect("rows computed so far are written");
    let rows = text.lines().count() - 1;
    assert!(rows > 1 && rows < 1001, "{rows} rows");
    assert!(
        text.lines()
            .skip(1)
            .all(|l| !l.contains("NaN") && !l.contains("inf"))
    );
}

#[test]
fn library_entry_point_runs_without_the_binary() {
    use clap::Parser;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let cli = tdfilter_cli::Cli::parse_from([
        "tdfilter",
        "simulate",
        example("paper-fig2.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    tdfilter_cli::run(cli).unwrap();
    assert_eq!(
        std::fs::read_to_string(out).unwrap().lines().count(),
        10_002
    );
}

// ---------------------------------------------------------------- compare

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
        assert!(o.status.success(), "{}", stderr(&o));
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
    let o = run(&[
        "compare",
        path.to_str().unwrap(),
        "--runs",
        "2",
        "--filters",
        "paper",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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

/// `simulate`, then `filter` on its output (bit for bit), then `compare`, on `scenario`.
fn every_command_runs(scenario: &Path, n_names: usize, estimators: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (sim, filt, summary) = (
        dir.path().join("sim.csv"),
        dir.path().join("filt.csv"),
        dir.path().join("summary.csv"),
    );
    let s = scenario.to_str().unwrap();
    let o = run(&["simulate", s, "-o", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&[
        "filter",
        s,
        "--observations",
        sim.to_str().unwrap(),
        "-o",
        filt.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (
        std::fs::read_to_string(&sim).unwrap(),
        std::fs::read_to_string(&filt).unwrap(),
    );
    let (ha, hb): (Vec<&str>, Vec<&str>) = (
        a.lines().next().unwrap().split(',').collect(),
        b.lines().next().unwrap().split(',').collect(),
    );
    assert_eq!(hb.len(), 2 + 2 * n_names, "{hb:?}");
    let cols: Vec<usize> = hb
        .iter()
        .map(|h| ha.iter().position(|x| x == h).unwrap())
        .collect();
    for (ra, rb) in a.lines().zip(b.lines()).skip(1) {
        let fa: Vec<&str> = ra.split(',').collect();
        let expected: Vec<&str> = cols.iter().map(|&c| fa[c]).collect();
        assert_eq!(rb.split(',').collect::<Vec<_>>(), expected);
    }
    final_row_uses_the_last_sample(
        &a.lines().collect::<Vec<_>>(),
        &b.lines().collect::<Vec<_>>(),
    );
    let mut args = vec!["compare", s, "--runs", "3", "--filters", estimators];
    if estimators.split(',').any(|e| e == "pf") {
        args.extend(["--particles", "50"]); // only a study with the particle filter takes it
    }
    args.extend(["-o", summary.to_str().unwrap()]);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = std::fs::read_to_string(&summary).unwrap().lines().count() - 1;
    assert_eq!(rows, estimators.split(',').count() * n_names);
}

#[test]
fn one_state_and_two_sensors_run_through_every_command() {
    // N = 1 < M = 2: refused before (M <= N), now on runtime sizes.
    every_command_runs(
        &root().join("tests/data/one-state-two-sensors.toml"),
        1,
        "paper,gaussian-closure,ekf,pf",
    );
}

#[test]
fn fifteen_states_run_through_every_command() {
    // N = 15 > 12: refused before, now on runtime sizes.
    every_command_runs(
        &root().join("tests/data/fifteen-states.toml"),
        15,
        "gaussian-closure,ekf",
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
fn epoch_timestamps_are_a_uniform_grid() {
    // t = 1.7e9 + k dt: the rounding of the times (2.4e-7) is not a spacing error.
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    let scenario = example("consistent-h1.toml");
    simulate_to(&scenario, &sim);
    let text = std::fs::read_to_string(&sim).unwrap();
    let mut lines = text.lines();
    let mut shifted = format!("{}\n", lines.next().unwrap());
    for line in lines {
        let (t, rest) = line.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        shifted.push_str(&format!("{:?},{rest}\n", 1.7e9 + t));
    }
    let epoch = dir.path().join("epoch.csv");
    std::fs::write(&epoch, shifted).unwrap();
    let o = run(&[
        "filter",
        scenario.to_str().unwrap(),
        "--observations",
        epoch.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn endless_inputs_are_refused_without_reading_them_whole() {
    // (an input read whole would never end: the test would hang, not pass)
    let o = run(&["simulate", "/dev/zero"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("larger than 16 MiB"), "{}", stderr(&o));
    let o = run(&[
        "filter",
        example("consistent-h1.toml").to_str().unwrap(),
        "--observations",
        "/dev/zero",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("longer than 1024 KiB"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn plot_reads_only_the_columns_it_draws_and_refuses_an_empty_table() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    let fig = dir.path().join("fig.svg");
    let scenario = example("paper-fig1.toml");
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--diagnostics",
        "-o",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&sim).unwrap();
    assert!(
        text.contains("NaN"),
        "the diagnostics have NaN before t0 + h"
    );
    let o = run(&["plot", sim.to_str().unwrap(), "-o", fig.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let header_only = dir.path().join("empty.csv");
    std::fs::write(&header_only, text.lines().next().unwrap()).unwrap();
    let o = run(&[
        "plot",
        header_only.to_str().unwrap(),
        "-o",
        fig.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no rows to plot"), "{}", stderr(&o));
}

#[test]
fn an_indefinite_p_is_a_warning_and_an_error_under_strict() {
    // The paper's equations lose positive semi-definiteness on the paper's example
    // (docs/reproduction.md): a warning, the run completes; --strict stops there.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.csv");
    let scenario = example("paper-fig1.toml");
    let err = simulate_to(&scenario, &out);
    assert!(
        err.contains("warning: the paper estimator's P was not positive semi-definite from step")
            && err.contains("most negative eigenvalue"),
        "{err}"
    );
    let full = std::fs::read_to_string(&out).unwrap().lines().count();
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--strict",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--strict: P is not positive semi-definite at step"),
        "{}",
        stderr(&o)
    );
    let kept = std::fs::read_to_string(&out).unwrap().lines().count();
    assert!(kept > 1 && kept < full, "{kept} of {full} rows kept");
    // the warning (checked off the run's thread) names the step --strict stops at, and
    // the rows before it are kept
    let step_after = |text: &str, key: &str| -> usize {
        let rest = &text[text.find(key).unwrap() + key.len()..];
        rest.trim_start()
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let first = step_after(&err, "semi-definite from step");
    assert_eq!(first, step_after(&stderr(&o), "semi-definite at step"));
    assert_eq!(
        kept,
        first + 1,
        "the header and the rows before step {first}"
    );
    // a consistent filter gives no warning
    let o = run(&[
        "simulate",
        example("consistent-h1.toml").to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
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

#[test]
fn memory_is_counted_before_it_is_allocated() {
    // h = 1e5 at dt = 1e-5: 1e10 steps of delay. The EKF's augmented covariance would be
    // (3 · 1e10)² doubles: refused, naming the delay, dt and the bytes (was an abort).
    let dir = tempfile::tempdir().unwrap();
    let path = scenario_with(dir.path(), "delay   = 5.0", "delay   = 100000.0");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("dt      = 0.001", "dt      = 0.00001")
        .replace("horizon = 10.0", "horizon = 0.01");
    std::fs::write(&path, text).unwrap();
    let o = run(&["simulate", path.to_str().unwrap(), "--estimator", "ekf"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{err}"
    );
    assert!(
        err.contains("the ekf estimator needs")
            && err.contains("delay h = 100000")
            && err.contains("dt = 1e-5")
            && err.contains("above the limit"),
        "{err}"
    );
    // The paper's filter over a horizon of 1,000 steps, shorter than the delay, holds
    // 1,001 steps of history, not 2e10: it runs (was 240 GB).
    let out = dir.path().join("run.csv");
    simulate_to(&path, &out);
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().lines().count(),
        1 + 1001
    );
    // --max-memory lowers the limit
    let o = run(&[
        "simulate",
        example("paper-fig1.toml").to_str().unwrap(),
        "--max-memory",
        "100K",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("the paper estimator needs"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn observation_headers_and_rows_are_checked() {
    bad_observations(
        "t,y1,y1\n0.0,1.0,2.0\n0.001,1.0,2.0\n",
        &["the header names the column `y1` twice"],
    );
    bad_observations(
        "t,y1\n0.0,1.0,5.0\n0.001,1.0\n",
        &["line 2 has 3 fields, the header 2"],
    );
}

#[test]
fn records_from_r_and_excel_read_the_same() {
    // R's write.csv quotes every name; Excel's "CSV UTF-8" starts with a byte-order mark
    // and ends lines with CRLF; columns may come in any order, with text among them.
    let dir = tempfile::tempdir().unwrap();
    let scenario = example("consistent-h1.toml");
    let sim = dir.path().join("sim.csv");
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        sim.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&sim).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let (ti, yi) = (
        header.iter().position(|h| *h == "t").unwrap(),
        header.iter().position(|h| *h == "y1").unwrap(),
    );
    let mut r_style = String::from("\u{feff}\"station\",\"y1\",\"t\"\r\n");
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        r_style.push_str(&format!("\"north, 2\",{},{}\r\n", f[yi], f[ti]));
    }
    let (plain, r_file) = (dir.path().join("plain.csv"), dir.path().join("r.csv"));
    std::fs::write(&r_file, r_style).unwrap();
    let filter = |obs: &Path, out: &Path| {
        let o = run(&[
            "filter",
            scenario.to_str().unwrap(),
            "--observations",
            obs.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out).unwrap()
    };
    let a = filter(&sim, &plain);
    let b = filter(&r_file, &dir.path().join("from-r.csv"));
    assert_eq!(a, b, "the same record, bit for bit");
}

#[test]
fn the_bundled_record_with_gaps_is_filtered_on_its_grid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("est.csv");
    let o = run(&[
        "filter",
        example("two-parameters.toml").to_str().unwrap(),
        "--observations",
        root()
            .join("examples/records/two-sensors.csv")
            .to_str()
            .unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    // T = 20 at dt = 0.005: 4001 grid times, whatever rows the record lacks, and the
    // state at T + dt after the last sample
    assert_eq!(text.lines().count(), 1 + 4001 + 1);
    assert!(
        stderr(&o).contains("grid times have no row"),
        "{}",
        stderr(&o)
    );
}

/// Simulate `scenario` (with its seed) into a temporary record; `fit` it with `args`.
fn fit_on_simulated(scenario: &str, args: &[&str]) -> (std::process::Output, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let scenario = example(scenario);
    simulate_to(&scenario, &rec);
    let mut all = vec![
        "fit",
        scenario.to_str().unwrap(),
        "--observations",
        rec.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = run(&all);
    (o, dir)
}

#[test]
fn fit_recovers_a_simulated_delay_within_its_interval_and_prints_the_schema() {
    let (o, _dir) = fit_on_simulated(
        "delayed-feedback.toml",
        &["--estimator", "ekf", "--delay", "1.0:1.8:0.02", "--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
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
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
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
    let o = run(&[
        "fit",
        scenario.to_str().unwrap(),
        "--observations",
        rec.to_str().unwrap(),
        "--delay",
        "2:3:0.1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the delay h is not identified"),
        "{}",
        stderr(&o)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("open (2)"));
}

#[test]
fn the_pages_download_csv_is_the_clis_simulate_output_byte_for_byte() {
    // The page's "Download CSV" (tdfilter_wasm::simulate_csv, the same writer) against
    // `tdfilter simulate --estimator E -o -`, on scenarios with and without parameters.
    for (file, estimator) in [
        ("consistent-h1.toml", "paper"),
        ("consistent-h1.toml", "gaussian-closure"),
        ("known-linear.toml", "ekf"),
        ("two-parameters.toml", "paper"),
    ] {
        let path = example(file);
        let toml = std::fs::read_to_string(&path).unwrap();
        let page = tdfilter_wasm::simulate_csv(&toml, estimator.parse().unwrap()).unwrap();
        let o = run(&[
            "simulate",
            path.to_str().unwrap(),
            "--estimator",
            estimator,
            "-o",
            "-",
        ]);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        let cli = String::from_utf8(o.stdout).unwrap();
        assert!(cli.lines().count() > 10, "{file}: {cli}");
        assert!(
            page == cli,
            "{file} with {estimator}: the page's CSV differs from the CLI's"
        );
    }
}

#[test]
fn record_times_the_grid_cannot_resolve_gaps_too_long_and_reversed_rows_are_refused_plainly() {
    // 1.7e12 at dt = 0.001: one unit in the last place is 2.4e-4, a quarter of a step
    bad_observations(
        "t,y1\n1700000000000.0,1.0\n1700000000000.001,1.0\n1700000000000.0025,1.0\n",
        &["cannot be told apart at run.dt", "below the resolution"],
    );
    // a stray time a billion grid steps on
    bad_observations(
        "t,y1\n0.0,1.0\n0.001,1.0\n10000000.0,1.0\n",
        &["3 rows span", "grid times", "a gap or a stray time"],
    );
    // rows in reverse: said as such, not as "off the grid by -0.99999 steps"
    bad_observations(
        "t,y1\n1.0,1.0\n0.999,1.0\n",
        &["line 3", "before the previous row's time 1"],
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

#[test]
fn a_record_refused_after_rows_went_to_standard_output_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, "t,y1\n0.0,1.0\n0.001,2.0\n0.002,inf\n").unwrap();
    let o = run(&[
        "filter",
        example("paper-fig1.toml").to_str().unwrap(),
        "--observations",
        obs.to_str().unwrap(),
        "-o",
        "-",
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("already written to standard output")
            && !err.contains("no output was written"),
        "{err}"
    );
    // every row before the refused one (t = 0.002): the header, t = 0 and t = 0.001
    let out = String::from_utf8(o.stdout).unwrap();
    assert_eq!(out.lines().count(), 3, "{out}");
}

#[test]
fn fit_takes_explicit_candidate_delays() {
    let (o, _dir) = fit_on_simulated(
        "delayed-feedback.toml",
        &["--delay", "1.47,1.27,1.37", "--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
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
    assert!(stderr(&o).contains("not both"), "{}", stderr(&o));
}

#[test]
fn compare_reports_at_exactly_the_times_asked_and_refuses_repeats() {
    let s = example("delayed-feedback.toml");
    let s = s.to_str().unwrap();
    let o = run(&[
        "compare",
        s,
        "--runs",
        "2",
        "--filters",
        "gaussian-closure",
        "--times",
        "1.37,1.3,1.49",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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

#[test]
fn fit_with_the_papers_filter_on_its_example_says_its_moments_are_not_a_gaussian_laws() {
    let (o, _dir) = fit_on_simulated("paper-fig1.toml", &["--estimator", "paper", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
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
fn the_simulators_history_counts_against_the_memory_limit() {
    // the paper's delay: 5001 states of 3, 120 kB of history
    let text = std::fs::read_to_string(example("paper-fig1.toml")).unwrap();
    let mut v = tdfilter::io::scenario::Scenario::from_toml(&text)
        .unwrap()
        .validate()
        .unwrap();
    v.run.max_memory = 120_024;
    assert!(v.simulation(1).is_ok(), "exactly at the limit");
    v.run.max_memory = 120_023;
    let err = v.simulation(1).err().expect("refused").to_string();
    assert!(
        err.contains("simulator's delay history") && err.contains("120024 bytes"),
        "{err}"
    );
}

#[test]
fn line_numbers_are_right_in_crlf_files_too() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("lf.csv", "t,x1,m_x1,var_x1\n0,1,1,1\n0.1,abc,1,1\n"),
        ("crlf.csv", "t,x1,m_x1,var_x1\r\n0,1,1,1\r\n0.1,abc,1,1\r\n"),
        (
            "quoted.csv",
            "\"t\",\"x1\",\"m_x1\",\"var_x1\"\r\n\"0\",1,1,1\r\n0.1,\"abc\",1,1\r\n",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let o = run(&[
            "plot",
            path.to_str().unwrap(),
            "-o",
            dir.path().join("fig.svg").to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(
            stderr(&o).contains("line 3, column `x1`"),
            "{name}: {}",
            stderr(&o)
        );
    }
    bad_observations(
        "t,y1\r\n0.0,1.0\r\n0.001,abc\r\n",
        &["line 3", "column `y1`", "`abc` is not a number"],
    );
}

#[test]
fn an_option_the_estimator_does_not_take_is_an_error_not_ignored() {
    let s = example("consistent-h1.toml");
    let s = s.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["simulate", s, "--estimator", "ekf", "--particles", "10"],
            "--particles: only the particle filter",
        ),
        (
            vec!["simulate", s, "--estimator", "pf", "--stages", "3"],
            "--stages: only erlang-chain",
        ),
        (
            vec![
                "compare",
                s,
                "--runs",
                "1",
                "--filters",
                "ekf",
                "--particles",
                "10",
            ],
            "--particles: only the particle filter",
        ),
    ] {
        let o = run(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    let o = run(&[
        "simulate",
        s,
        "--estimator",
        "erlang-chain",
        "--stages",
        "3",
        "-o",
        "/dev/null",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn fit_lists_what_can_be_fitted_without_a_record() {
    let o = run(&["fit", example("elnino.toml").to_str().unwrap(), "--list"]);
    assert!(o.status.success(), "{}", stderr(&o));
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
    assert!(stderr(&o).contains("--observations"), "{}", stderr(&o));
}

#[test]
fn forecast_writes_the_horizon_past_the_record_and_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let scenario = example("elnino.toml");
    simulate_to(&scenario, &rec);
    let s = scenario.to_str().unwrap();
    let args = ["forecast", s, "--observations", rec.to_str().unwrap()];
    let mut ok = args.to_vec();
    ok.extend(["--horizon", "12", "--set", "a=-0.2,sigma_v=0.3", "-o", "-"]);
    let o = run(&ok);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,m_x1,var_x1,m_y1,var_y1");
    assert_eq!(lines.len(), 1 + 13, "t_R and 12 steps past it");
    assert!(lines[1].starts_with("732.0,"), "{}", lines[1]);
    assert!(lines[13].starts_with("744.0,"), "{}", lines[13]);
    // the variance of a sample includes the noise per sample, sigma_v² = 0.09
    let last: Vec<f64> = lines[13].split(',').map(|v| v.parse().unwrap()).collect();
    assert!((last[4] - last[2] - 0.09).abs() < 1e-12, "{last:?}");
    assert!(stderr(&o).contains("forecast to t = 744"), "{}", stderr(&o));
    for (extra, needle) in [
        (vec!["--horizon", "2.5"], "whole number of steps"),
        (vec!["--horizon", "3", "--set", "nope=1"], "nope"),
        (vec!["--horizon", "3", "--set", "a"], "NAME=VALUE"),
    ] {
        let mut bad = args.to_vec();
        bad.extend(extra);
        let o = run(&bad);
        assert!(!o.status.success(), "accepted {bad:?}");
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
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
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = &j["residuals"]["components"][0];
    assert_eq!(r["n"], 732);
    assert!(r["p_value"].as_f64().unwrap() > 0.0);
    let w = &j["without_delay"];
    assert_eq!((w["fitted"].as_u64(), w["df"].as_u64()), (Some(1), Some(2)));
    assert!(w["loglik"].as_f64().unwrap() <= j["loglik"].as_f64().unwrap() + 1e-9);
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
    let o = run(&[
        "filter",
        scenario.to_str().unwrap(),
        "--observations",
        sim.to_str().unwrap(),
        "-o",
        filtered.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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
    let o = run(&[
        "fit",
        scenario.to_str().unwrap(),
        "--observations",
        sim.to_str().unwrap(),
        "--input-delay",
        "1.3:1.8:0.02",
        "--fit",
        "a,g",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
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
    let o = run(&[
        "filter",
        scenario.to_str().unwrap(),
        "--observations",
        obs.to_str().unwrap(),
        "-o",
        "/dev/null",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("line 3") && stderr(&o).contains("u1"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&obs, "t,u1,y1\n0.0,1.0,0.1\n0.2,1.0,0.3\n").unwrap();
    let o = run(&[
        "filter",
        scenario.to_str().unwrap(),
        "--observations",
        obs.to_str().unwrap(),
        "-o",
        "/dev/null",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("cannot be missing"), "{}", stderr(&o));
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
    let o = run(&[
        "fit",
        scenario.to_str().unwrap(),
        "--observations",
        obs.to_str().unwrap(),
        "--input-delay",
        "0.5:2.0:0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("its dead time is not identified"),
        "{}",
        stderr(&o)
    );
    // a model with an input cannot be simulated without one
    let no_input = dir.path().join("no-input.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    let i = text.find("[input]").unwrap();
    let j = text[i..].find("[truth]").unwrap() + i;
    std::fs::write(&no_input, format!("{}{}", &text[..i], &text[j..])).unwrap();
    let o = run(&["simulate", no_input.to_str().unwrap(), "-o", "/dev/null"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("[input]"), "{}", stderr(&o));
}

/// The dead-time example with its `[input]` table replaced by `input` and `[run]` given
/// `t0`, written into `dir`.
fn dead_time_with_input(dir: &Path, input: &str, t0: f64) -> PathBuf {
    let text = std::fs::read_to_string(example("dead-time.toml")).unwrap();
    let i = text.find("[input]").unwrap();
    let j = text[i..].find("[truth]").unwrap() + i;
    let text = format!("{}[input]\n{input}\n\n{}", &text[..i], &text[j..])
        .replace("[run]\n", &format!("[run]\nt0 = {t0:?}\n"));
    let path = dir.join("input.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The `u1` column of `simulate`'s output for `scenario`.
fn simulated_input(scenario: &Path, dir: &Path) -> Vec<f64> {
    let out = dir.join("u.csv");
    simulate_to(scenario, &out);
    let text = std::fs::read_to_string(out).unwrap();
    let mut lines = text.lines();
    let c = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "u1")
        .unwrap();
    lines
        .map(|l| l.split(',').nth(c).unwrap().parse().unwrap())
        .collect()
}

/// issue 40, item 5: `[input]` accepted nonsense (`width = -1`, `start = nan`: an input 0
/// throughout, silently), switched a PRBS off its hold grid (`t0 = 0.7, period = 0.3, dt
/// = 0.1`: at t = 8.3) and made the default seed a square wave for its first 9 holds.
#[test]
fn input_generators_are_checked_and_switch_on_their_hold_grid() {
    let dir = tempfile::tempdir().unwrap();
    for (input, needle) in [
        (
            "kind = \"pulses\"\nperiod = 2.0\nwidth = -1.0",
            "input.width: -1 is not a positive time",
        ),
        ("kind = \"step\"\nstart = nan", "input.start: NaN"),
        (
            "kind = \"prbs\"\nperiod = 0.25",
            "input.period: 0.25 is 2.5 steps of dt = 0.1",
        ),
        (
            "kind = \"step\"\nperiod = 2.0",
            "input.period: kind = \"step\" has no period",
        ),
        (
            "kind = \"sines\"\nperiods = [0.2]",
            "input.periods[0]: 0.2 is not a period longer than two steps",
        ),
        (
            "kind = \"step\"\nstart = 500.0",
            "input.start: 500 is after the run's last time 200",
        ),
    ] {
        let path = dead_time_with_input(dir.path(), input, 0.0);
        let o = run(&["simulate", path.to_str().unwrap(), "-o", "/dev/null"]);
        assert!(!o.status.success(), "{input} accepted");
        assert!(stderr(&o).contains(needle), "{input}: {}", stderr(&o));
    }
    // the holds in whole steps: 3 steps of 0.1 from t0 = 0.7
    let path = dead_time_with_input(dir.path(), "kind = \"prbs\"\nperiod = 0.3", 0.7);
    let u = simulated_input(&path, dir.path());
    let switches: Vec<usize> = (1..u.len()).filter(|&k| u[k] != u[k - 1]).collect();
    assert!(switches.len() > 200);
    assert!(switches.iter().all(|k| k % 3 == 0), "{switches:?}");
    // the default seed: a coin from the first hold, not a square wave
    let path = dead_time_with_input(dir.path(), "kind = \"prbs\"\nperiod = 0.1", 0.0);
    let u = simulated_input(&path, dir.path());
    assert!(
        !(1..10).all(|k| u[k] != u[k - 1]),
        "a square wave: {:?}",
        &u[..10]
    );
}

/// issue 40, item 10: messages that misled. `simulate` suggested `simulate --input FILE`
/// (there is none); the derivative-form refusal with a noise per sample said to take a
/// smaller `run.dt` (dt · λmax is the same at every dt there); `input_delay < 0` said
/// "must be positive" (0 is allowed); `input_delay = 1e300` was printed with 300 digits;
/// a ragged matrix was "found 3x2".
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
    let e = failing(&[
        "simulate",
        path.to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        "/dev/null",
    ]);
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
    let o = run(&[
        "simulate",
        path.to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        "/dev/null",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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
    let o = run(&[
        "compare",
        scenario.to_str().unwrap(),
        "--runs",
        "4",
        "--filters",
        "ekf,gaussian-closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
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

/// The joint profile over `(h, τ)` (model.md §12): each delay's interval with the other
/// maximised out; a state delay the model does not use (`a_delay = 0`) is flat and said
/// to be unidentified, the dead time is found.
#[test]
fn fit_profiles_the_state_delay_and_the_dead_time_jointly() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = example("dead-time.toml");
    let sim = dir.path().join("sim.csv");
    simulate_to(&scenario, &sim);
    let o = run(&[
        "fit",
        scenario.to_str().unwrap(),
        "--observations",
        sim.to_str().unwrap(),
        "--delay",
        "0.1:0.3:0.1",
        "--input-delay",
        "1.4:1.7:0.05",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["profiled"], "delay,input_delay");
    assert_eq!(j["joint"]["loglik"].as_array().unwrap().len(), 7);
    assert_eq!(j["joint"]["loglik"][0].as_array().unwrap().len(), 3);
    let (lo, hi) = (
        j["input_delay"]["ci95"][0].as_f64().unwrap(),
        j["input_delay"]["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo <= 1.55 && 1.55 <= hi, "[{lo}, {hi}]");
    assert_eq!(j["delay"]["flat"], true, "a_delay = 0: h is not identified");
    assert!(stderr(&o).contains("not identified"), "{}", stderr(&o));
    // the pair: two fitted quantities
    assert_eq!(j["fitted"], 2);
}

/// Run the binary with `args` and wait for it, failing (rather than hanging the suite)
/// if it has not ended after five minutes: a stop that does not reach a thread would be a
/// hang.
fn run_watched(args: &[&str]) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let outs = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut out, &mut v).unwrap();
        v
    });
    let errs = std::thread::spawn(move || {
        let mut v = Vec::new();
        std::io::Read::read_to_end(&mut err, &mut v).unwrap();
        v
    });
    for _ in 0..3000 {
        if let Some(status) = child.try_wait().unwrap() {
            return Output {
                status,
                stdout: outs.join().unwrap(),
                stderr: errs.join().unwrap(),
            };
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let _ = child.kill();
    panic!("`tdfilter {}` did not end", args.join(" "));
}

#[test]
fn a_long_record_is_read_ahead_and_stops_with_the_run() {
    // A record of twelve of the reading thread's batches (8,192 rows each; at most four
    // queued, so it is still reading when the run stops): the run that stops early
    // (--strict at the paper filter's first indefinite P, past step 5000) ends although
    // the reading is ahead of it (on standard output with every row before it); a bad cell
    // in a late batch is the error at its line, after the rows before it.
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenario_with(dir.path(), "horizon = 10.0", "horizon = 100.0");
    let record = dir.path().join("record.csv");
    // (simulated with the Gaussian closure: the paper's filter diverges at t = 39)
    let simulated = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        record.to_str().unwrap(),
    ]);
    assert!(simulated.status.success(), "{}", stderr(&simulated));
    let out = dir.path().join("out.csv");
    let (s, r, o) = (
        scenario.to_str().unwrap(),
        record.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let stopped = run_watched(&["filter", s, "--observations", r, "--strict", "-o", o]);
    assert!(!stopped.status.success());
    let err = stderr(&stopped);
    assert!(
        err.contains("--strict: P is not positive semi-definite at step")
            && err.contains("no output was written")
            && !out.exists(),
        "{err}"
    );
    // on standard output the rows before the step it stops at are written, all of them
    let stopped = run_watched(&["filter", s, "--observations", r, "--strict", "-o", "-"]);
    let err = stderr(&stopped);
    let key = "semi-definite at step ";
    let step: usize = err[err.find(key).unwrap() + key.len()..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(step > 5000, "{err}");
    let rows = String::from_utf8(stopped.stdout).unwrap().lines().count();
    assert_eq!(
        rows,
        1 + step,
        "the header and the rows before step {step}: {err}"
    );

    let text = std::fs::read_to_string(&record).unwrap();
    let bad_line = 75_000; // a line of the file (the header is line 1)
    let edited: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == bad_line {
                let mut cells: Vec<&str> = l.split(',').collect();
                let y = text
                    .lines()
                    .next()
                    .unwrap()
                    .split(',')
                    .position(|h| h == "y1")
                    .unwrap();
                cells[y] = "x";
                format!("{}\n", cells.join(","))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, edited).unwrap();
    let o = run_watched(&[
        "filter",
        s,
        "--estimator",
        "gaussian-closure",
        "--observations",
        bad.to_str().unwrap(),
        "-o",
        "-",
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains(&format!(
            "line {bad_line}, column `y1`: `x` is not a number"
        )),
        "{err}"
    );
    // the header and a row per grid time before the bad line's (line 2 is step 0)
    let rows = String::from_utf8(o.stdout).unwrap().lines().count();
    assert_eq!(rows, 1 + (bad_line - 2), "{err}");
}
