//! `plot`: the paper's panels from `simulate`'s output (or `simulate --plot`), only the
//! columns it draws read, and line numbers in its errors.

use crate::common::{assert_stderr_contains, bad_observations, example, run, run_ok, stderr};

#[test]
fn plot_writes_an_svg_with_the_paper_panels() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let svg = dir.path().join("fig.svg");
    let svg2 = dir.path().join("fig2.svg");
    let scenario = example("paper-fig1.toml");
    run_ok(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    run_ok(&["plot", csv.to_str().unwrap(), "-o", svg2.to_str().unwrap()]);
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

#[test]
fn plot_reads_only_the_columns_it_draws_and_refuses_an_empty_table() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.csv");
    let fig = dir.path().join("fig.svg");
    let scenario = example("paper-fig1.toml");
    run_ok(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--diagnostics",
        "-o",
        sim.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&sim).unwrap();
    assert!(
        text.contains("NaN"),
        "the diagnostics have NaN before t0 + h"
    );
    run_ok(&["plot", sim.to_str().unwrap(), "-o", fig.to_str().unwrap()]);
    let header_only = dir.path().join("empty.csv");
    std::fs::write(&header_only, text.lines().next().unwrap()).unwrap();
    let o = run(&[
        "plot",
        header_only.to_str().unwrap(),
        "-o",
        fig.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert_stderr_contains(&o, "no rows to plot");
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
