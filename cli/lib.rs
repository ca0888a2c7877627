//! The `tdfilter` command-line tool as a library, so tests can call [`run`] directly.
//!
//! Subcommands: `simulate` (truth + observations + filter estimates as CSV), `filter`
//! (the filter on measured data), `fit` (the delay and constants from a record),
//! `forecast` (the state and the samples past a record's end, with their variances),
//! `compare` (Monte Carlo over estimators), `extend` (print the Theorem 2 construction),
//! `plot` (the paper's figure layout as SVG). Each is a module of [`commands`], named as
//! the command; what they share: [`args`] (the command line), [`csv`] (reading records),
//! [`output`] (where results go), [`rows`] (the CSV sink of a run) and [`figure`]
//! (drawing).

pub mod args;
pub mod commands;
pub mod csv;
pub mod figure;
pub mod output;
pub mod rows;

pub use args::{Cli, Command};

/// `eprintln!` that never panics: a closed or full standard error loses the message, not
/// the run (the output and the exit code are what matter then).
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

use anyhow::{Context, Result};
use std::path::Path;
use tdfilter::EstimatorSpec;
use tdfilter::case::Validated;
use tdfilter::io::scenario::Scenario;

/// Run one command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => commands::simulate::run(&a),
        Command::Filter(a) => commands::filter::run(&a),
        Command::Extend(a) => commands::extend::run(&a),
        Command::Plot(a) => commands::plot::run(&a),
        Command::Compare(a) => commands::compare::run(&a),
        Command::Fit(a) => commands::fit::run(&a),
        Command::Forecast(a) => commands::forecast::run(&a),
    }
}

/// The largest scenario file read (a scenario is a few kilobytes; `/dev/zero` is not one).
pub const MAX_SCENARIO_BYTES: u64 = 16 << 20;

/// Read a text file of at most `cap` bytes (an error beyond, without reading further).
pub fn read_capped(path: &Path, cap: u64) -> Result<String> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        anyhow::bail!("larger than {} MiB", cap >> 20);
    }
    String::from_utf8(bytes).context("not UTF-8 text")
}

/// Read, parse and validate a scenario file; errors name the file.
pub fn load_scenario(path: &Path) -> Result<Validated> {
    load_scenario_source(path).map(|(_, _, v)| v)
}

/// [`load_scenario`], keeping the scenario as written too: its text (read once: a FIFO
/// reads once) and its parse.
pub fn load_scenario_source(path: &Path) -> Result<(String, Scenario, Validated)> {
    let text = read_capped(path, MAX_SCENARIO_BYTES)
        .with_context(|| format!("{}: cannot read the scenario", path.display()))?;
    let scenario = Scenario::from_toml(&text)
        .with_context(|| format!("{}: invalid scenario", path.display()))?;
    let v = scenario
        .validate()
        .with_context(|| format!("{}: invalid scenario", path.display()))?;
    Ok((text, scenario, v))
}

/// The estimator named on the command line (or else the scenario's), with its options;
/// the particle filter's seed derives from the record's seed. `--particles` or
/// `--stages` for an estimator that does not take it is an error.
pub fn estimator_spec(
    v: &Validated,
    est: &args::EstimatorArgs,
    seed: u64,
    steps: usize,
) -> Result<EstimatorSpec> {
    let estimator = est.estimator.unwrap_or(v.estimator);
    est.options
        .0
        .check_for(&[estimator])
        .map_err(|e| anyhow::anyhow!("--{e}"))?;
    Ok(EstimatorSpec::new(estimator, seed)
        .options(est.options.0)
        .horizon(steps)
        .max_memory(est.max_memory.unwrap_or(v.run.max_memory)))
}

/// Column names of the extended state: `x1..xn` then the parameters.
pub fn state_names(v: &Validated) -> Vec<String> {
    v.model.state_names()
}
