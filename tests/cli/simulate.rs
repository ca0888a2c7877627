//! `simulate`: the golden samples of the bundled scenarios, the seed, a run that diverges,
//! the indefinite-`P` warning and `--strict`, the memory limit, the page's CSV, and the
//! generators of a known input.

use std::path::{Path, PathBuf};

use crate::common::{
    assert_stderr_contains, example, golden, run, run_ok, scenario_with, simulate_to, stderr,
};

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
fn simulate_golden_on_bundled_scenarios() {
    for name in ["paper-fig1", "paper-fig2"] {
        let o = run_ok(&[
            "simulate",
            example(&format!("{name}.toml")).to_str().unwrap(),
        ]);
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
    assert_stderr_contains(&o, "--strict: P is not positive semi-definite at step");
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
    let o = run_ok(&[
        "simulate",
        example("consistent-h1.toml").to_str().unwrap(),
        "--estimator",
        "gaussian-closure",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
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
    assert_stderr_contains(&o, "the paper estimator needs");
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
        let o = run_ok(&[
            "simulate",
            path.to_str().unwrap(),
            "--estimator",
            estimator,
            "-o",
            "-",
        ]);
        let cli = String::from_utf8(o.stdout).unwrap();
        assert!(cli.lines().count() > 10, "{file}: {cli}");
        assert!(
            page == cli,
            "{file} with {estimator}: the page's CSV differs from the CLI's"
        );
    }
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
