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

mod record;
mod rows;
mod thinning;

pub use record::{Record, RecordGrid};
pub use rows::{Column, ReadLayout, TableLayout};
pub use thinning::{Thinning, Track, Tracks};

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
    /// The known input `u_k` of row `k` (model.md §12), after [`Source::sample`]`(k)`;
    /// `None` for a source without an input (the default).
    fn input(&self, k: usize) -> Option<&[f64]> {
        let _ = k;
        None
    }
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
    /// The known input `u_k` (model.md §12), when the source has one.
    pub u: Option<&'a [f64]>,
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
        let u = source.input(k);
        sink.row(&Row {
            k,
            t,
            truth: truth.then_some(z.as_slice()),
            y: &y,
            u,
            estimators,
            failed: &failed,
        })?;
        rows += 1;
        if k == steps {
            break;
        }
        for (f, fail) in estimators.iter_mut().zip(failed.iter_mut()) {
            if fail.is_none()
                && let Err(error) = u
                    .map_or(Ok(()), |u| f.set_input(u))
                    .and_then(|()| f.step(&y))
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

/// A sink that keeps nothing and stops the run with [`Error::Cancelled`] at the first row
/// after its flag is set (an interrupt, a caller giving up): the one cancellation check of
/// a run (`fit`'s likelihood evaluations, Python's tables).
#[derive(Debug, Clone, Copy, Default)]
pub struct Cancellable<'a> {
    flag: Option<&'a std::sync::atomic::AtomicBool>,
}

impl<'a> Cancellable<'a> {
    /// Watching `flag`, if there is one.
    pub fn new(flag: Option<&'a std::sync::atomic::AtomicBool>) -> Self {
        Self { flag }
    }

    /// [`Error::Cancelled`] once the flag is set.
    #[inline]
    pub fn check(&self) -> Result<()> {
        match self.flag {
            // every row: a relaxed load against a step of at least O(N M) work
            Some(f) if f.load(std::sync::atomic::Ordering::Relaxed) => Err(Error::Cancelled),
            _ => Ok(()),
        }
    }
}

impl Sink for Cancellable<'_> {
    type Error = Error;
    #[inline]
    fn row(&mut self, _: &Row<'_>) -> Result<()> {
        self.check()
    }
}

/// A simulated truth and record (model.md §4) as a [`Source`], driven by a known input
/// when the model has one (model.md §12).
pub struct Simulation {
    sim: Box<dyn RuntimeSimulator>,
    dims: (usize, usize),
    /// The input `u_0, u_1, ..` (`inputs` each, row by row), if any.
    input: Option<(usize, Vec<f64>)>,
}

impl Simulation {
    /// Wrap a simulator of state dimension `n` and observation dimension `m`.
    pub fn new(sim: Box<dyn RuntimeSimulator>, n: usize, m: usize) -> Self {
        Self {
            sim,
            dims: (n, m),
            input: None,
        }
    }

    /// The same driven by the input `u` (`inputs` values a row, at least one row per step
    /// run; the last row is held past its end).
    pub fn with_input(self, inputs: usize, u: Vec<f64>) -> Result<Self> {
        if inputs == 0 || u.is_empty() || !u.len().is_multiple_of(inputs) {
            return Err(Error::Invalid {
                what: "input".into(),
                message: format!("{} values are not rows of {inputs} inputs", u.len()),
            });
        }
        Ok(Self {
            input: Some((inputs, u)),
            ..self
        })
    }

    fn input_row(&self, k: usize) -> Option<&[f64]> {
        self.input.as_ref().map(|(l, u)| {
            let rows = u.len() / l;
            let r = k.min(rows - 1);
            &u[r * l..(r + 1) * l]
        })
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
    fn sample(&mut self, k: usize, z: &mut [f64], y: &mut [f64]) -> Result<f64> {
        if let Some((l, u)) = &self.input {
            let rows = u.len() / l;
            let r = k.min(rows - 1);
            self.sim.set_input(&u[r * l..(r + 1) * l])?;
        }
        self.sim.step(z, y).map(|(_, t)| t)
    }
    fn input(&self, k: usize) -> Option<&[f64]> {
        self.input_row(k)
    }
}
