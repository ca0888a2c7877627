//! `tdfilter extend`: print what the Theorem 2 construction built.

use crate::args::ExtendArgs;
use anyhow::{Context, Result};
use nalgebra::DMatrix;
use serde_json::json;
use std::fmt::{self, Write as _};
use std::io::Write;
use tdfilter::ExtendedModel;
use tdfilter::error::Num;

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// The extended model as JSON (0-based `a2` indices), with `delayed` (each further state
/// delay's `delay`, `a1d`, `a2`) where the model has several delays.
pub fn to_json(e: &ExtendedModel) -> serde_json::Value {
    let mut v = json!({
        "state": e.state_names(),
        "n": e.n,
        "parameters": e.parameters,
        "delay": e.delays.state,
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
            "delay": e.delays.input,
        })),
    });
    if !e.extra_delays.is_empty() {
        v["delayed"] = e
            .extra_delays
            .iter()
            .map(|t| json!({"delay": t.delay, "a1d": rows(&t.a1d), "a2": t.a2.terms()}))
            .collect();
    }
    v
}

/// Run the command.
pub fn run(args: &ExtendArgs) -> Result<()> {
    let v = crate::load_scenario(&args.scenario)?;
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&to_json(&v.model))?)
    } else {
        let mut text = String::new();
        write_printout(&mut text, &v.model)?;
        write!(out, "{text}")
    }
    .and_then(|()| out.flush())
    .context("standard output: cannot write")
}

fn write_matrix(f: &mut String, name: &str, m: &DMatrix<f64>) -> fmt::Result {
    writeln!(f, "{name} =")?;
    for i in 0..m.nrows() {
        let row: Vec<String> = m.row(i).iter().map(|v| format!("{v:>8}")).collect();
        writeln!(f, "  [{} ]", row.join(","))?;
    }
    Ok(())
}

/// The construction as text (`tdfilter extend`): the extended state, the delay, every
/// coefficient of Theorem 1's system (model.md §3), the observation and the input.
fn write_printout(f: &mut String, e: &ExtendedModel) -> fmt::Result {
    {
        let names = e.state_names();
        writeln!(
            f,
            "extended state z = [{}]  (n = {}, p = {}: N = {}, M = {})",
            names.join(", "),
            e.n,
            e.parameters.len(),
            e.dim(),
            e.obs_dim()
        )?;
        writeln!(
            f,
            "parameter order: {}",
            if e.parameters.is_empty() {
                "(none)".into()
            } else {
                e.parameters.join(", ")
            }
        )?;
        writeln!(f, "delay h = {}", Num(e.delays.state))?;
        let c0: Vec<String> = e.c0.iter().map(|v| v.to_string()).collect();
        writeln!(f, "c0 = [{}]", c0.join(", "))?;
        write_matrix(f, "a1", &e.a1)?;
        write_matrix(f, "a1d", &e.a1d)?;
        writeln!(
            f,
            "a2 non-zero terms (1-based [i][j][k]; row i of the drift gets c · z_j(t) · z_k(t-h)):"
        )?;
        if e.a2.is_empty() {
            writeln!(f, "  (none)")?;
        }
        let terms = e.a2.iter().map(|t| (t, "a2", "(t-h))"));
        let now = e
            .a2_now
            .iter()
            .map(|t| (t, "a2_now", "(t), not a term of Theorem 1)"));
        for (t, name, reads) in terms.chain(now) {
            writeln!(
                f,
                "  {name}[{}][{}][{}] = {}    ({} += {} · {}{reads}",
                t.i + 1,
                t.j + 1,
                t.k + 1,
                t.c,
                names[t.i],
                names[t.j],
                names[t.k]
            )?;
        }
        for (i, t) in e.extra_delays.iter().enumerate() {
            writeln!(
                f,
                "further delay h{} = {} (model.delayed[{i}]):",
                i + 2,
                Num(t.delay)
            )?;
            write_matrix(f, &format!("a1d{}", i + 2), &t.a1d)?;
            for a in t.a2.terms() {
                writeln!(
                    f,
                    "  a2_{}[{}][{}][{}] = {}    ({} += {} · {}(t-h{}))",
                    i + 2,
                    a.i + 1,
                    a.j + 1,
                    a.k + 1,
                    a.c,
                    names[a.i],
                    names[a.j],
                    names[a.k],
                    i + 2
                )?;
            }
        }
        write_matrix(f, "G", &e.g)?;
        let a0: Vec<String> = e.obs_a0.iter().map(|v| v.to_string()).collect();
        writeln!(f, "observation A0 = [{}]", a0.join(", "))?;
        write_matrix(f, "observation matrix [A, 0]", &e.obs_a)?;
        write_matrix(f, "observation B", &e.obs_b)?;
        if let Some(i) = &e.input {
            writeln!(
                f,
                "known input u (L = {}), dead time τ = {}:",
                i.inputs,
                Num(e.delays.input)
            )?;
            write_matrix(f, "bu (of u(t))", &i.bu)?;
            write_matrix(f, "bu_delay (of u(t - τ))", &i.bu_delay)?;
            write_matrix(f, "observation du", &i.du)?;
        }
        Ok(())
    }
}
