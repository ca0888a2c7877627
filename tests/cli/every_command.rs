//! Models of sizes the fixed-size paths do not cover (one state and two sensors, fifteen
//! states) through `simulate`, `filter` and `compare`.

use std::path::Path;

use crate::common::{final_row_uses_the_last_sample, root, run_ok};

/// `simulate`, then `filter` on its output (bit for bit), then `compare`, on `scenario`.
fn every_command_runs(scenario: &Path, n_names: usize, estimators: &str) {
    let dir = tempfile::tempdir().unwrap();
    let (sim, filt, summary) = (
        dir.path().join("sim.csv"),
        dir.path().join("filt.csv"),
        dir.path().join("summary.csv"),
    );
    let s = scenario.to_str().unwrap();
    run_ok(&["simulate", s, "-o", sim.to_str().unwrap()]);
    run_ok(&[
        "filter",
        s,
        "--observations",
        sim.to_str().unwrap(),
        "-o",
        filt.to_str().unwrap(),
    ]);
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
    run_ok(&args);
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
