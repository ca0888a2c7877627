//! Helpers of the integration tests of the `tdfilter` binary: the binary, the bundled
//! examples, a run and its stderr, a simulated record, golden files, edited scenarios and
//! the checks of a refused input.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `tdfilter` binary of this build.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tdfilter"))
}

/// The repository's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A bundled example scenario.
pub fn example(name: &str) -> PathBuf {
    root().join("examples").join(name)
}

/// `tdfilter ARGS...`, run to its end.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Its standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A run whose stderr contains `needle`: a panic showing the stderr if not.
#[track_caller]
pub fn assert_stderr_contains(o: &Output, needle: &str) {
    assert!(stderr(o).contains(needle), "{}", stderr(o));
}

/// A run that must have succeeded: a panic showing its stderr if it did not.
#[track_caller]
pub fn assert_success(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// `tdfilter ARGS...`, which must succeed (a panic showing the arguments and stderr if
/// not), run to its end.
#[track_caller]
pub fn run_ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(
        o.status.success(),
        "tdfilter {}:\n{}",
        args.join(" "),
        stderr(&o)
    );
    o
}

/// Its standard output as JSON (one object), or a panic showing both streams.
#[track_caller]
pub fn json(o: &Output) -> serde_json::Value {
    assert_success(o);
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stdout)))
}

/// `tdfilter simulate SCENARIO -o OUT`, which must succeed; its stderr.
#[track_caller]
pub fn simulate_to(scenario: &Path, out: &Path) -> String {
    let o = run_ok(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    stderr(&o)
}

/// `COMMAND SCENARIO --observations RECORD REST...`: the arguments of a run on a record.
pub fn on_record<'a>(
    command: &'a str,
    scenario: &'a Path,
    record: &'a Path,
    rest: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        command,
        scenario.to_str().unwrap(),
        "--observations",
        record.to_str().unwrap(),
    ];
    args.extend_from_slice(rest);
    args
}

/// `tdfilter COMMAND SCENARIO --observations RECORD REST...`, run to its end.
pub fn run_on(command: &str, scenario: &Path, record: &Path, rest: &[&str]) -> Output {
    run(&on_record(command, scenario, record, rest))
}

/// [`run_on`], which must succeed (a panic showing the arguments and stderr if not).
#[track_caller]
pub fn run_on_ok(command: &str, scenario: &Path, record: &Path, rest: &[&str]) -> Output {
    run_ok(&on_record(command, scenario, record, rest))
}

/// A bundled example simulated (which must succeed) to `dir/sim.csv`: the example's path
/// and the record's.
#[track_caller]
pub fn simulated(dir: &Path, example_name: &str) -> (PathBuf, PathBuf) {
    let (scenario, sim) = (example(example_name), dir.join("sim.csv"));
    simulate_to(&scenario, &sim);
    (scenario, sim)
}

/// An example's text with each `(from, to)` replaced (each `from` must be in it), written
/// to `dir/name`.
pub fn example_with(dir: &Path, example_name: &str, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(example(example_name)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{example_name} has no `{from}`");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Compare with (or, with UPDATE_GOLDEN=1, write) a golden file.
pub fn golden(name: &str, actual: &str) {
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

/// `filter` has one row more than the record it read: the state at `t_K + dt` after the
/// last sample `y_K`, whose likelihood differs from the last record row's.
pub fn final_row_uses_the_last_sample(record: &[&str], filtered: &[&str]) {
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

/// Write the paper scenario with one edit to a temporary directory.
pub fn scenario_with(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(example("paper-fig1.toml")).unwrap();
    assert!(text.contains(from), "fixture edit `{from}` not found");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

/// Run `tdfilter ARGS -o OUT` on a bad input: non-zero exit, no panic, `out`'s previous
/// content kept and no temporary file left, a message with all `needles`.
#[track_caller]
pub fn assert_rejected(args: &[&str], out: &Path, needles: &[&str]) {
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

/// Write an observation CSV and run `filter` on it, expecting rejection.
pub fn bad_observations(csv: &str, needles: &[&str]) {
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
