//! `tdfilter compare`: Monte Carlo comparison of estimators on the same records.
//!
//! Run `r` simulates an independent truth and observation record with the seed
//! `splitmix64(scenario seed + r)`; every chosen estimator filters that same record.
//! Runs execute in parallel (rayon) and are combined in run order, so the output is
//! the same for a given seed whatever the thread count — except the measured wall
//! times. NEES and the covariance diagnostics are evaluated at the 200 report times
//! (not every step), so that the measured time per run is the estimator's own.

use crate::args::CompareArgs;
use crate::output::{Output, Target, check_distinct};
use anyhow::{Context, Result, anyhow, bail};
use std::fmt::Write as _;
use std::io::Write as _;
use std::time::Instant;
use tdfilter::case::Validated;
use tdfilter::studies::compare::Study;

pub use tdfilter::studies::compare::{Summary, run_seed};

/// Run the command.
pub fn run(args: &CompareArgs) -> Result<()> {
    // Every output checked before any work; none may be the scenario or each other.
    let plan =
        |p: &Option<std::path::PathBuf>| p.as_deref().map(|p| Target::plan(Some(p))).transpose();
    let (csv, plot) = (plan(&args.output)?, plan(&args.plot)?);
    let outputs: Vec<(&str, &Target)> = [("-o", csv.as_ref()), ("--plot", plot.as_ref())]
        .into_iter()
        .filter_map(|(w, t)| t.map(|t| (w, t)))
        .collect();
    check_distinct(&[("scenario", &args.scenario)], &outputs)?;
    let v = crate::load_scenario(&args.scenario)?;
    let file = args.scenario.display().to_string();
    if v.truth.is_none() {
        bail!("{file}: compare needs a [truth] table");
    }
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    let choices = &args.filters;
    if choices.is_empty() {
        bail!("--filters: name at least one estimator");
    }
    let seed = args.seed.unwrap_or(v.run.seed);
    let options = args.options.0;
    options.check_for(choices).map_err(|e| anyhow!("--{e}"))?;
    let study = Study::new(&v, choices.clone(), options, seed)
        .and_then(|s| s.with_times(&args.times))
        .with_context(|| file.clone())?;
    let (at, times) = study.report_times(&args.times)?;
    let points = study.points().to_vec();
    let n = v.model.dim();

    let bar = indicatif::ProgressBar::new(args.runs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs ({eta} left)",
        )
        .map_err(|e| anyhow!("{e}"))?,
    );
    let wall = Instant::now();
    let partial = study.run(0..args.runs as u64, &|| bar.inc(1), None)?;
    bar.finish_and_clear();
    let total = wall.elapsed().as_secs_f64();

    let names = v.model.state_names();
    let summaries: Vec<Summary> = study.summaries(&partial);

    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(
            report(
                &file, &v, args, seed, &names, &summaries, &times, &at, total,
            )
            .as_bytes(),
        )
        .and_then(|()| stdout.flush())
        .context("standard output: cannot write")?;
    if let Some(csv) = &csv {
        let mut out = Output::open(csv)?;
        let (header, rows) = study.table(&summaries, &args.times)?;
        tdfilter::io::csv::write_summary(out.writer(), &header, &rows)?.flush()?;
        out.finish()?;
    }
    if let Some(plot) = &plot {
        let first_param = v.model.n.min(n - 1);
        let curves: Vec<(String, Vec<f64>)> = summaries
            .iter()
            .map(|s| {
                (
                    s.name.clone(),
                    s.rmse_t.iter().map(|r| r[first_param]).collect(),
                )
            })
            .collect();
        let t: Vec<f64> = points
            .iter()
            .map(|&k| v.run.t0 + k as f64 * v.run.dt)
            .collect();
        let what = &names[first_param];
        crate::figure::draw_curves(
            plot,
            &format!("RMSE of {what} over {} runs ({file})", args.runs),
            &format!("RMSE({what})"),
            &t,
            &curves,
        )?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn report(
    file: &str,
    v: &Validated,
    args: &CompareArgs,
    seed: u64,
    names: &[String],
    summaries: &[Summary],
    times: &[f64],
    at: &[usize],
    total: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{file}: {} runs x {} steps (dt = {}, d = {}), seed {seed}, {} particles for pf; wall {total:.2} s",
        args.runs,
        // the study refused a scenario without a horizon before any run
        v.run.steps.unwrap_or(0),
        v.run.dt,
        v.run.delays.state,
        args.options
            .0
            .get(tdfilter::estimators::EstimatorOption::Particles)
    );
    let truth = v
        .truth
        .as_ref()
        .map(|t| t.parameters.clone())
        .unwrap_or_default();
    for (p, val) in v.model.parameters.iter().zip(&truth) {
        let _ = writeln!(s, "  true {p} = {val}");
    }
    for sm in summaries {
        let _ = writeln!(
            s,
            "\n[{}] diverged {:.0}% | NEES final {:.3} (N = {}), mean {:.3}; final P not PD in {} runs | {:.4} s/run",
            sm.name,
            100.0 * sm.diverged,
            sm.nees_final,
            names.len(),
            sm.nees_mean,
            sm.not_pd_final,
            sm.seconds
        );
        let _ = writeln!(
            s,
            "  covariance: worst |Ptd_ij|/sqrt(P_ii P_jj(t-h)) median {:.3}, > 1 in {:.0}% of runs; min eigenvalue of P {:.4e}",
            sm.ptd_ratio_median,
            100.0 * sm.ptd_violated,
            sm.min_eig_p
        );
        let mut head = format!("  {:<10}", "component");
        for t in times {
            let _ = write!(head, " {:>12}", format!("rmse t={t}"));
        }
        let _ = write!(
            head,
            " {:>12} {:>12} {:>12}",
            "rmse all", "final mean", "final sd"
        );
        let _ = writeln!(s, "{head}");
        for (i, name) in names.iter().enumerate() {
            let mut line = format!("  {name:<10}");
            for &p in at {
                let _ = write!(line, " {:>12.5}", sm.rmse_t[p][i]);
            }
            let _ = write!(
                line,
                " {:>12.5} {:>12.5} {:>12.5}",
                sm.rmse_horizon[i], sm.final_mean[i], sm.final_sd[i]
            );
            let _ = writeln!(s, "{line}");
        }
    }
    s
}
