//! The adapter computes natively exactly what the CLI computes: its final estimate for
//! the bundled paper scenario equals the CLI's golden output bit for bit. The browser
//! test compares the page's value with the same golden row.

use tdfilter::Theorem1Variant;

/// The text of `examples/<name>`.
fn example(name: &str) -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    std::fs::read_to_string(format!("{root}/examples/{name}")).unwrap()
}

fn golden_last_row(name: &str) -> (Vec<String>, Vec<f64>) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let text = std::fs::read_to_string(format!("{root}/tests/golden/{name}")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let last = lines.rfind(|l| !l.starts_with('#')).unwrap();
    (
        header,
        last.split(',').map(|v| v.parse().unwrap()).collect(),
    )
}

#[test]
fn final_estimates_equal_the_cli_golden_values() {
    for case in ["paper-fig1", "paper-fig2"] {
        let toml = example(&format!("{case}.toml"));
        let run = tdfilter_wasm::run(
            &toml,
            &[Theorem1Variant::Paper, Theorem1Variant::GaussianClosure],
            500,
        )
        .unwrap();
        let (header, row) = golden_last_row(&format!("{case}.sample.csv"));
        assert_eq!(row[0], 10.0, "the golden sample ends at T");
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let paper = &run.tracks[0];
        assert_eq!(paper.kept.final_m[2], row[col("m_theta")]); // bit for bit
        assert_eq!(paper.kept.final_var[2], row[col("var_theta")]);
        assert_eq!(paper.kept.final_m[0], row[col("m_x1")]);
        assert_eq!(run.t.len(), 501);
        assert!(run.tracks[1].kept.final_m[2].is_finite());
    }
}

#[test]
fn the_page_profiles_the_delay_of_a_simulated_record() {
    let toml = example("delayed-feedback.toml");
    let p =
        tdfilter_wasm::delay_profile(&toml, 1.0, 1.8, 0.02, tdfilter::Estimator::GaussianClosure)
            .unwrap();
    assert_eq!(p.grid().len(), 41);
    assert_eq!(p.truth(), 1.37);
    assert!(!p.flat());
    let (lo, hi) = (p.lower(), p.upper());
    assert!(
        lo < p.estimate() && p.estimate() < hi,
        "{lo} {} {hi}",
        p.estimate()
    );
}

#[test]
fn the_pages_fit_grid_is_whole_steps_around_the_scenarios_delay() {
    // consistent-h1: h = 1, dt = 0.005, so d = 200 steps: candidates 98..=302 by 3 steps
    let toml = example("consistent-h1.toml");
    let p =
        tdfilter_wasm::delay_profile_around(&toml, tdfilter::Estimator::GaussianClosure).unwrap();
    let grid = p.grid();
    assert!(grid[0] <= 0.5 && grid[0] > 0.48, "{grid:?}");
    assert!(*grid.last().unwrap() >= 1.5 && *grid.last().unwrap() < 1.52);
    assert!(grid.len() >= 60 && grid.len() <= 70, "{}", grid.len());
    assert!(
        grid.iter().any(|&h| (h - 1.0).abs() < 1e-9),
        "the true delay is a candidate"
    );
}

#[test]
fn the_page_fits_the_dead_time_of_the_dead_time_example_and_not_its_unused_state_delay() {
    let toml = example("dead-time.toml");
    let profiles =
        tdfilter_wasm::delay_profiles_around(&toml, tdfilter::Estimator::GaussianClosure).unwrap();
    assert_eq!(
        profiles.len(),
        1,
        "a_delay = 0: the state delay is not profiled"
    );
    let p = &profiles[0];
    assert_eq!(p.kind(), "input");
    assert_eq!(p.estimator(), "ekf");
    assert_eq!(p.truth(), 1.55);
    assert_eq!(p.grid().len(), 61);
    assert!(!p.flat());
    let (lo, hi) = (p.lower(), p.upper());
    assert!(
        lo <= p.estimate() && p.estimate() <= hi,
        "{lo} {} {hi}",
        p.estimate()
    );
    assert!(
        lo <= 1.55 && 1.55 <= hi,
        "the interval [{lo}, {hi}] holds τ = 1.55"
    );
    // the paper's scenario has a delayed state and no input: its delay alone
    let paper = tdfilter_wasm::delay_profiles_around(
        &example("consistent-h1.toml"),
        tdfilter::Estimator::GaussianClosure,
    )
    .unwrap();
    assert_eq!(
        paper.iter().map(|p| p.kind()).collect::<Vec<_>>(),
        ["state"]
    );
}

#[test]
fn the_page_asks_what_would_be_refused_without_running() {
    let fig1 = example("paper-fig1.toml");
    let small_b = fig1.replace("b  = [[1.0]]", "b  = [[0.1]]");
    assert_ne!(small_b, fig1);
    let r = tdfilter_wasm::refusals(&[fig1.clone(), small_b], &[tdfilter::Estimator::Paper]);
    assert_eq!(r[0], "");
    assert!(r[1].contains("filter.p0"), "{}", r[1]);
    let ekf = tdfilter_wasm::refusals(&[fig1], &[tdfilter::Estimator::Ekf]);
    assert!(ekf[0].contains("not run in the page"), "{}", ekf[0]);
}

#[test]
fn the_pages_run_carries_the_cross_covariance_against_its_bound() {
    use tdfilter::Theorem1Variant::{GaussianClosure, Paper};
    let run =
        tdfilter_wasm::run(&example("paper-fig1.toml"), &[Paper, GaussianClosure], 500).unwrap();
    assert_eq!(run.delay, Some(5.0));
    let last = |j: usize| *run.tracks[j].bound_ratio.last().unwrap();
    assert_eq!(run.tracks[0].bound_ratio.len(), run.t.len());
    // the paper's eq. (29) breaks the bound every covariance obeys by orders of magnitude;
    // the closure keeps it a covariance
    assert!(last(0) > 1e3, "paper: {}", last(0));
    assert!(last(1) <= 1.0 + 1e-9, "closure: {}", last(1));
    assert!(run.tracks[0].bound_ratio[0].is_nan() || run.tracks[0].bound_ratio[0] <= 1.0 + 1e-9);
}

/// A scenario with a known input (model.md §12): the page's run carries the input at the
/// plotted times, the CLI's `u1` column at those times.
#[test]
fn the_pages_run_carries_the_known_input_it_was_driven_with() {
    let toml = example("dead-time.toml");
    let run = tdfilter_wasm::run_estimators(&toml, &[tdfilter::Estimator::Ekf], 300, &mut |_| {})
        .unwrap();
    assert_eq!(run.inputs, 1);
    assert_eq!(run.u.len(), run.t.len());
    let csv = tdfilter_wasm::simulate_csv(&toml, tdfilter::Estimator::Ekf).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (ct, cu) = (
        header.iter().position(|h| *h == "t").unwrap(),
        header.iter().position(|h| *h == "u1").unwrap(),
    );
    let rows: Vec<(f64, f64)> = lines
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            (f[ct], f[cu])
        })
        .collect();
    for (t, u) in run.t.iter().zip(&run.u) {
        let row = rows.iter().find(|r| r.0 == *t).unwrap();
        assert_eq!(row.1, *u, "u at t = {t}");
    }
    // a PRBS: both levels are drawn
    assert!(run.u.iter().any(|&u| u > 0.0) && run.u.iter().any(|&u| u < 0.0));
}
