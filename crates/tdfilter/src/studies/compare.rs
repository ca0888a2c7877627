//! Monte Carlo comparison of estimators on the same simulated records (`tdfilter
//! compare`, the Python `Scenario.compare`, `tdfilter.dask.compare`).
//!
//! Run `r` simulates an independent truth and observation record with the seed
//! [`run_seed`]`(seed, r)`; every chosen estimator filters that same record. Runs execute
//! in parallel (rayon) and their statistics are exact sums ([`ExactSum`]), so a range of
//! runs gives the same statistics whatever the thread count, and the statistics of
//! disjoint ranges merge into exactly those of their union — except the measured wall
//! times. NEES and the covariance diagnostics are evaluated at the report times (not
//! every step), so that the measured time per run is the estimator's own.

use crate::case::Validated;
use crate::error::{Error, Result};
use crate::estimators::EstimatorOptions;
use crate::estimators::diagnostics::{Worst, covariance_diagnostics};
use crate::estimators::{Estimator, EstimatorSpec};
use crate::run::{Record, Row, Sink, Thinning, run as run_rows};
use crate::studies::exact::ExactSum;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Number of points of the RMSE(t) curves.
pub const CURVE_POINTS: usize = 200;

/// The estimators a study compares when none are named: the paper's filter against the
/// two yardsticks.
pub const DEFAULT_ESTIMATORS: &[Estimator] = &[Estimator::Paper, Estimator::Ekf, Estimator::Pf];

/// splitmix64: the seed of run `r`.
pub fn run_seed(seed: u64, r: u64) -> u64 {
    let mut z = seed.wrapping_add(r.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What one estimator did on one run.
#[derive(Debug, Clone, Default)]
struct RunResult {
    diverged: bool,
    /// Squared error per curve point and component.
    sq: Vec<Vec<f64>>,
    /// Sum over all steps of the squared error per component.
    sq_sum: Vec<f64>,
    steps: usize,
    final_m: Vec<f64>,
    /// NEES at the curve points (NaN where P is not positive definite).
    nees: Vec<f64>,
    seconds: f64,
    worst: Worst,
}

fn nees(e: &[f64], p: &[f64]) -> f64 {
    let n = e.len();
    let pm = nalgebra::DMatrix::from_column_slice(n, n, p);
    match pm.cholesky() {
        Some(c) => {
            let ev = nalgebra::DVector::from_column_slice(e);
            let x = c.solve(&ev);
            ev.dot(&x)
        }
        None => f64::NAN,
    }
}

/// The Monte Carlo accumulator, a [`Sink`]: squared errors at every step, and at the
/// curve points a copy of the error and the covariances. Everything is allocated before
/// the run; NEES and the covariance diagnostics (which factorise matrices) are computed
/// afterwards, outside the timed loop.
struct Accumulator<'a> {
    n: usize,
    points: &'a [usize],
    next: usize,
    sq_sum: Vec<f64>,
    /// Per curve point: `t`, then `e` (n), `P` (n²), `Ptd` (n², NaN if absent), `P(t-h)` (n²).
    snapshots: Vec<f64>,
    final_m: Vec<f64>,
}

impl<'a> Accumulator<'a> {
    fn new(n: usize, points: &'a [usize]) -> Self {
        Self {
            n,
            points,
            next: 0,
            sq_sum: vec![0.0; n],
            snapshots: Vec::with_capacity(points.len() * Self::width(n)),
            final_m: vec![f64::NAN; n],
        }
    }

    fn width(n: usize) -> usize {
        1 + n + 3 * n * n
    }

    /// NEES and diagnostics from the snapshots, after the timed run.
    fn finish(self, diverged: bool, steps: usize, seconds: f64) -> RunResult {
        let n = self.n;
        let mut out = RunResult {
            diverged,
            sq_sum: self.sq_sum,
            steps,
            final_m: self.final_m,
            seconds,
            ..Default::default()
        };
        for s in self.snapshots.chunks_exact(Self::width(n)) {
            let (t, rest) = (s[0], &s[1..]);
            let (e, rest) = rest.split_at(n);
            let (p, rest) = rest.split_at(n * n);
            let (ptd, pd) = rest.split_at(n * n);
            let (ptd, pd) = (present(ptd), present(pd));
            out.sq.push(e.iter().map(|v| v * v).collect());
            out.nees.push(nees(e, p));
            out.worst.add(t, &covariance_diagnostics(n, p, ptd, pd));
        }
        out
    }
}

impl Sink for Accumulator<'_> {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        let (Some(f), Some(z)) = (row.estimate(0), row.truth) else {
            return Ok(());
        };
        for ((s, zi), mi) in self.sq_sum.iter_mut().zip(z).zip(f.m()) {
            *s += (zi - mi) * (zi - mi);
        }
        if self.points.get(self.next) == Some(&row.k) {
            self.next += 1;
            let nn = self.n * self.n;
            let snap = &mut self.snapshots;
            snap.push(row.t);
            snap.extend(z.iter().zip(f.m()).map(|(a, b)| a - b));
            snap.extend_from_slice(f.p());
            let absent = std::iter::repeat_n(f64::NAN, nn);
            match f.ptd() {
                Some(x) => snap.extend_from_slice(x),
                None => snap.extend(absent.clone()),
            }
            match f.p_delayed() {
                Some(x) => snap.extend_from_slice(x),
                None => snap.extend(absent),
            }
        }
        if self.points.last() == Some(&row.k) {
            self.final_m.copy_from_slice(f.m());
        }
        Ok(())
    }
}

/// A snapshot's matrix, unless it was recorded as absent (NaN).
fn present(x: &[f64]) -> Option<&[f64]> {
    x.first().is_some_and(|v| !v.is_nan()).then_some(x)
}

/// Every chosen estimator on one simulated record. An estimator that cannot be built
/// (e.g. `--particles 1`) is an error, not a divergence.
fn run_once(
    v: &Validated,
    seed: u64,
    choices: &[Estimator],
    options: EstimatorOptions,
    points: &[usize],
) -> Result<Vec<RunResult>> {
    let steps = v.run.horizon_steps()?;
    let mut record = Record::recording(v.grid(), v.model.dim(), v.model.obs_dim(), true);
    run_rows::<_, _, Error>(&mut v.simulation(seed)?, &mut [], steps, &mut record)?;
    choices
        .iter()
        .map(|&estimator| {
            let spec = EstimatorSpec::new(estimator, seed)
                .options(options)
                .horizon(steps)
                .max_memory(v.run.max_memory);
            let mut filters = [v.estimator(spec).map_err(|e| Error::Invalid {
                what: format!("cannot build the {estimator} estimator"),
                message: e.to_string(),
            })?];
            let mut acc = Accumulator::new(v.model.dim(), points);
            let start = Instant::now();
            let outcome = run_rows::<_, _, Error>(&mut &record, &mut filters, steps, &mut acc)?;
            let seconds = start.elapsed().as_secs_f64();
            let diverged = outcome.failures[0].is_some();
            Ok(acc.finish(diverged, steps + 1, seconds))
        })
        .collect()
}

/// Per-estimator summary over the runs that did not diverge.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Estimator name.
    pub name: String,
    /// Runs that did not diverge.
    pub ok_runs: usize,
    /// Fraction of runs that diverged.
    pub diverged: f64,
    /// RMSE at the curve points, per component.
    pub rmse_t: Vec<Vec<f64>>,
    /// RMSE over all steps and runs, per component.
    pub rmse_horizon: Vec<f64>,
    /// Mean and standard deviation of the final estimate, per component.
    pub final_mean: Vec<f64>,
    /// Standard deviation of the final estimate over runs.
    pub final_sd: Vec<f64>,
    /// Mean NEES at the final time (runs with positive definite P).
    pub nees_final: f64,
    /// Mean NEES over the curve points.
    pub nees_mean: f64,
    /// Runs whose final P was not positive definite.
    pub not_pd_final: usize,
    /// Mean wall time per run, seconds.
    pub seconds: f64,
    /// Median over runs of the worst `|Ptd_ij| / sqrt(P_ii P_jj(t-h))` (NaN without `Ptd`).
    pub ptd_ratio_median: f64,
    /// Fraction of runs in which that ratio exceeded 1.
    pub ptd_violated: f64,
    /// The smallest eigenvalue of `P` over all runs and times.
    pub min_eig_p: f64,
}

/// The statistics of one estimator over a range of runs: every sum exact
/// ([`ExactSum`]), so that the statistics of disjoint ranges [`Stats::merge`] into exactly
/// those of the union, whatever the split or the order (the timing excepted); memory
/// independent of the number of runs, except one number per run for the median of the
/// worst `Ptd` ratio.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    runs: u64,
    ok: u64,
    sq_t: Vec<Vec<ExactSum>>,
    horizon: Vec<ExactSum>,
    final_sum: Vec<ExactSum>,
    final_sq: Vec<ExactSum>,
    nees_final: (ExactSum, u64),
    nees_all: (ExactSum, u64),
    seconds: f64,
    ptd_ratios: Vec<f64>,
    ptd_violated: u64,
    min_eig_p: f64,
}

impl Stats {
    fn new(n: usize, points: usize) -> Self {
        let zeros = |k: usize| vec![ExactSum::new(); k];
        Self {
            runs: 0,
            ok: 0,
            sq_t: vec![zeros(n); points],
            horizon: zeros(n),
            final_sum: zeros(n),
            final_sq: zeros(n),
            nees_final: (ExactSum::new(), 0),
            nees_all: (ExactSum::new(), 0),
            seconds: 0.0,
            ptd_ratios: Vec::new(),
            ptd_violated: 0,
            min_eig_p: f64::INFINITY,
        }
    }

    fn add(&mut self, r: &RunResult) {
        self.runs += 1;
        self.seconds += r.seconds;
        if !r.worst.ptd_bound_ratio.0.is_nan() {
            self.ptd_ratios.push(r.worst.ptd_bound_ratio.0);
        }
        if r.worst.ptd_bound_ratio.0 > 1.0 {
            self.ptd_violated += 1;
        }
        self.min_eig_p = self.min_eig_p.min(r.worst.min_eig_p.0);
        if r.diverged {
            return;
        }
        self.ok += 1;
        for (acc, sq) in self.sq_t.iter_mut().zip(&r.sq) {
            for (a, v) in acc.iter_mut().zip(sq) {
                a.add(*v);
            }
        }
        for (h, s) in self.horizon.iter_mut().zip(&r.sq_sum) {
            h.add(s / r.steps as f64);
        }
        for ((sum, sq), x) in self
            .final_sum
            .iter_mut()
            .zip(&mut self.final_sq)
            .zip(&r.final_m)
        {
            sum.add(*x);
            sq.add(x * x);
        }
        if let Some(last) = r.nees.last().filter(|v| v.is_finite()) {
            self.nees_final.0.add(*last);
            self.nees_final.1 += 1;
        }
        for v in r.nees.iter().filter(|v| v.is_finite()) {
            self.nees_all.0.add(*v);
            self.nees_all.1 += 1;
        }
    }

    /// Combine with the statistics of a disjoint range of runs.
    pub fn merge(&mut self, other: &Stats) {
        self.runs += other.runs;
        self.ok += other.ok;
        for (a, b) in self.sq_t.iter_mut().zip(&other.sq_t) {
            for (x, y) in a.iter_mut().zip(b) {
                x.merge(y);
            }
        }
        for (a, b) in [
            (&mut self.horizon, &other.horizon),
            (&mut self.final_sum, &other.final_sum),
            (&mut self.final_sq, &other.final_sq),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                x.merge(y);
            }
        }
        self.nees_final.0.merge(&other.nees_final.0);
        self.nees_final.1 += other.nees_final.1;
        self.nees_all.0.merge(&other.nees_all.0);
        self.nees_all.1 += other.nees_all.1;
        self.seconds += other.seconds;
        self.ptd_ratios.extend_from_slice(&other.ptd_ratios);
        self.ptd_violated += other.ptd_violated;
        self.min_eig_p = self.min_eig_p.min(other.min_eig_p);
    }

    /// The summary, named `name`.
    pub fn summary(&self, name: &str) -> Summary {
        // No surviving run: every statistic over them is 0 / 0 = NaN ("no value"), never 0.
        let cnt = self.ok as f64;
        let nan_if_none = |v: f64| if self.ok == 0 { f64::NAN } else { v };
        let mean = |(sum, count): &(ExactSum, u64)| {
            if *count == 0 {
                f64::NAN
            } else {
                sum.value() / *count as f64
            }
        };
        let runs = self.runs.max(1) as f64;
        Summary {
            name: name.to_owned(),
            ok_runs: self.ok as usize,
            diverged: (self.runs - self.ok) as f64 / runs,
            rmse_t: self
                .sq_t
                .iter()
                .map(|p| p.iter().map(|s| (s.value() / cnt).sqrt()).collect())
                .collect(),
            rmse_horizon: self
                .horizon
                .iter()
                .map(|s| (s.value() / cnt).sqrt())
                .collect(),
            final_mean: self
                .final_sum
                .iter()
                .map(|s| nan_if_none(s.value() / cnt))
                .collect(),
            final_sd: self
                .final_sum
                .iter()
                .zip(&self.final_sq)
                .map(|(s, q)| {
                    // (Σx² − (Σx)²/k) / (k − 1), from the exact sums, never below 0
                    let (s, q) = (s.value(), q.value());
                    nan_if_none(((q - s * s / cnt).max(0.0) / (cnt - 1.0).max(1.0)).sqrt())
                })
                .collect(),
            nees_final: mean(&self.nees_final),
            nees_mean: mean(&self.nees_all),
            not_pd_final: (self.ok - self.nees_final.1) as usize,
            seconds: self.seconds / runs,
            ptd_ratio_median: median(self.ptd_ratios.clone()),
            ptd_violated: self.ptd_violated as f64 / runs,
            min_eig_p: self.min_eig_p,
        }
    }

    /// The statistics as words (for moving partial results between processes).
    pub(crate) fn to_words(&self) -> Vec<i64> {
        let mut w = vec![
            self.runs as i64,
            self.ok as i64,
            self.sq_t.len() as i64,
            self.horizon.len() as i64,
            self.nees_final.1 as i64,
            self.nees_all.1 as i64,
            self.seconds.to_bits() as i64,
            self.ptd_violated as i64,
            self.min_eig_p.to_bits() as i64,
            self.ptd_ratios.len() as i64,
        ];
        w.extend(self.ptd_ratios.iter().map(|v| v.to_bits() as i64));
        for s in self
            .sq_t
            .iter()
            .flatten()
            .chain(&self.horizon)
            .chain(&self.final_sum)
            .chain(&self.final_sq)
            .chain([&self.nees_final.0, &self.nees_all.0])
        {
            w.extend(s.to_words());
        }
        w
    }

    /// The inverse of [`Stats::to_words`].
    pub(crate) fn from_words(w: &[i64]) -> Result<Self> {
        let bad = || Error::Invalid {
            what: "summary state".into(),
            message: "not the words of a summary".into(),
        };
        let head = w.get(..10).ok_or_else(bad)?;
        let (points, n, ratios) = (head[2] as usize, head[3] as usize, head[9] as usize);
        let mut at = 10;
        let ptd_ratios: Vec<f64> = w
            .get(at..at + ratios)
            .ok_or_else(bad)?
            .iter()
            .map(|v| f64::from_bits(*v as u64))
            .collect();
        at += ratios;
        let mut take = || -> Result<ExactSum> {
            let (s, used) = ExactSum::from_words(w.get(at..).ok_or_else(bad)?).ok_or_else(bad)?;
            at += used;
            Ok(s)
        };
        let mut sq_t = Vec::with_capacity(points);
        for _ in 0..points {
            sq_t.push((0..n).map(|_| take()).collect::<Result<Vec<_>>>()?);
        }
        let mut vector = || (0..n).map(|_| take()).collect::<Result<Vec<_>>>();
        let (horizon, final_sum, final_sq) = (vector()?, vector()?, vector()?);
        let (nf, na) = (take()?, take()?);
        Ok(Self {
            runs: head[0] as u64,
            ok: head[1] as u64,
            sq_t,
            horizon,
            final_sum,
            final_sq,
            nees_final: (nf, head[4] as u64),
            nees_all: (na, head[5] as u64),
            seconds: f64::from_bits(head[6] as u64),
            ptd_ratios,
            ptd_violated: head[7] as u64,
            min_eig_p: f64::from_bits(head[8] as u64),
        })
    }
}

/// Runs are simulated in parallel in batches of this many, then added to the statistics
/// and dropped.
const BATCH: u64 = 256;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// A row of the summary table: the estimator, the component, the numbers.
pub type TableRow = (String, String, Vec<f64>);

/// A Monte Carlo study: the estimators, their options and the base seed on a scenario.
#[derive(Debug, Clone)]
pub struct Study<'a> {
    v: &'a Validated,
    estimators: Vec<Estimator>,
    options: EstimatorOptions,
    seed: u64,
    points: Vec<usize>,
    /// The run's steps `K` (`[run] horizon`).
    steps: usize,
}

/// The statistics of every estimator of a [`Study`] over a range of runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Partial {
    /// Per estimator, in the study's order.
    stats: Vec<Stats>,
}

impl Partial {
    /// The exact sums as whole numbers, per estimator (to pickle or send a partial
    /// result); [`Partial::from_words`] reads them back, bit for bit.
    pub fn to_words(&self) -> Vec<Vec<i64>> {
        self.stats.iter().map(Stats::to_words).collect()
    }

    /// The partial result [`Partial::to_words`] wrote.
    pub fn from_words(words: &[Vec<i64>]) -> Result<Self> {
        let stats = words
            .iter()
            .map(|w| Stats::from_words(w))
            .collect::<Result<_>>()?;
        Ok(Self { stats })
    }

    /// Combine with the statistics of a disjoint range of runs of the same study.
    pub fn merge(&mut self, other: &Partial) -> Result<()> {
        if self.stats.len() != other.stats.len() {
            return Err(Error::Invalid {
                what: "summary merge".into(),
                message: "the summaries are of different studies".into(),
            });
        }
        for (a, b) in self.stats.iter_mut().zip(&other.stats) {
            a.merge(b);
        }
        Ok(())
    }
}

impl<'a> Study<'a> {
    /// `estimators` on `v`'s truth, with their `options` (each given option must belong
    /// to one of them, [`EstimatorOptions::check_for`]), base seed `seed`; the report
    /// points are [`CURVE_POINTS`] grid steps.
    pub fn new(
        v: &'a Validated,
        estimators: Vec<Estimator>,
        options: EstimatorOptions,
        seed: u64,
    ) -> Result<Self> {
        if v.truth.is_none() {
            return Err(Error::Invalid {
                what: "truth".into(),
                message: "compare needs a [truth] table".into(),
            });
        }
        if estimators.is_empty() {
            return Err(Error::Invalid {
                what: "estimators".into(),
                message: "name at least one estimator".into(),
            });
        }
        if let Some(e) = estimators
            .iter()
            .enumerate()
            .find_map(|(i, e)| estimators[..i].contains(e).then_some(e))
        {
            return Err(Error::Invalid {
                what: "estimators".into(),
                message: format!("`{e}` is named twice"),
            });
        }
        options.check_for(&estimators)?;
        let steps = v.run.horizon_steps()?;
        let study = Self {
            v,
            estimators,
            options,
            seed,
            points: Thinning::new(steps, CURVE_POINTS).points(),
            steps,
        };
        let defaults = study.default_times();
        study.with_times(&defaults)
    }

    /// The default report times: `t0 + h` (when inside the horizon) and the end.
    fn default_times(&self) -> Vec<f64> {
        let (t0, dt, steps) = (self.v.run.t0, self.v.run.dt, self.steps);
        let h = self.v.run.delays.state;
        if h < steps {
            vec![t0 + h as f64 * dt, t0 + steps as f64 * dt]
        } else {
            vec![t0 + steps as f64 * dt]
        }
    }

    /// The grid steps of report `times`: each on the grid `t0 + k dt` within the
    /// horizon, none twice.
    fn steps_of(&self, times: &[f64]) -> Result<Vec<usize>> {
        let grid = self.v.run.grid;
        let mut steps = Vec::with_capacity(times.len());
        for &t in times {
            let k = grid
                .index_of(t)
                .filter(|&k| k <= self.steps)
                .ok_or_else(|| Error::Invalid {
                    what: "times".into(),
                    message: format!(
                        "t = {t} is not a grid time t0 + k dt in [t0, t0 + horizon] (t0 = {}, dt = {})",
                        self.v.run.t0, self.v.run.dt
                    ),
                })?;
            if steps.contains(&k) {
                return Err(Error::Invalid {
                    what: "times".into(),
                    message: format!("t = {t} is given twice"),
                });
            }
            steps.push(k);
        }
        Ok(steps)
    }

    /// The same with the report `times` among its report points, so that they are reported
    /// exactly rather than at the nearest of the [`CURVE_POINTS`].
    pub fn with_times(mut self, times: &[f64]) -> Result<Self> {
        let steps = self.steps_of(times)?;
        self.points.extend(steps);
        self.points.sort_unstable();
        self.points.dedup();
        Ok(self)
    }

    /// The report points (grid steps).
    pub fn points(&self) -> &[usize] {
        &self.points
    }

    /// The estimators' options.
    pub fn options(&self) -> EstimatorOptions {
        self.options
    }

    /// The estimators compared.
    pub fn estimators(&self) -> &[Estimator] {
        &self.estimators
    }

    /// The statistics over `runs`, in parallel with the `parallel` feature; `done` is
    /// called after each run; a set `cancel` stops with [`Error::Cancelled`]. An error of
    /// run `r` names it and its seed.
    pub fn run(
        &self,
        runs: std::ops::Range<u64>,
        done: &(dyn Fn() + Sync),
        cancel: Option<&AtomicBool>,
    ) -> Result<Partial> {
        let n = self.v.model.dim();
        let mut stats: Vec<Stats> = self
            .estimators
            .iter()
            .map(|_| Stats::new(n, self.points.len()))
            .collect();
        let one =
            |r: u64| -> Result<Vec<RunResult>> {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return Err(Error::Cancelled);
                }
                let s = run_seed(self.seed, r);
                let res = run_once(self.v, s, &self.estimators, self.options, &self.points)
                    .map_err(|e| match e {
                        Error::Cancelled => e,
                        e => Error::Invalid {
                            what: format!("run {r} (seed {s})"),
                            message: e.to_string(),
                        },
                    })?;
                done();
                Ok(res)
            };
        let mut first = runs.start;
        while first < runs.end {
            let last = (first + BATCH).min(runs.end);
            #[cfg(feature = "parallel")]
            let batch: Vec<Result<Vec<RunResult>>> = {
                use rayon::prelude::*;
                (first..last).into_par_iter().map(one).collect()
            };
            #[cfg(not(feature = "parallel"))]
            let batch: Vec<Result<Vec<RunResult>>> = (first..last).map(one).collect();
            for results in batch {
                for (st, r) in stats.iter_mut().zip(&results?) {
                    st.add(r);
                }
            }
            first = last;
        }
        Ok(Partial { stats })
    }

    /// The summaries of `partial`, one per estimator.
    pub fn summaries(&self, partial: &Partial) -> Vec<Summary> {
        self.estimators
            .iter()
            .zip(&partial.stats)
            .map(|(e, s)| s.summary(e.name()))
            .collect()
    }

    /// The report times: `times` (default `t0 + h` and the end), each a report point of
    /// this study ([`Study::with_times`]); their indices into the points, and the times
    /// themselves.
    pub fn report_times(&self, times: &[f64]) -> Result<(Vec<usize>, Vec<f64>)> {
        let (t0, dt) = (self.v.run.t0, self.v.run.dt);
        let times = if times.is_empty() {
            self.default_times()
        } else {
            times.to_vec()
        };
        let at = self
            .steps_of(&times)?
            .into_iter()
            .zip(&times)
            .map(|(k, t)| {
                self.points.binary_search(&k).map_err(|_| Error::Invalid {
                    what: "times".into(),
                    message: format!(
                        "t = {t} is not a report point of this study (Study::with_times adds it)"
                    ),
                })
            })
            .collect::<Result<Vec<usize>>>()?;
        let times = at
            .iter()
            .map(|&i| t0 + self.points[i] as f64 * dt)
            .collect();
        Ok((at, times))
    }

    /// The summary table of `tdfilter compare -o SUMMARY.csv`: its header and rows
    /// (estimator and component names, then the numbers).
    pub fn table(
        &self,
        summaries: &[Summary],
        times: &[f64],
    ) -> Result<(Vec<String>, Vec<TableRow>)> {
        let (at, times) = self.report_times(times)?;
        let mut header: Vec<String> = ["filter", "component"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend(times.iter().map(|t| format!("rmse_t={t}")));
        header.extend(
            [
                "rmse_horizon",
                "final_mean",
                "final_sd",
                "nees_final",
                "nees_mean",
                "diverged_fraction",
                "ptd_bound_ratio_median",
                "ptd_bound_violated_fraction",
                "min_eig_p",
                "seconds_per_run",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        let names = self.v.model.state_names();
        let mut rows = Vec::new();
        for s in summaries {
            for (i, name) in names.iter().enumerate() {
                let mut row: Vec<f64> = at.iter().map(|&p| s.rmse_t[p][i]).collect();
                row.extend([
                    s.rmse_horizon[i],
                    s.final_mean[i],
                    s.final_sd[i],
                    s.nees_final,
                    s.nees_mean,
                    s.diverged,
                    s.ptd_ratio_median,
                    s.ptd_violated,
                    s.min_eig_p,
                    s.seconds,
                ]);
                rows.push((s.name.clone(), name.clone(), row));
            }
        }
        Ok((header, rows))
    }
}
