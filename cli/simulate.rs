//! `tdfilter simulate`: truth + observations + filter estimates, streamed as CSV.

use crate::args::SimulateArgs;
use crate::csv::{write_header, write_row};
use crate::output::Output;
use crate::plot::{Collector, draw};
use anyhow::{Context, Result, anyhow};
use tdfilter::diagnostics::covariance_diagnostics;
use tdfilter::dims::{RuntimeFilter, runtime_filter, runtime_simulator};
use tdfilter::scenario::Validated;

/// The estimate columns shared by `simulate` and `filter`: `m_<name>..`, `var_<name>..`.
pub fn estimate_header(names: &[String]) -> Vec<String> {
    let m = names.iter().map(|s| format!("m_{s}"));
    let var = names.iter().map(|s| format!("var_{s}"));
    m.chain(var).collect()
}

/// Append `m_k` and the diagonal of `P_k` to `row`.
pub fn push_estimates(row: &mut Vec<f64>, filter: &dyn RuntimeFilter) {
    let n = filter.dim();
    row.extend_from_slice(filter.m());
    row.extend((0..n).map(|i| filter.p()[i * n + i]));
}

/// The header of `simulate`'s CSV.
pub fn header(v: &Validated) -> Vec<String> {
    let names = v.model.state_names();
    let mut h = vec!["t".to_string()];
    h.extend(names.iter().cloned());
    h.extend((1..=v.model.obs_dim()).map(|i| format!("y{i}")));
    h.extend(estimate_header(&names));
    h
}

/// Run the command.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let v = crate::load_scenario(&args.scenario)?;
    let file = args.scenario.display();
    let truth = v
        .truth
        .as_ref()
        .ok_or_else(|| anyhow!("{file}: simulate needs a [truth] table"))?;
    let run = v.run;
    let seed = args.seed.unwrap_or(run.seed);
    let mut sim = runtime_simulator(&v.model, &truth.truth, run.t0, run.dt, seed)
        .with_context(|| format!("{file}"))?;
    let mut filter = runtime_filter(
        &v.model,
        &v.prior,
        run.t0,
        run.dt,
        crate::variant(&v, args.variant.as_deref())?,
    )
    .with_context(|| format!("{file}"))?;

    let mut out = Output::create(args.output.as_deref())?;
    let target = args
        .output
        .as_ref()
        .map_or("standard output".into(), |p| p.display().to_string());
    let mut names = header(&v);
    if args.diagnostics {
        names.extend(["ptd_bound_ratio".to_string(), "min_eig_p".to_string()]);
    }
    write_header(out.writer(), &names).with_context(|| format!("{target}: cannot write"))?;
    let (n, m) = (v.model.dim(), v.model.obs_dim());
    let (mut z, mut y) = (vec![0.0; n], vec![0.0; m]);
    let mut row = Vec::with_capacity(1 + 3 * n + m);
    let mut collector = args
        .plot
        .as_ref()
        .map(|_| Collector::new(v.model.state_names(), v.model.n, &run));
    let mut failure = None;
    for k in 0..=run.steps {
        let t = match sim.step(&mut z, &mut y) {
            Ok((_, t)) => t,
            Err(e) => {
                failure = Some(anyhow!(e).context("the simulation diverged"));
                break;
            }
        };
        row.clear();
        row.push(t);
        row.extend_from_slice(&z);
        row.extend_from_slice(&y);
        push_estimates(&mut row, filter.as_ref());
        if args.diagnostics {
            let d = covariance_diagnostics(n, filter.p(), filter.ptd(), filter.p_delayed());
            row.extend([d.ptd_bound_ratio, d.min_eig_p]);
        }
        write_row(out.writer(), &row).with_context(|| format!("{target}: cannot write"))?;
        if let Some(c) = collector.as_mut() {
            c.add(k, t, &z, filter.m(), &row[1 + n + m + n..1 + n + m + 2 * n]);
        }
        if k < run.steps
            && let Err(e) = filter.step(&y)
        {
            failure = Some(anyhow!(e).context(format!(
                "the filter diverged; rows up to t = {t} were written to {target}"
            )));
            break;
        }
    }
    out.finish()?;
    if let (Some(c), Some(path)) = (collector, args.plot.as_ref()) {
        draw(&c.finish(), path)?;
    }
    failure.map_or(Ok(()), Err)
}
