//! `tdfilter filter`: the filter on measured observations.

use crate::args::FilterArgs;
use crate::csv::{Reader, write_header};
use crate::output::{Output, Target, check_distinct};
use crate::rows::{EstimateRows, estimate_header};
use anyhow::{Context, Result, bail};
use tdfilter::filter::ulp;
use tdfilter::model::delay_steps;
use tdfilter::run::{Source, run as run_rows};

/// Relative tolerance on the uniform spacing of the `t` column.
const SPACING_TOLERANCE: f64 = 1e-9;

/// Run the command.
///
/// The observation file is read twice, streaming: once to check the `t` column (and
/// find `dt`), once to filter; memory stays O(d N²) whatever its length.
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
    let ys: Vec<String> = (1..=v.model.obs_dim()).map(|i| format!("y{i}")).collect();
    let mut names = vec!["t".to_string()];
    names.extend(ys.iter().cloned());

    // Pass 1: the time column.
    let mut r = Reader::open(obs)?;
    let cols = r.columns(&names)?;
    let mut buf = vec![0.0; names.len()];
    let mut times = (None, None, 0usize); // first, previous, count
    let mut spacing: Option<f64> = None;
    while r.next_row(&cols, &mut buf)? {
        let t = buf[0];
        if let Some(prev) = times.1 {
            let step = t - prev;
            if step <= 0.0 {
                bail!(
                    "{}: line {}: t = {t} does not increase (previous t = {prev})",
                    r.path(),
                    r.line()
                );
            }
            match spacing {
                None => spacing = Some(step),
                // Relative to the step, plus the rounding of the times themselves (epoch
                // timestamps such as 1.7e9 carry about 2e-7 of it).
                Some(h) if (step - h).abs() > 1e-6 * h + 4.0 * ulp(t) => {
                    bail!(
                        "{}: line {}: t is not uniformly spaced (step {step}, expected {h})",
                        r.path(),
                        r.line()
                    )
                }
                _ => {}
            }
        }
        times = (times.0.or(Some(t)), Some(t), times.2 + 1);
    }
    let (Some(t0), Some(t_last), rows) = times else {
        bail!("{}: no observation rows", obs.display())
    };
    if rows < 2 {
        bail!("{}: need at least two rows to find dt", obs.display());
    }
    let mut dt = (t_last - t0) / (rows - 1) as f64;
    // Re-check uniformity against the overall spacing (the running check is loose).
    if let Some(h) = spacing
        && (h - dt).abs() > 1e-6 * dt + 4.0 * ulp(t_last)
    {
        bail!("{}: t is not uniformly spaced", obs.display());
    }
    if ((dt - v.run.dt) / v.run.dt).abs() <= SPACING_TOLERANCE {
        dt = v.run.dt; // the exact value the scenario states (CSV times carry rounding)
    }
    delay_steps(v.model.delay, dt).with_context(|| {
        format!(
            "{}: the spacing of t (dt = {dt}) does not divide the delay h = {}",
            obs.display(),
            v.model.delay
        )
    })?;

    // Pass 2: filter.
    let spec = crate::estimator_spec(
        &v,
        args.est.estimator,
        args.est.particles,
        v.run.seed,
        rows - 1,
        args.est.max_memory,
    );
    let mut estimators = [v
        .estimator_on(spec, tdfilter::filter::Grid::new(t0, dt)?)
        .with_context(|| format!("{}", args.scenario.display()))?];
    let mut out = Output::open(&csv)?;
    let target = csv.name();
    let mut header = vec!["t".to_string()];
    header.extend(estimate_header(&v.model.state_names()));
    write_header(out.writer(), &header).with_context(|| format!("{target}: cannot write"))?;
    let reader = Reader::open(obs)?;
    let cols = reader.columns(&names)?;
    let mut source = Record {
        reader,
        cols,
        buf,
        t0,
        dt,
        m: v.model.obs_dim(),
    };
    let mut sink = EstimateRows::new(out.writer(), target.clone(), v.model.dim(), false)
        .strict(args.est.strict)
        .progress(rows);
    let result = run_rows::<_, _, anyhow::Error>(&mut source, &mut estimators, rows - 1, &mut sink);
    let failure = sink.conclude(result, spec.estimator);
    out.finish()?;
    failure.map_or(Ok(()), Err)
}

/// The observation file's rows as a [`Source`]: `y` from its columns, `t` from the grid.
struct Record {
    reader: Reader<std::io::BufReader<std::fs::File>>,
    cols: Vec<usize>,
    buf: Vec<f64>,
    t0: f64,
    dt: f64,
    m: usize,
}

impl Source for Record {
    type Error = anyhow::Error;
    fn dims(&self) -> (usize, usize) {
        (0, self.m)
    }
    fn has_truth(&self) -> bool {
        false
    }
    fn sample(&mut self, k: usize, _: &mut [f64], y: &mut [f64]) -> Result<f64> {
        if !self.reader.next_row(&self.cols, &mut self.buf)? {
            bail!(
                "{}: the file ended at row {k} while it was read",
                self.reader.path()
            );
        }
        y.copy_from_slice(&self.buf[1..]);
        Ok(self.t0 + k as f64 * self.dt)
    }
}
