//! `filter` and the records it reads: the round trip from `simulate` bit for bit, records
//! quoted, with CRLF, a byte-order mark, gaps and missing cells, every bad record refused
//! (its line named, no output kept), and the reading thread.

use std::path::Path;
use std::process::Output;

use crate::common::{
    assert_stderr_contains, assert_success, bad_observations, bin, example,
    final_row_uses_the_last_sample, root, run, run_ok, run_on, run_on_ok, scenario_with, simulated,
    stderr,
};

/// `filter` on `record` (written to a file) with the paper's scenario; the output's rows.
fn filter_record(record: &str) -> (std::process::Output, Vec<Vec<String>>) {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, record).unwrap();
    let out = dir.path().join("out.csv");
    let o = run_on(
        "filter",
        &example("paper-fig1.toml"),
        &obs,
        &["-o", out.to_str().unwrap()],
    );
    let rows = std::fs::read_to_string(&out)
        .unwrap_or_default()
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (o, rows)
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

/// The index of the column `y1` in a record's header (its first line).
fn y1_column(text: &str) -> usize {
    text.lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "y1")
        .unwrap()
}

#[test]
fn a_quoted_record_and_its_plain_copy_filter_to_the_same_bytes() {
    // a record and its copy with every cell quoted (as R's write.csv quotes): one answer,
    // and one error text naming the same line (a blank line before it included)
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sim) = simulated(dir.path(), "paper-fig2.toml");
    let text = std::fs::read_to_string(&sim).unwrap();
    let y1 = y1_column(&text);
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
        let o = run_on("filter", &scenario, obs, &["-o", out.to_str().unwrap()]);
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
    let (scenario, sim) = simulated(dir.path(), "paper-fig2.toml");
    let filt = dir.path().join("filt.csv");
    run_on_ok("filter", &scenario, &sim, &["-o", filt.to_str().unwrap()]);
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
    assert_success(&o);
    assert_eq!(out.len(), 1 + 3);
}

#[test]
fn a_record_with_gaps_has_an_output_row_for_every_grid_time() {
    // Grid times 0.002 and 0.004..0.006 have no row; y is missing at 0.003 (empty), 0.007
    // (NA) and 0.008 (NaN, nan).
    let record = "t,y1\n0.0,1.0\n0.001,2.0\n0.003,\n0.007,NA\n0.008,NaN\n0.009,nan\n0.010,3.0\n";
    let (o, rows) = filter_record(record);
    assert_success(&o);
    assert_eq!(
        rows.len(),
        1 + 12,
        "a header, one row per grid time 0..=0.010 and the final row at 0.011 (after y(0.010))"
    );
    let t: Vec<f64> = rows[1..].iter().map(|r| r[0].parse().unwrap()).collect();
    for (k, t) in t.iter().enumerate() {
        assert!((t - k as f64 * 0.001).abs() < 1e-12, "row {k}: t = {t}");
    }
    assert_stderr_contains(
        &o,
        "4 of 11 grid times have no row, 4 cells of the 7 rows are missing",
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
    let (scenario, sim) = simulated(dir.path(), "consistent-h1.toml");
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
        run_on_ok("filter", &scenario, obs, &["-o", out.to_str().unwrap()]);
        std::fs::read_to_string(out).unwrap()
    };
    let a = filter(&sim, &plain);
    let b = filter(&r_file, &dir.path().join("from-r.csv"));
    assert_eq!(a, b, "the same record, bit for bit");
}

#[test]
fn epoch_timestamps_are_a_uniform_grid() {
    // t = 1.7e9 + k dt: the rounding of the times (2.4e-7) is not a spacing error.
    let dir = tempfile::tempdir().unwrap();
    let (scenario, sim) = simulated(dir.path(), "consistent-h1.toml");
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
    run_on_ok("filter", &scenario, &epoch, &[]);
}

#[test]
fn the_bundled_record_with_gaps_is_filtered_on_its_grid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("est.csv");
    let o = run_on_ok(
        "filter",
        &example("two-parameters.toml"),
        &root().join("examples/records/two-sensors.csv"),
        &[
            "--estimator",
            "gaussian-closure",
            "-o",
            out.to_str().unwrap(),
        ],
    );
    let text = std::fs::read_to_string(&out).unwrap();
    // T = 20 at dt = 0.005: 4001 grid times, whatever rows the record lacks, and the
    // state at T + dt after the last sample
    assert_eq!(text.lines().count(), 1 + 4001 + 1);
    assert_stderr_contains(&o, "grid times have no row");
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
fn endless_inputs_are_refused_without_reading_them_whole() {
    // (an input read whole would never end: the test would hang, not pass)
    let o = run(&["simulate", "/dev/zero"]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "larger than 16 MiB");
    let o = run_on(
        "filter",
        &example("consistent-h1.toml"),
        Path::new("/dev/zero"),
        &[],
    );
    assert!(!o.status.success());
    assert_stderr_contains(&o, "longer than 1024 KiB");
}

#[test]
fn a_record_refused_after_rows_went_to_standard_output_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let obs = dir.path().join("obs.csv");
    std::fs::write(&obs, "t,y1\n0.0,1.0\n0.001,2.0\n0.002,inf\n").unwrap();
    let o = run_on("filter", &example("paper-fig1.toml"), &obs, &["-o", "-"]);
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
    run_ok(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        record.to_str().unwrap(),
    ]);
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
                let y = y1_column(&text);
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
