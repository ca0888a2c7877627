//! `tdfilter extend`: print what the Theorem 2 construction built.

use crate::args::ExtendArgs;
use anyhow::{Context, Result};
use nalgebra::DMatrix;
use serde_json::json;
use std::io::Write;
use tdfilter::ExtendedModel;

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// The extended model as JSON (0-based `a2` indices).
pub fn to_json(e: &ExtendedModel) -> serde_json::Value {
    json!({
        "state": e.state_names(),
        "n": e.n,
        "parameters": e.parameters,
        "delay": e.delay,
        "c0": e.c0.as_slice(),
        "a1": rows(&e.a1),
        "a1d": rows(&e.a1d),
        "a2": e.a2,
        "g": rows(&e.g),
        "a2_now": e.a2_now,
        "observation": { "a0": e.obs_a0.as_slice(), "a": rows(&e.obs_a), "b": rows(&e.obs_b) },
        "input": e.input.as_ref().map(|i| json!({
            "inputs": i.inputs,
            "bu": rows(&i.bu),
            "bu_delay": rows(&i.bu_delay),
            "du": rows(&i.du),
            "delay": i.delay,
        })),
    })
}

/// Run the command.
pub fn run(args: &ExtendArgs) -> Result<()> {
    let v = crate::load_scenario(&args.scenario)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&to_json(&v.model))?)
    } else {
        write!(out, "{}", v.model)
    }
    .and_then(|()| out.flush())
    .context("standard output: cannot write")
}
