//! `forecast`: the horizon past the record, and what it refuses.

use crate::common::{assert_stderr_contains, example, run, run_ok, simulate_to, stderr};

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
    let o = run_ok(&ok);
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,m_x1,var_x1,m_y1,var_y1");
    assert_eq!(lines.len(), 1 + 13, "t_R and 12 steps past it");
    assert!(lines[1].starts_with("732.0,"), "{}", lines[1]);
    assert!(lines[13].starts_with("744.0,"), "{}", lines[13]);
    // the variance of a sample includes the noise per sample, sigma_v² = 0.09
    let last: Vec<f64> = lines[13].split(',').map(|v| v.parse().unwrap()).collect();
    assert!((last[4] - last[2] - 0.09).abs() < 1e-12, "{last:?}");
    assert_stderr_contains(&o, "forecast to t = 744");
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
