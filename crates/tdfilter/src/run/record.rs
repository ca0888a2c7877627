//! The record: samples on a grid `t0 + k dt`, with the true state when it was simulated.

use super::{Row, Sink, Source};
use crate::error::{Error, Result};
use crate::model::Grid;

/// A record on the grid `t0 + k dt`: `R` samples of length `m`, row by row, NaN where a
/// component is missing (model.md §10), and, for a simulated record, the true state
/// `z_k` of each row. The estimators consume every sample, `y_0 .. y_{R-1}` (the last
/// covers `[t_{R-1}, t_R)`), so a likelihood counts `R` samples.
///
/// It is the run layer's [`Source`] (as `&Record`: sample `k` at `t_k`, and past the last
/// one nothing observed, so that a run's final row at `t_R` is the state after every
/// sample, model.md §4) and, built by [`Record::recording`], a [`Sink`] that keeps a run's
/// samples (and truth) to replay them.
///
/// ```
/// use tdfilter::run::Record;
/// let record = Record::on_grid(&[0.0, 0.1, 0.3], &[1.0, 2.0, 4.0], 1, 0.1)?;
/// assert_eq!(record.steps(), 4); // t = 0.2 has no row: nothing observed then
/// assert!(record.sample(2).unwrap()[0].is_nan());
/// assert!(Record::on_grid(&[0.0, 0.15], &[1.0, 2.0], 1, 0.1).is_err()); // off the grid
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    grid: Grid,
    m: usize,
    y: Vec<f64>,
    /// The true state's length, `0` when the record has none.
    n: usize,
    z: Vec<f64>,
    /// The number of inputs `L`, `0` when the record has none (model.md §12).
    l: usize,
    /// The known input `u_k` of every row, `L` each.
    u: Vec<f64>,
}

impl Record {
    /// Check the grid and the samples (finite or NaN, at least one row of `m`).
    pub fn new(t0: f64, dt: f64, m: usize, y: Vec<f64>) -> Result<Self> {
        let grid = Grid::new(t0, dt)?;
        if m == 0 || !y.len().is_multiple_of(m) || y.is_empty() {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "{} values are not at least one sample of length {m}",
                    y.len()
                ),
            });
        }
        if let Some(i) = y.iter().position(|v| v.is_infinite()) {
            return Err(Error::NonFinite {
                what: "record".into(),
                index: format!("[{}][{}]", i / m, i % m),
                value: y[i],
            });
        }
        Ok(Self {
            grid,
            m,
            y,
            n: 0,
            z: Vec::new(),
            l: 0,
            u: Vec::new(),
        })
    }

    /// A record from times `t` and samples `y` (`t.len()` rows of `m`, row by row, NaN =
    /// missing) on the grid `t[0] + k dt`: every time must lie on it and increase
    /// ([`RecordGrid`], the rule a CSV record is read by); grid times without a row become
    /// samples with nothing observed.
    pub fn on_grid(t: &[f64], y: &[f64], m: usize, dt: f64) -> Result<Self> {
        if t.is_empty() || y.len() != t.len() * m {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "{} times and {} values: need one row of {m} values per time",
                    t.len(),
                    y.len()
                ),
            });
        }
        let grid = RecordGrid {
            grid: Grid::new(t[0], dt)?,
        };
        let mut steps: Vec<usize> = Vec::with_capacity(t.len());
        for (row, &ti) in t.iter().enumerate() {
            steps.push(grid.step_of(
                ti,
                steps.last().copied(),
                "record",
                format_args!("row {row}"),
            )?);
        }
        let last = steps.last().copied().unwrap_or(0);
        let rows = last
            .checked_add(1)
            .and_then(|r| r.checked_mul(m))
            .filter(|&len| len as u64 <= 1 << 32)
            .ok_or_else(|| Error::Invalid {
                what: "record".into(),
                message: format!("{last} grid steps are too many"),
            })?;
        let mut all = vec![f64::NAN; rows];
        for (row, &k) in steps.iter().enumerate() {
            all[k * m..(k + 1) * m].copy_from_slice(&y[row * m..(row + 1) * m]);
        }
        Self::new(t[0], dt, m, all)
    }

    /// An empty record on `grid` for samples of length `m` and, if `truth`, true states
    /// of length `n`: a [`Sink`] that keeps every row of a run (from `t0` on).
    pub fn recording(grid: Grid, n: usize, m: usize, truth: bool) -> Self {
        Self {
            grid,
            m,
            y: Vec::new(),
            n: if truth { n } else { 0 },
            z: Vec::new(),
            l: 0,
            u: Vec::new(),
        }
    }

    /// The record a [`Self::recording`] sink has taken, on the grid `t0 + k dt`.
    pub(crate) fn finish(self, t0: f64, dt: f64) -> Result<Self> {
        let record = Self::new(t0, dt, self.m, self.y)?;
        match self.l {
            0 => Ok(record),
            l => record.with_input(l, self.u),
        }
    }

    /// The same record with the known input `u` (`L` values a row for every row, finite:
    /// a known input cannot be missing; model.md §12).
    pub fn with_input(self, l: usize, u: Vec<f64>) -> Result<Self> {
        let rows = self.steps();
        if l == 0 || u.len() != rows * l {
            return Err(Error::Invalid {
                what: "record input".into(),
                message: format!("{} values are not {rows} rows of {l} inputs", u.len()),
            });
        }
        self.with_planned_input(l, u)
    }

    /// The same record with the known input `u` over its rows and any number of rows past
    /// its last: a planned input (a set-point schedule) that a forecast reads past the
    /// record, holding its last row beyond it (model.md §11). `L` values a row, finite,
    /// at least the record's rows.
    pub fn with_planned_input(self, l: usize, u: Vec<f64>) -> Result<Self> {
        let rows = self.steps();
        if l == 0 || !u.len().is_multiple_of(l) || u.len() < rows * l {
            return Err(Error::Invalid {
                what: "record input".into(),
                message: format!(
                    "{} values are not at least {rows} rows of {l} inputs",
                    u.len()
                ),
            });
        }
        if let Some(i) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "record input (a known input cannot be missing)".into(),
                index: format!("[{}][{}]", i / l, i % l),
                value: u[i],
            });
        }
        Ok(Self { l, u, ..self })
    }

    /// The input of row `k`, if the record has an input.
    pub fn input(&self, k: usize) -> Option<&[f64]> {
        (self.l > 0)
            .then(|| self.u.get(k * self.l..(k + 1) * self.l))
            .flatten()
    }

    /// The rows of the input: the record's, and those planned past it
    /// ([`Record::with_planned_input`]); 0 without an input.
    pub fn input_rows(&self) -> usize {
        self.u.len().checked_div(self.l).unwrap_or(0)
    }

    /// The number of inputs `L` (0 without an input).
    pub fn inputs(&self) -> usize {
        self.l
    }

    /// The number of samples `R`: the estimators take `R` steps, to `t_R = t0 + R dt`.
    pub fn steps(&self) -> usize {
        self.y.len() / self.m.max(1)
    }

    /// Sample `k`, or `None` past the last.
    pub fn sample(&self, k: usize) -> Option<&[f64]> {
        self.y.get(k * self.m..(k + 1) * self.m)
    }

    /// The samples `y_0 .. y_{R-1}` in order.
    pub fn samples(&self) -> impl Iterator<Item = &[f64]> {
        self.y.chunks_exact(self.m.max(1))
    }

    /// The true state of row `k`, if the record has it.
    pub fn truth(&self, k: usize) -> Option<&[f64]> {
        (self.n > 0)
            .then(|| self.z.get(k * self.n..(k + 1) * self.n))
            .flatten()
    }

    /// The length `M` of a sample.
    pub fn obs_dim(&self) -> usize {
        self.m
    }

    /// The grid `t0 + k dt`.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// `dt`.
    pub fn dt(&self) -> f64 {
        self.grid.dt()
    }

    /// `t0`.
    pub fn t0(&self) -> f64 {
        self.grid.t0()
    }
}

impl Source for &Record {
    type Error = Error;
    fn dims(&self) -> (usize, usize) {
        (self.n, self.m)
    }
    fn has_truth(&self) -> bool {
        self.n > 0
    }
    fn sample(&mut self, k: usize, z: &mut [f64], y: &mut [f64]) -> Result<f64> {
        match Record::sample(self, k) {
            Some(sample) => y.copy_from_slice(sample),
            None => y.fill(f64::NAN),
        }
        if self.n > 0 {
            let truth = self.truth(k).ok_or_else(|| Error::Invalid {
                what: "record".into(),
                message: format!(
                    "no true state for row {k} (the record has {} rows)",
                    self.steps()
                ),
            })?;
            z.copy_from_slice(truth);
        }
        Ok(self.grid.time(k))
    }
    fn input(&self, k: usize) -> Option<&[f64]> {
        // past the last row the input is held (the final row takes no step)
        Record::input(self, k.min(self.steps().saturating_sub(1)))
    }
}

impl Sink for Record {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        self.y.extend_from_slice(row.y);
        if let Some(u) = row.u {
            self.l = u.len();
            self.u.extend_from_slice(u);
        }
        if self.n > 0 {
            let z = row.truth.ok_or_else(|| Error::Invalid {
                what: "record".into(),
                message: "the source has no true state to record".into(),
            })?;
            self.z.extend_from_slice(z);
        }
        Ok(())
    }
}

/// The grid of a record read row by row: `t0` (its first time) and the scenario's `dt`;
/// each row's time is checked against it and against the row before (model.md §4).
#[derive(Debug, Clone, Copy)]
pub struct RecordGrid {
    /// The grid.
    pub grid: Grid,
}

impl RecordGrid {
    /// The grid index of time `t` at `at` (`line 4` of a file, `row 3` of arrays; formatted
    /// only for an error) of the input `path`, after the row at grid step `previous`: an error
    /// unless `t` lies on the grid (within `1e-6 dt` plus four units in the last place of
    /// `t`, model.md §4) and after the previous row.
    pub fn step_of(
        &self,
        t: f64,
        previous: Option<usize>,
        path: &str,
        at: std::fmt::Arguments<'_>,
    ) -> Result<usize> {
        if let Some(p) = previous
            && t < self.grid.time(p)
            && self.grid.index_of(t) != Some(p)
        {
            return Err(Error::record(
                path,
                format!(
                    "{at}: t = {t} is before the previous row's time {}; rows must be in time order",
                    crate::error::Time(self.grid.time(p))
                ),
            ));
        }
        let Some(k) = self.grid.index_of(t) else {
            return Err(Error::record(
                path,
                format!(
                    "{at}: t = {t} is not on the grid t0 + k dt (t0 = {}, the first row's time; dt = {}, the scenario's run.dt): {} steps",
                    self.grid.t0(),
                    self.grid.dt(),
                    (t - self.grid.t0()) / self.grid.dt()
                ),
            ));
        };
        match previous {
            Some(p) if k == p => Err(Error::record(
                path,
                format!("{at}: t = {t} repeats the previous row's time (grid step {k})"),
            )),
            Some(p) if k < p => Err(Error::record(
                path,
                format!(
                    "{at}: t = {t} is before the previous row's time (grid step {k} after {p}); rows must be in time order"
                ),
            )),
            _ => Ok(k),
        }
    }
}
