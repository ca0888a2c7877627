//! `tdfilter forecast`: the state and the samples past the end of a record, with their
//! variances (model.md §11).

use crate::args::ForecastArgs;
use crate::csv::{ObservationFile, Writer};
use crate::output::{Output, Target, check_distinct};
use anyhow::{Context, Result, bail};
use tdfilter::studies::fit::{FittedConstant, Problem};
use tdfilter::studies::predictive::Prediction;

/// Run the command.
pub fn run(args: &ForecastArgs) -> Result<()> {
    let csv = Target::plan(args.output.as_deref())?;
    let plot = args
        .plot
        .as_deref()
        .map(|p| Target::plan(Some(p)))
        .transpose()?;
    let mut outputs = vec![("-o", &csv)];
    if let Some(p) = &plot {
        outputs.push(("--plot", p));
    }
    check_distinct(
        &[
            ("scenario", &args.scenario),
            ("observation file", &args.observations),
        ],
        &outputs,
    )?;
    let v = crate::load_scenario(&args.scenario)?;
    let (mut source, steps) = ObservationFile::open(&args.observations, &v)?;
    let dt = source.grid().1;
    let record = source.read_record()?;
    source.report_missing();
    let ahead = tdfilter::studies::predictive::horizon_steps(args.horizon, dt)?;
    if record.inputs() > 0 && ahead > 0 {
        crate::note!(
            "warning: the known input is held at its last row past the record ({}); a planned input over the horizon is taken by the library and Python (Record::with_planned_input, FitResult.forecast(steps, u=...))",
            args.observations.display()
        );
    }
    let (constants, values) = parse_set(&args.set)?;
    let spec = crate::estimator_spec(&v, &args.est, v.run.seed, steps.saturating_add(ahead))?;
    let problem = Problem::from_case(&v, record.clone(), spec, constants)
        .with_context(|| format!("{}", args.scenario.display()))?;
    let delay = args.delay.unwrap_or(v.model.delays.state);
    let mut out = Output::open(&csv)?;
    let name = csv.name();
    let cannot = || format!("{name}: cannot write");
    let columns =
        tdfilter::studies::predictive::forecast_columns(&problem.state_names()?, record.obs_dim());
    let mut last: Option<Prediction> = None;
    {
        let mut w = Writer::new(out.writer());
        w.header(&columns).with_context(cannot)?;
        if let Some(target) = &plot {
            // the figure needs every row: kept, within the memory limit
            let forecast = problem.forecast(delay, &values, ahead)?;
            let mut row = Vec::new();
            for p in &forecast.rows {
                row.clear();
                p.row_into(&mut row);
                w.row(&row).with_context(cannot)?;
            }
            let title = format!(
                "{}: forecast of {} past {}",
                spec.estimator,
                args.horizon,
                args.observations.display()
            );
            crate::figure::draw_forecast(target, &title, &record, &forecast)?;
            last = forecast.rows.last().cloned();
        } else {
            // streamed: memory flat in the horizon
            let mut row = Vec::new();
            let mut failed: Option<std::io::Error> = None;
            problem
                .forecast_each(delay, &values, ahead, |p| {
                    row.clear();
                    p.row_into(&mut row);
                    if let Err(e) = w.row(&row) {
                        failed = Some(e);
                        return Err(tdfilter::Error::Cancelled);
                    }
                    match &mut last {
                        Some(l) => l.clone_from(p),
                        None => last = Some(p.clone()),
                    }
                    Ok(())
                })
                .map_err(|e| match failed.take() {
                    // a write that failed stopped the run: its error, not the stop's
                    Some(io) => anyhow::Error::new(io).context(cannot()),
                    None => e.into(),
                })?;
        }
        w.flush().with_context(cannot)?;
    }
    out.finish()?;
    if let Some(last) = &last {
        let band: Vec<String> = last
            .mean_y
            .iter()
            .zip(&last.var_y)
            .map(|(m, v)| format!("{m:.4} ± {:.4}", 2.0 * v.max(0.0).sqrt()))
            .collect();
        crate::note!(
            "{}: forecast to t = {}: y = {} (±2σ)",
            spec.estimator,
            last.t,
            band.join(", ")
        );
    }
    Ok(())
}

/// `NAME=VALUE` pairs: the constants and their values.
fn parse_set(set: &[String]) -> Result<(Vec<FittedConstant>, Vec<f64>)> {
    let mut constants = Vec::new();
    let mut values = Vec::new();
    for item in set {
        let Some((name, value)) = item.split_once('=') else {
            bail!("--set {item}: expected NAME=VALUE");
        };
        let v: f64 = value
            .trim()
            .parse()
            .with_context(|| format!("--set {item}: the value is not a number"))?;
        if !v.is_finite() {
            bail!("--set {item}: the value is not finite");
        }
        constants.push(name.trim().parse()?);
        values.push(v);
    }
    Ok((constants, values))
}
