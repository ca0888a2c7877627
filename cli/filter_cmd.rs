//! `tdfilter filter`: the filter on measured observations.

use crate::args::FilterArgs;
use crate::csv::{Input, Reader};
use crate::output::{Output, Target, check_distinct};
use crate::rows::{EstimateRows, estimate_header};
use anyhow::{Context, Result, bail};
use tdfilter::run::{Source, run as run_rows};

/// Run the command.
///
/// The observation file is read twice, streaming: once to check the `t` column against
/// the grid (and find the number of steps), once to filter; memory stays O(d N²)
/// whatever its length.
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
    let (mut source, steps) = Record::open(obs, &v)?;
    let (t0, dt) = source.grid();

    // Pass 2: filter.
    let spec = crate::estimator_spec(&v, &args.est, v.run.seed, steps)?;
    let mut estimators = [v
        .estimator_on(spec, tdfilter::Grid::new(t0, dt)?)
        .with_context(|| format!("{}", args.scenario.display()))?];
    let mut out = Output::open(&csv)?;
    let target = csv.name();
    let mut header = vec!["t".to_string()];
    header.extend(estimate_header(&v.model.state_names()));
    let mut sink = EstimateRows::new(out.writer(), target.clone(), &header, v.model.dim(), false)?
        .strict(args.est.strict)
        .progress(steps + 1);
    let result = run_rows::<_, _, anyhow::Error>(&mut source, &mut estimators, steps, &mut sink);
    // A bad cell is found in this pass: then the record is refused as a whole, and the
    // output is not kept (dropping it removes the temporary file). Rows already on
    // standard output cannot be taken back: the message says so.
    let result = match result {
        Err(e) if sink.write_failed() => return Err(e),
        Err(e) if csv == Target::Stdout => {
            return Err(e.context(
                "the record is refused; the rows before this one were already written to standard output",
            ));
        }
        Err(e) => return Err(e.context("the record is refused; no output was written")),
        ok => ok,
    };
    source.report_missing();
    let failure = sink.conclude(result, spec.estimator)?;
    out.finish()?;
    failure.map_or(Ok(()), Err)
}

/// The grid of a record: `t0` (its first time) and the scenario's `dt`.
#[derive(Debug, Clone, Copy)]
struct OnGrid {
    grid: tdfilter::Grid,
}

impl OnGrid {
    /// The grid index of time `t` on line `line`, after the row at `previous`: an error
    /// unless `t` lies on the grid (within `1e-6 dt` plus four units in the last place of
    /// `t`, model.md §4) and after the previous row.
    fn step_of(&self, t: f64, previous: Option<usize>, path: &str, line: usize) -> Result<usize> {
        if let Some(p) = previous
            && t < self.grid.time(p)
            && self.grid.index_of(t) != Some(p)
        {
            bail!(
                "{path}: line {line}: t = {t} is before the previous row's time {}; rows must be in time order",
                tdfilter::error::Time(self.grid.time(p))
            );
        }
        let Some(k) = self.grid.index_of(t) else {
            bail!(
                "{path}: line {line}: t = {t} is not on the grid t0 + k dt (t0 = {}, the first row's time; dt = {}, the scenario's run.dt): {} steps",
                self.grid.t0(),
                self.grid.dt(),
                (t - self.grid.t0()) / self.grid.dt()
            );
        };
        match previous {
            Some(p) if k == p => bail!(
                "{path}: line {line}: t = {t} repeats the previous row's time (grid step {k})"
            ),
            Some(p) if k < p => bail!(
                "{path}: line {line}: t = {t} is before the previous row's time (grid step {k} after {p}); rows must be in time order"
            ),
            _ => Ok(k),
        }
    }
}

/// How much of a record was missing, for the summary line on stderr.
#[derive(Debug, Default)]
struct Missing {
    /// Grid times without a row.
    samples: usize,
    /// Missing cells in the rows present.
    cells: usize,
}

impl Missing {
    fn report(&self, name: &str, grid_times: usize, rows: usize) {
        if self.samples + self.cells > 0 {
            crate::note!(
                "tdfilter: {name}: {} of {grid_times} grid times have no row, {} cells of the {rows} rows are missing (treated as unobserved, docs/model.md §10)",
                self.samples,
                self.cells
            );
        }
    }
}

/// The most grid times a record may span: beyond it a gap or a stray time is far likelier
/// than a wanted run (at 0.1 µs a step, the fastest estimator would take minutes).
pub const MAX_GRID_TIMES: usize = 1_000_000_000;

/// The observation file's rows as a [`Source`]: `y` from its columns (NaN where a cell
/// is missing), every grid time a sample (all NaN where the file has no row), `t` from
/// the grid.
pub struct Record {
    reader: Reader<std::io::BufReader<std::fs::File>>,
    /// The file (or the copy of a stream), kept for as long as it is read.
    input: Input,
    cols: Vec<usize>,
    buf: Vec<f64>,
    grid: OnGrid,
    /// The grid step of the row in `buf`, read ahead.
    next: Option<usize>,
    last_k: Option<usize>,
    missing: Missing,
    /// The rows of the file.
    rows: usize,
    /// The grid step of the file's last row, `K`: the source gives one more sample,
    /// `y_{K+1}`, all missing, so that the run's final row is the state at `t_{K+1}`
    /// after consuming `y_K` (every sample used, model.md §4).
    last: usize,
}

impl Record {
    /// Check the time column of `obs` against the grid `t0 + k dt` (`t0` its first time,
    /// `dt` the scenario's) in a first pass, and open it for the second: the source and
    /// the number of steps `K + 1` that consume every sample (its last time is
    /// `t0 + K dt`; the run ends at `t_{K+1}`).
    pub fn open(
        obs: &std::path::Path,
        v: &tdfilter::io::scenario::Validated,
    ) -> Result<(Self, usize)> {
        let mut names = vec!["t".to_string()];
        names.extend((1..=v.model.obs_dim()).map(|i| format!("y{i}")));
        let dt = v.run.dt;
        let input = Input::open(obs)?;
        let mut r = input.reader()?;
        let cols = r.columns(&names)?;
        let mut buf = vec![0.0; names.len()];
        let mut grid: Option<OnGrid> = None;
        let (mut rows, mut last_k) = (0usize, 0usize);
        while r.next_row(&cols[..1], &mut buf[..1])? {
            let g = match grid {
                Some(g) => g,
                None => *grid.insert(OnGrid {
                    grid: tdfilter::Grid::new(buf[0], dt)?,
                }),
            };
            last_k = g.step_of(
                buf[0],
                rows.checked_sub(1).map(|_| last_k),
                r.path(),
                r.line(),
            )?;
            rows += 1;
        }
        let Some(grid) = grid else {
            bail!("{}: no observation rows", input.name())
        };
        let name = input.name();
        grid.grid
            .check_resolution(grid.grid.time(last_k))
            .with_context(|| format!("{name}: its times cannot be told apart at run.dt"))?;
        if last_k >= MAX_GRID_TIMES {
            bail!(
                "{name}: its {rows} rows span {} grid times of dt = {dt} (to t = {}), more than {MAX_GRID_TIMES}: a gap or a stray time? (split the record, or take a larger dt)",
                last_k as u128 + 1,
                tdfilter::error::Time(grid.grid.time(last_k))
            );
        }
        let reader = input.reader()?;
        let cols = reader.columns(&names)?;
        Ok((
            Self {
                reader,
                input,
                cols,
                buf,
                grid,
                next: None,
                last_k: None,
                missing: Missing::default(),
                rows,
                last: last_k,
            },
            last_k + 1,
        ))
    }

    /// The grid's `t0` and `dt`.
    pub fn grid(&self) -> (f64, f64) {
        (self.grid.grid.t0(), self.grid.grid.dt())
    }

    /// Print the one-line count of missing samples and cells (if any) to stderr.
    pub fn report_missing(&self) {
        self.missing
            .report(self.input.name(), self.last + 1, self.rows);
    }

    /// Every sample of the file's grid, `y_0 .. y_K` (NaN where missing), row by row.
    pub fn read_all(&mut self) -> Result<Vec<f64>> {
        let m = self.cols.len() - 1;
        let mut y = vec![0.0; (self.last + 1) * m];
        for k in 0..=self.last {
            self.sample(k, &mut [], &mut y[k * m..(k + 1) * m])?;
        }
        Ok(y)
    }
}

impl Source for Record {
    type Error = anyhow::Error;
    fn dims(&self) -> (usize, usize) {
        (0, self.cols.len() - 1)
    }
    fn has_truth(&self) -> bool {
        false
    }
    fn sample(&mut self, k: usize, _: &mut [f64], y: &mut [f64]) -> Result<f64> {
        if k > self.last {
            // past the last row: the state after every sample, with nothing observed
            y.fill(f64::NAN);
            return Ok(self.grid.grid.time(k));
        }
        if self.next.is_none_or(|n| n < k) {
            if !self
                .reader
                .next_row_with_missing(&self.cols, &mut self.buf, 1)?
            {
                bail!(
                    "{}: the file ended before grid step {k} while it was read",
                    self.reader.path()
                );
            }
            let line = self.reader.line();
            let path = self.reader.path().to_owned();
            let step = self.grid.step_of(self.buf[0], self.last_k, &path, line)?;
            self.last_k = Some(step);
            self.next = Some(step);
            self.missing.cells += self.buf[1..].iter().filter(|v| v.is_nan()).count();
        }
        if self.next == Some(k) {
            y.copy_from_slice(&self.buf[1..]);
        } else {
            y.fill(f64::NAN);
            self.missing.samples += 1;
        }
        Ok(self.grid.grid.time(k))
    }
}
