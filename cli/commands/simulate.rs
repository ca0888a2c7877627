//! `tdfilter simulate`: truth + observations + estimates, streamed as CSV.

use crate::args::SimulateArgs;
use crate::figure::{Collector, draw};
use crate::output::{Output, Target, check_distinct};
use crate::rows::EstimateRows;
use anyhow::{Context, Result};
use tdfilter::case::Validated;
use tdfilter::run::{TableLayout, run as run_rows};

/// The layout of `simulate`'s CSV.
pub fn layout(v: &Validated) -> TableLayout {
    TableLayout::simulation_of(&v.model)
}

/// Run the command.
pub fn run(args: &SimulateArgs) -> Result<()> {
    // Every output checked before any work; none may be the scenario or each other.
    let (csv, plot) = (
        Target::plan(args.output.as_deref())?,
        args.plot
            .as_deref()
            .map(|p| Target::plan(Some(p)))
            .transpose()?,
    );
    let mut outputs = vec![("-o", &csv)];
    outputs.extend(plot.iter().map(|p| ("--plot", p)));
    check_distinct(&[("scenario", &args.scenario)], &outputs)?;
    let mut v = crate::load_scenario(&args.scenario)?;
    // --max-memory bounds the simulator's history as well as the estimator
    if let Some(bytes) = args.est.max_memory {
        v.run.max_memory = bytes;
    }
    let file = args.scenario.display();
    let seed = args.seed.unwrap_or(v.run.seed);
    let steps = v.run.horizon_steps().with_context(|| format!("{file}"))?;
    let spec = crate::estimator_spec(&v, &args.est, seed, steps)?;
    let mut estimators = [v.estimator(spec).with_context(|| format!("{file}"))?];
    let mut source = v.simulation(seed).with_context(|| format!("{file}"))?;

    let out = Output::open(&csv)?;
    let target = csv.name();
    let mut collector = args
        .plot
        .as_ref()
        .map(|_| Collector::new(v.model.state_names(), v.model.n, &v.run, steps));
    let mut sink = EstimateRows::new(out, target.clone(), layout(&v), args.diagnostics)?
        .strict(args.est.strict)
        .progress(steps + 1)
        .collect(collector.as_mut());
    let result = run_rows::<_, _, anyhow::Error>(&mut source, &mut estimators, steps, &mut sink);
    // A run or write error drops `out` (its temporary file goes, the old file stays).
    let (out, failure) = sink.conclude(result, spec.estimator)?;
    out.finish()?;
    if let (Some(c), Some(plot)) = (collector, plot.as_ref()) {
        draw(&c.finish(), plot)?;
    }
    failure.map_or(Ok(()), Err)
}
