//! Helpers of the integration tests of the `tdfilter` binary: the binary, the bundled
//! examples, a run and its stderr, a simulated record.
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

/// Its standard output as JSON (one object), or a panic showing both streams.
pub fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stdout)))
}

/// `tdfilter simulate SCENARIO -o OUT`, which must succeed; its stderr.
pub fn simulate_to(scenario: &Path, out: &Path) -> String {
    let o = run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    stderr(&o)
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
