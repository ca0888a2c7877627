//! `tdfilter filter`: the filter on measured observations.

use crate::args::FilterArgs;
use crate::csv::ObservationFile;
use crate::output::{Output, Target, check_distinct};
use crate::rows::EstimateRows;
use anyhow::{Context, Result};
use tdfilter::run::{TableLayout, run as run_rows};

/// Run the command.
///
/// The observation file is streamed once (its number of steps from its last line,
/// [`ObservationFile::open`]), every row's time and cells checked as they are read (on
/// a thread of its own, ahead of the filter), the output formatted on another
/// ([`EstimateRows`]); memory stays O(d N²) whatever its length.
pub fn run(args: &FilterArgs) -> Result<()> {
    let csv = Target::plan(args.output.as_deref())?;
    check_distinct(
        &[
            ("scenario", &args.scenario),
            ("observation file", &args.observations),
        ],
        &[("-o", &csv)],
    )?;
    let v = crate::load_scenario(&args.scenario)?;
    let obs = &args.observations;
    let (mut source, steps) = ObservationFile::open(obs, &v)?;
    let (t0, dt) = source.grid();

    let spec = crate::estimator_spec(&v, &args.est, v.run.seed, steps)?;
    let mut estimators = [v
        .estimator_on(spec, tdfilter::Grid::new(t0, dt)?)
        .with_context(|| format!("{}", args.scenario.display()))?];
    let out = Output::open(&csv)?;
    let target = csv.name();
    let layout = TableLayout::filtered(v.model.state_names());
    let mut sink = EstimateRows::new(out, target.clone(), layout, false)?
        .strict(args.est.strict)
        .progress(steps + 1);
    let result = run_rows::<_, _, anyhow::Error>(&mut source, &mut estimators, steps, &mut sink);
    // A bad cell is found in this pass: then the record is refused as a whole, and the
    // output is not kept (dropping it removes the temporary file). Rows already on
    // standard output cannot be taken back: the message says so.
    let result = match result {
        Err(e) if sink.write_failed() => return Err(e),
        Err(e) if csv == Target::Stdout => {
            return Err(match sink.written().and_then(|out| out.finish()) {
                Ok(()) => e.context(
                    "the record is refused; the rows before this one were already written to standard output",
                ),
                Err(w) => e.context(format!(
                    "the record is refused; writing the rows before this one to standard output failed ({w:#})"
                )),
            });
        }
        Err(e) => return Err(e.context("the record is refused; no output was written")),
        ok => ok,
    };
    source.report_missing();
    let (out, failure) = sink.conclude(result, spec.estimator)?;
    out.finish()?;
    failure.map_or(Ok(()), Err)
}
