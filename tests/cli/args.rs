//! The command line itself: clap's definition, the help texts, an option the estimator does
//! not take, and the library entry point that runs a command without the binary.

use clap::CommandFactory;

use crate::common::{example, run, run_ok, stderr};

#[test]
fn clap_definition_is_consistent() {
    tdfilter_cli::Cli::command().debug_assert();
}

#[test]
fn help_explains_model_and_formats() {
    for cmd in ["simulate", "filter", "extend", "plot"] {
        let o = run_ok(&[cmd, "--help"]);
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
    run_ok(&[
        "simulate",
        s,
        "--estimator",
        "erlang-chain",
        "--stages",
        "3",
        "-o",
        "/dev/null",
    ]);
}
