//! The run layer: one loop that takes observations from a [`Source`] (a simulation or a
//! record), steps every estimator on them, and hands each row to a [`Sink`] (a CSV
//! writer, the Monte Carlo accumulator, the browser demo's arrays, …).
//!
//! Row `k` carries the time `t_k`, the sample `y_k` (and the true state `z_k` when the
//! source knows it) and every estimator's state at step `k`, i.e. after consuming
//! `y_0 .. y_{k-1}` (model.md §4). After the sink has seen row `k < K`, each estimator
//! consumes `y_k`. An estimator that fails is reported in the [`Outcome`] and shows as
//! `None` in later rows; the run stops early only when every estimator has failed (unless
//! the sink asks for [`Sink::to_the_end`]).
//!
//! ```
//! use tdfilter::estimators::{runtime_estimator, runtime_simulator};
//! use tdfilter::model::{LinearDelaySystem, ParameterModel, extend};
//! use tdfilter::nalgebra::{DMatrix, DVector};
//! use tdfilter::run::{Row, Simulation, Sink, run};
//! use tdfilter::{Estimator, EstimatorSpec, Grid, Prior, Truth};
//!
//! let ext = extend(&LinearDelaySystem::paper_example(0.5))?;
//! let grid = Grid::new(0.0, 0.001)?;
//! let z0 = DVector::from_vec(vec![1.0, 1.0, 0.1]);
//! let truth = Truth::new(z0.clone(), z0, ext.noise_rows(ParameterModel::Constant))?;
//! let mut source = Simulation::new(runtime_simulator(&ext, &truth, grid, 1, Some(2000))?, 3, 1);
//! let prior = Prior::gaussian(DVector::zeros(3), DMatrix::identity(3, 3))?;
//! let spec = EstimatorSpec::new(Estimator::GaussianClosure, 1);
//! let mut filters = [runtime_estimator(&ext, &prior, grid, spec)?];
//!
//! /// Keeps the last estimate of θ.
//! struct Last(f64);
//! impl Sink for Last {
//!     type Error = tdfilter::Error;
//!     fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
//!         if let Some(f) = row.estimate(0) {
//!             self.0 = f.m()[2];
//!         }
//!         Ok(())
//!     }
//! }
//! let mut last = Last(f64::NAN);
//! let outcome = run::<_, _, tdfilter::Error>(&mut source, &mut filters, 2000, &mut last)?;
//! assert_eq!(outcome.rows, 2001);
//! assert!(outcome.failures.iter().all(Option::is_none));
//! assert!(last.0.is_finite());
//! # Ok::<(), tdfilter::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::estimators::{RuntimeFilter, RuntimeSimulator};

/// Where the observations come from.
pub trait Source {
    /// What reading a sample can fail with.
    type Error;
    /// `(N, M)`: the length of the true state and of a sample.
    fn dims(&self) -> (usize, usize);
    /// Whether [`Source::sample`] writes the true state.
    fn has_truth(&self) -> bool;
    /// Sample `k`: write `y_k` (and `z_k` if known) and return `t_k`.
    fn sample(&mut self, k: usize, z: &mut [f64], y: &mut [f64]) -> Result<f64, Self::Error>;
}

/// Where the rows go.
pub trait Sink {
    /// What writing a row can fail with.
    type Error;
    /// Take row `k`.
    fn row(&mut self, row: &Row<'_>) -> Result<(), Self::Error>;

    /// Whether the run goes on to the last row after every estimator has failed (to
    /// show the whole truth, say). Default: `false`, the run stops there.
    fn to_the_end(&self) -> bool {
        false
    }
}

/// One row of a run: step `k` at time `t_k`.
pub struct Row<'a> {
    /// Step index `k`.
    pub k: usize,
    /// Time `t_k`.
    pub t: f64,
    /// The true state `z_k`, when the source knows it.
    pub truth: Option<&'a [f64]>,
    /// The sample `y_k` (for `[t_k, t_k + dt)`).
    pub y: &'a [f64],
    estimators: &'a [Box<dyn RuntimeFilter>],
    failed: &'a [Option<Failure>],
}

impl<'a> Row<'a> {
    /// Estimator `j` at step `k`, or `None` once it has failed.
    pub fn estimate(&self, j: usize) -> Option<&'a dyn RuntimeFilter> {
        match self.failed.get(j) {
            Some(None) => self.estimators.get(j).map(|b| b.as_ref()),
            _ => None,
        }
    }

    /// How many estimators the run has.
    pub fn estimators(&self) -> usize {
        self.estimators.len()
    }
}

/// Why an estimator stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The step whose sample it could not consume.
    pub k: usize,
    /// Its time.
    pub t: f64,
    /// The error (usually [`Error::Diverged`]).
    pub error: Error,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Rows handed to the sink.
    pub rows: usize,
    /// Per estimator: `None` if it ran to the end.
    pub failures: Vec<Option<Failure>>,
}

/// Run `estimators` over rows `k = 0..=steps` of `source`, handing every row to `sink`.
///
/// Allocates two buffers of length `N` and `M` per call, nothing per step (beyond
/// what the source, the sink and the estimators do).
pub fn run<So, Si, E>(
    source: &mut So,
    estimators: &mut [Box<dyn RuntimeFilter>],
    steps: usize,
    sink: &mut Si,
) -> Result<Outcome, E>
where
    So: Source + ?Sized,
    Si: Sink + ?Sized,
    E: From<So::Error> + From<Si::Error>,
{
    let (n, m) = source.dims();
    let truth = source.has_truth();
    let (mut z, mut y) = (vec![0.0; n], vec![0.0; m]);
    let mut failed: Vec<Option<Failure>> = vec![None; estimators.len()];
    let mut rows = 0;
    for k in 0..=steps {
        let t = source.sample(k, &mut z, &mut y)?;
        sink.row(&Row {
            k,
            t,
            truth: truth.then_some(z.as_slice()),
            y: &y,
            estimators,
            failed: &failed,
        })?;
        rows += 1;
        if k == steps {
            break;
        }
        for (f, fail) in estimators.iter_mut().zip(failed.iter_mut()) {
            if fail.is_none()
                && let Err(error) = f.step(&y)
            {
                *fail = Some(Failure { k, t, error });
            }
        }
        if !failed.is_empty() && failed.iter().all(Option::is_some) && !sink.to_the_end() {
            break;
        }
    }
    Ok(Outcome {
        rows,
        failures: failed,
    })
}

/// A simulated truth and record (model.md §4) as a [`Source`].
pub struct Simulation {
    sim: Box<dyn RuntimeSimulator>,
    dims: (usize, usize),
}

impl Simulation {
    /// Wrap a simulator of state dimension `n` and observation dimension `m`.
    pub fn new(sim: Box<dyn RuntimeSimulator>, n: usize, m: usize) -> Self {
        Self { sim, dims: (n, m) }
    }
}

impl Source for Simulation {
    type Error = Error;
    fn dims(&self) -> (usize, usize) {
        self.dims
    }
    fn has_truth(&self) -> bool {
        true
    }
    fn sample(&mut self, _: usize, z: &mut [f64], y: &mut [f64]) -> Result<f64> {
        self.sim.step(z, y).map(|(_, t)| t)
    }
}

/// A record held in memory: times, samples and (optionally) the truth, row by row.
/// It is both a [`Sink`] (recording a run) and a [`Source`] (replaying it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recorded {
    n: usize,
    m: usize,
    truth: bool,
    t: Vec<f64>,
    z: Vec<f64>,
    y: Vec<f64>,
}

impl Recorded {
    /// An empty record for samples of length `m` and (if `truth`) true states of length `n`.
    pub fn new(n: usize, m: usize, truth: bool) -> Self {
        Self {
            n,
            m,
            truth,
            ..Self::default()
        }
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether no row is held.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Forget the rows, keeping the storage.
    pub fn clear(&mut self) {
        self.t.clear();
        self.z.clear();
        self.y.clear();
    }

    /// The true state of row `k`, if recorded.
    pub fn truth(&self, k: usize) -> Option<&[f64]> {
        self.z.get(k * self.n..(k + 1) * self.n)
    }

    /// The sample of row `k`.
    pub fn sample_of(&self, k: usize) -> Option<&[f64]> {
        self.y.get(k * self.m..(k + 1) * self.m)
    }
}

impl Sink for Recorded {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        self.t.push(row.t);
        self.y.extend_from_slice(row.y);
        if self.truth {
            let z = row.truth.ok_or_else(|| Error::Invalid {
                what: "record".into(),
                message: "the source has no true state to record".into(),
            })?;
            self.z.extend_from_slice(z);
        }
        Ok(())
    }
}

impl Source for Recorded {
    type Error = Error;
    fn dims(&self) -> (usize, usize) {
        (self.n, self.m)
    }
    fn has_truth(&self) -> bool {
        self.truth
    }
    fn sample(&mut self, k: usize, z: &mut [f64], y: &mut [f64]) -> Result<f64> {
        let short = || Error::Invalid {
            what: "record".into(),
            message: format!("no row {k} (the record has {} rows)", self.t.len()),
        };
        let t = *self.t.get(k).ok_or_else(short)?;
        y.copy_from_slice(self.sample_of(k).ok_or_else(short)?);
        if self.truth {
            z.copy_from_slice(self.truth(k).ok_or_else(short)?);
        }
        Ok(t)
    }
}

/// The estimate columns of a run's table (the command-line tool's CSV, the Python
/// package's `Run`): `m_<name>..`, `var_<name>..` (the diagonal of `P`), `loglik`
/// (cumulative, model.md §9).
pub fn estimate_columns(names: &[String]) -> Vec<String> {
    let m = names.iter().map(|s| format!("m_{s}"));
    let var = names.iter().map(|s| format!("var_{s}"));
    m.chain(var).chain(["loglik".to_string()]).collect()
}

/// The columns of a simulated record with one estimator (`tdfilter simulate`'s CSV and the
/// page's "Download CSV"): `t`, the true `names..`, `y1..y<obs_dim>`, then
/// [`estimate_columns`].
pub fn simulate_columns(names: &[String], obs_dim: usize) -> Vec<String> {
    let mut h = vec!["t".to_string()];
    h.extend(names.iter().cloned());
    h.extend((1..=obs_dim).map(|i| format!("y{i}")));
    h.extend(estimate_columns(names));
    h
}

/// Append `row` in the order of [`simulate_columns`] with estimator `j` (state dimension
/// `n`): time, truth, sample, then [`push_estimate`].
pub fn push_simulated(row: &Row<'_>, j: usize, n: usize, out: &mut Vec<f64>) {
    out.push(row.t);
    out.extend_from_slice(row.truth.unwrap_or(&[]));
    out.extend_from_slice(row.y);
    push_estimate(row, j, n, out);
}

/// Append estimator `j`'s values at `row` in the order of [`estimate_columns`] for a state
/// of dimension `n` (NaN once it has failed).
pub fn push_estimate(row: &Row<'_>, j: usize, n: usize, out: &mut Vec<f64>) {
    match row.estimate(j) {
        Some(f) => {
            out.extend_from_slice(f.m());
            out.extend((0..n).map(|i| f.p()[i * n + i]));
            out.push(f.loglik());
        }
        None => out.extend(std::iter::repeat_n(f64::NAN, 2 * n + 1)),
    }
}

/// Which rows of `0..=last` to keep for a plot or a curve: every `stride`-th, the last,
/// and (optionally) every row from a time on (the paper's zoomed-in tail panel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thinning {
    stride: usize,
    last: usize,
    tail_from: f64,
}

impl Thinning {
    /// About `max_points` evenly spaced rows of `0..=last` (at least 2), the last included.
    pub fn new(last: usize, max_points: usize) -> Self {
        Self {
            stride: last.div_ceil(max_points.max(2)).max(1),
            last,
            tail_from: f64::INFINITY,
        }
    }

    /// Also keep every row at `t >= tail_from`.
    pub fn with_tail(self, tail_from: f64) -> Self {
        Self { tail_from, ..self }
    }

    /// Whether row `k` at time `t` is kept.
    #[inline]
    pub fn keep(&self, k: usize, t: f64) -> bool {
        k.is_multiple_of(self.stride) || k == self.last || t >= self.tail_from
    }

    /// The kept rows when no tail is set.
    pub fn points(&self) -> Vec<usize> {
        (0..=self.last)
            .filter(|&k| self.keep(k, f64::NEG_INFINITY))
            .collect()
    }
}
