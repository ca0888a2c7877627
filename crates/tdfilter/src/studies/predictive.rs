//! The predictive law of the samples (model.md §11): one step ahead inside a record — the
//! innovations, and the residual checks a reviewer asks for — and any number of steps past
//! its end — the forecast.
//!
//! Both come from the estimator's state at row `k`, which has used `y_0 .. y_{k-1}`
//! (model.md §4): `x_k ~ N(m_k, P_k)` and `y_k ~ N(A0 + A m_k, A P_k Aᵀ + R/dt)`. A
//! forecast is the same run on past the record, every sample missing (model.md §10: a pure
//! prediction), so it is exact for the `ekf` and each estimator's own prediction otherwise.

use crate::error::{Error, Result};
use crate::estimators::{EstimatorSpec, runtime_estimator};
use crate::model::{ExtendedModel, Prior};
use crate::run::{Cancellable, Record, Row, Sink, Source};
use nalgebra::{DMatrix, DVector, Dyn};

/// The predictive law at one time: the state's and the sample's means and variances (the
/// diagonals of their covariances).
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The time `t_k`.
    pub t: f64,
    /// `m_k` (length `N`).
    pub mean_z: Vec<f64>,
    /// The diagonal of `P_k`.
    pub var_z: Vec<f64>,
    /// `A0 + A m_k` (length `M`).
    pub mean_y: Vec<f64>,
    /// The diagonal of `A P_k Aᵀ + R/dt`: a sample's variance, observation noise included.
    pub var_y: Vec<f64>,
}

/// `y_k`'s predictive mean and covariance from the state `(m, P)` (`P` column-major), with
/// the known input `u_k` of the row when the model has one (`A0(t_k) = A0 + du u_k`,
/// model.md §12).
fn sample_law(
    model: &ExtendedModel,
    r_dt: &DMatrix<f64>,
    (m, p): (&[f64], &[f64]),
    u: Option<&[f64]>,
) -> (DVector<f64>, DMatrix<f64>) {
    let n = model.dim();
    let (m, p) = (
        DVector::from_column_slice(m),
        DMatrix::from_column_slice(n, n, p),
    );
    let mut mean = &model.obs_a0 + &model.obs_a * m;
    if let (Some(input), Some(u)) = (&model.input, u) {
        mean += &input.du * DVector::from_column_slice(u);
    }
    let cov = &model.obs_a * p * model.obs_a.transpose() + r_dt;
    (mean, (&cov + cov.transpose()) * 0.5)
}

fn noise_per_sample(model: &ExtendedModel, dt: f64) -> DMatrix<f64> {
    &model.obs_b * model.obs_b.transpose() / dt
}

/// Hands the predictions of the rows from `first` on to `each`, one reused
/// [`Prediction`] (a row allocates nothing once the first has sized it), checking the
/// cancel flag at every row.
struct Predictions<'a, F> {
    model: &'a ExtendedModel,
    r_dt: DMatrix<f64>,
    first: usize,
    cancel: Cancellable<'a>,
    buffer: Prediction,
    each: F,
}

impl<F: FnMut(&Prediction) -> Result<()>> Sink for Predictions<'_, F> {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        self.cancel.check()?;
        if row.k < self.first {
            return Ok(());
        }
        let Some(est) = row.estimate(0) else {
            return Ok(());
        };
        let (mean_y, cov_y) = sample_law(self.model, &self.r_dt, (est.m(), est.p()), row.u);
        let n = self.model.dim();
        let b = &mut self.buffer;
        b.t = row.t;
        b.mean_z.clear();
        b.mean_z.extend_from_slice(est.m());
        b.var_z.clear();
        b.var_z.extend((0..n).map(|i| est.p()[i * n + i]));
        b.mean_y.clear();
        b.mean_y.extend(mean_y.iter());
        b.var_y.clear();
        b.var_y.extend(cov_y.diagonal().iter());
        (self.each)(b)
    }
}

/// A record followed by rows with every sample missing (a pure prediction, model.md §10)
/// and its planned input ([`Record::with_planned_input`]), the last row of the input held
/// past it (model.md §12): the source of a forecast, which never materialises the rows
/// past the record.
struct PastTheRecord<'a> {
    record: &'a Record,
}

impl Source for PastTheRecord<'_> {
    type Error = Error;
    fn dims(&self) -> (usize, usize) {
        (0, self.record.obs_dim())
    }
    fn has_truth(&self) -> bool {
        false
    }
    fn sample(&mut self, k: usize, _z: &mut [f64], y: &mut [f64]) -> Result<f64> {
        match self.record.sample(k) {
            Some(sample) => y.copy_from_slice(sample),
            None => y.fill(f64::NAN),
        }
        Ok(self.record.grid().time(k))
    }
    fn input(&self, k: usize) -> Option<&[f64]> {
        self.record
            .input(k.min(self.record.input_rows().saturating_sub(1)))
    }
}

/// Run the estimator (`spec` from `prior`, on `record`'s grid) over `rows` steps of
/// `source` (the record itself, or the record and the rows past it) into `sink`: the
/// samples its likelihood left out at the start (the burn-in), or its failure.
fn run_over<So: Source<Error = Error>, S: Sink<Error = Error>>(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    spec: EstimatorSpec,
    record: &Record,
    (source, rows): (&mut So, usize),
    sink: &mut S,
) -> Result<usize> {
    let mut est = [runtime_estimator(
        model,
        prior,
        record.grid(),
        spec.horizon(rows),
    )?];
    let outcome = crate::run::run::<_, _, Error>(source, &mut est, rows, sink)?;
    if let Some(Some(failure)) = outcome.failures.into_iter().next() {
        return Err(failure.error);
    }
    Ok(est[0].loglik_burn_rows())
}

/// The steps of a forecast `horizon` (time units) on the step `dt`: a positive whole
/// number of them, or an error naming the horizon.
pub fn horizon_steps(horizon: f64, dt: f64) -> Result<usize> {
    let ahead = horizon / dt;
    if ahead.is_finite() && ahead >= 0.5 && (ahead - ahead.round()).abs() <= 1e-9 * ahead.max(1.0) {
        Ok(ahead.round() as usize)
    } else {
        Err(Error::Invalid {
            what: "forecast horizon".into(),
            message: format!("{horizon}: expected a positive whole number of steps of dt = {dt}"),
        })
    }
}

/// A forecast: the predictions past a record and the names of the state's components.
#[derive(Debug, Clone, PartialEq)]
pub struct Forecast {
    /// The names of the components of `z` (`x1 .. xn`, then the parameters left in the
    /// extended state).
    pub state_names: Vec<String>,
    /// One prediction per step, from `t_R`.
    pub rows: Vec<Prediction>,
}

impl Forecast {
    /// The columns of a forecast table ([`forecast_columns`]).
    pub fn columns(&self) -> Vec<String> {
        let m = self.rows.first().map_or(0, |r| r.mean_y.len());
        forecast_columns(&self.state_names, m)
    }

    /// Row `i` in the order of [`Forecast::columns`] into `out` (cleared first).
    pub fn row_into(&self, i: usize, out: &mut Vec<f64>) {
        out.clear();
        if let Some(p) = self.rows.get(i) {
            p.row_into(out);
        }
    }
}

/// The columns of a forecast table of the state `state_names` and `m` sample components:
/// `t, m_<z>.., var_<z>.., m_y1.., var_y1..` (the layout `tdfilter forecast` writes and
/// Python returns).
pub fn forecast_columns(state_names: &[String], m: usize) -> Vec<String> {
    use crate::run::Column;
    let samples = || (1..=m).map(|i| Column::Sample.numbered(i));
    std::iter::once(Column::Time.name().to_string())
        .chain(state_names.iter().map(|n| Column::Mean.of(n)))
        .chain(state_names.iter().map(|n| Column::Variance.of(n)))
        .chain(samples().map(|y| Column::Mean.of(&y)))
        .chain(samples().map(|y| Column::Variance.of(&y)))
        .collect()
}

impl Prediction {
    /// This prediction in the order of [`forecast_columns`], appended to `out`.
    pub fn row_into(&self, out: &mut Vec<f64>) {
        out.push(self.t);
        out.extend(&self.mean_z);
        out.extend(&self.var_z);
        out.extend(&self.mean_y);
        out.extend(&self.var_y);
    }
}

/// A model at fixed values on a record, with the estimator that runs it: what forecasts
/// ([`forecast`], [`forecast_each`]) and residuals ([`residuals`]) are computed from (a
/// fit's model at its estimates, [`crate::studies::fit::Problem::on_record`]).
#[derive(Debug, Clone, Copy)]
pub struct OnRecord<'a> {
    /// The extended model.
    pub model: &'a ExtendedModel,
    /// The prior of what it keeps in its state.
    pub prior: &'a Prior<Dyn>,
    /// The estimator.
    pub spec: EstimatorSpec,
    /// The record.
    pub record: &'a Record,
    /// Stop with [`Error::Cancelled`] soon after it is set.
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
}

/// The forecast of `steps` steps past the end of `record`, streamed: the estimator
/// (`spec`, from `prior`, on the record's grid) run over the record and on with every
/// sample missing and the record's planned input ([`Record::with_planned_input`]; its
/// last row held past it), each prediction handed to `each` as it is
/// made (memory flat in `steps`). Prediction 0 is at `t_R`, the state after the record's
/// last sample (the one-step prediction); prediction `j` is at `t_R + j dt`,
/// `j = 0..=steps`. Stops with [`Error::Cancelled`] soon after `cancel` is set.
pub fn forecast_each(
    on: &OnRecord<'_>,
    steps: usize,
    each: impl FnMut(&Prediction) -> Result<()>,
) -> Result<()> {
    let OnRecord {
        model,
        prior,
        spec,
        record,
        cancel,
    } = *on;
    let r = record.steps();
    let total = r.checked_add(steps).ok_or_else(|| Error::Invalid {
        what: "forecast horizon".into(),
        message: format!("{steps} steps past a record of {r}: too many"),
    })?;
    let (n, m) = (model.dim(), record.obs_dim());
    let mut sink = Predictions {
        model,
        r_dt: noise_per_sample(model, record.dt()),
        first: r,
        cancel: Cancellable::new(cancel),
        buffer: Prediction {
            t: 0.0,
            mean_z: Vec::with_capacity(n),
            var_z: Vec::with_capacity(n),
            mean_y: Vec::with_capacity(m),
            var_y: Vec::with_capacity(m),
        },
        each,
    };
    let mut source = PastTheRecord { record };
    run_over(model, prior, spec, record, (&mut source, total), &mut sink).map(|_| ())
}

/// The bytes a forecast of `steps` steps of a state of `n` and samples of `m` components
/// takes when it is kept ([`forecast`], or a table of its [`forecast_columns`]): what is
/// checked against the memory limit before anything is kept.
pub fn forecast_bytes(steps: usize, n: usize, m: usize) -> u128 {
    let per_row = std::mem::size_of::<Prediction>() as u128
        + 8 * (2 * n as u128 + 2 * m as u128)
        // the allocator's share of each of a row's four vectors
        + 4 * 16;
    (steps as u128 + 1).saturating_mul(per_row)
}

/// [`forecast_each`] kept as a [`Forecast`]; refused before anything runs where it would
/// take more than `spec.max_memory` ([`forecast_bytes`]): stream it with
/// [`forecast_each`] instead.
pub fn forecast(on: &OnRecord<'_>, steps: usize) -> Result<Forecast> {
    let OnRecord {
        model,
        spec,
        record,
        ..
    } = *on;
    let (n, m) = (model.dim(), record.obs_dim());
    let needed = forecast_bytes(steps, n, m);
    if needed > u128::from(spec.max_memory) {
        return Err(Error::MemoryLimit {
            what: format!("a forecast of {steps} steps kept in memory"),
            needed,
            limit: spec.max_memory,
        });
    }
    let mut rows = Vec::with_capacity(steps + 1);
    forecast_each(on, steps, |p| {
        rows.push(p.clone());
        Ok(())
    })?;
    Ok(Forecast {
        state_names: model.state_names(),
        rows,
    })
}

/// The normalised innovations of a record and the checks on them (model.md §11).
#[derive(Debug, Clone, PartialEq)]
pub struct Residuals {
    /// `e_k = L_k⁻¹ (y_k − A0 − A m_k)` with `L_k Lₖᵀ = A P_k Aᵀ + R/dt` over the observed
    /// components, one column per component (`NaN` where it was not observed); rows
    /// from the end of the burn-in.
    pub e: Vec<Vec<f64>>,
    /// The one-step predictions `ŷ_k = A0 + A m_k` (`+ du u_k`), every component, the rows
    /// of [`Residuals::e`]: a fit's fitted values, `y_k − ŷ_k` its raw residuals.
    pub fitted: Vec<Vec<f64>>,
    /// The samples left out at the start (the diffuse start's burn-in).
    pub burn_in: usize,
    /// Per component: the mean, the variance (both 0 and 1 for a correct model), and the
    /// Ljung–Box test of the first [`Residuals::lags`] autocorrelations.
    pub components: Vec<ResidualCheck>,
    /// The lags of the Ljung–Box statistic.
    pub lags: usize,
}

impl Residuals {
    /// The checks as their JSON object ([`ResidualsJson`]): the delay they were computed
    /// at, the lags, the burn-in and per component `n`, `mean`, `variance`, `ljung_box`,
    /// `p_value`.
    pub fn summary(&self, delay: f64) -> ResidualsJson {
        ResidualsJson {
            delay,
            lags: self.lags,
            burn_in: self.burn_in,
            components: self.components.clone(),
        }
    }

    /// The checks as JSON (`fit --residuals --json`'s `residuals`, Python's
    /// `Scenario.residuals`): [`Residuals::summary`].
    #[cfg(feature = "scenario")]
    pub fn to_json(&self, delay: f64) -> serde_json::Value {
        serde_json::to_value(self.summary(delay)).unwrap_or(serde_json::Value::Null)
    }
}

/// The residuals' checks as `fit --residuals --json` gives them.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "scenario", derive(serde::Serialize))]
pub struct ResidualsJson {
    /// The delay they were computed at.
    pub delay: f64,
    /// The lags of the Ljung–Box statistic.
    pub lags: usize,
    /// The samples left out at the start.
    pub burn_in: usize,
    /// Per component.
    pub components: Vec<ResidualCheck>,
}

/// The checks of one component's normalised innovations.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "scenario", derive(serde::Serialize))]
pub struct ResidualCheck {
    /// How many were observed.
    pub n: usize,
    /// Their mean (0 for a correct model; standard error `1/sqrt(n)`).
    pub mean: f64,
    /// Their variance (1 for a correct model; standard error `sqrt(2/n)`).
    pub variance: f64,
    /// The Ljung–Box statistic `Q = n (n + 2) Σ_{j<=L} ρ_j² / (n − j)`.
    pub ljung_box: f64,
    /// Its p-value under `χ²_L` (no degrees of freedom taken off for fitted constants).
    pub p_value: f64,
}

/// Collects the normalised innovations.
#[cfg(feature = "optimise")]
struct Innovations<'a> {
    model: &'a ExtendedModel,
    r_dt: DMatrix<f64>,
    rows: usize,
    e: Vec<Vec<f64>>,
    fitted: Vec<Vec<f64>>,
}

#[cfg(feature = "optimise")]
impl Sink for Innovations<'_> {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        if row.k >= self.rows {
            return Ok(());
        }
        let Some(est) = row.estimate(0) else {
            return Ok(());
        };
        let (mean, cov) = sample_law(self.model, &self.r_dt, (est.m(), est.p()), row.u);
        let observed: Vec<usize> = (0..row.y.len()).filter(|&i| !row.y[i].is_nan()).collect();
        let mut e = vec![f64::NAN; row.y.len()];
        if !observed.is_empty() {
            let s = DMatrix::from_fn(observed.len(), observed.len(), |i, j| {
                cov[(observed[i], observed[j])]
            });
            let nu = DVector::from_fn(observed.len(), |i, _| {
                row.y[observed[i]] - mean[observed[i]]
            });
            let chol = s.cholesky().ok_or(Error::Diverged {
                step: row.k,
                time: row.t,
                quantity: "the innovation covariance is not positive definite",
            })?;
            let white = chol
                .l()
                .solve_lower_triangular(&nu)
                .ok_or(Error::Diverged {
                    step: row.k,
                    time: row.t,
                    quantity: "the innovation covariance is singular",
                })?;
            for (c, &i) in observed.iter().enumerate() {
                e[i] = white[c];
            }
        }
        self.e.push(e);
        self.fitted.push(mean.iter().copied().collect());
        Ok(())
    }
}

/// The default number of Ljung–Box lags: `min(10, n / 5)` (statsmodels' `acorr_ljungbox`).
#[cfg(feature = "optimise")]
fn default_lags(n: usize) -> usize {
    (n / 5).clamp(1, 10)
}

/// The normalised innovations of `record` under the estimator and their checks: mean,
/// variance and the Ljung–Box test over `lags` lags (`None`: `min(10, n/5)`).
#[cfg(feature = "optimise")]
pub fn residuals(on: &OnRecord<'_>, lags: Option<usize>) -> Result<Residuals> {
    let OnRecord {
        model,
        prior,
        spec,
        record,
        ..
    } = *on;
    let r = record.steps();
    let mut sink = Innovations {
        model,
        r_dt: noise_per_sample(model, record.dt()),
        rows: r,
        e: Vec::with_capacity(r),
        fitted: Vec::with_capacity(r),
    };
    let burn_in = run_over(
        model,
        prior,
        spec,
        record,
        (&mut &*record, record.steps()),
        &mut sink,
    )?;
    let e: Vec<Vec<f64>> = sink.e.split_off(burn_in.min(sink.e.len()));
    let fitted = sink.fitted.split_off(burn_in.min(sink.fitted.len()));
    let m = record.obs_dim();
    let series: Vec<Vec<f64>> = (0..m)
        .map(|c| e.iter().map(|row| row[c]).filter(|v| !v.is_nan()).collect())
        .collect();
    let n_min = series.iter().map(Vec::len).min().unwrap_or(0);
    let lags = lags.unwrap_or_else(|| default_lags(n_min));
    let components = series
        .iter()
        .map(|x| check(x, lags))
        .collect::<Result<_>>()?;
    Ok(Residuals {
        e,
        fitted,
        burn_in,
        components,
        lags,
    })
}

/// Mean, variance and Ljung–Box of one series.
#[cfg(feature = "optimise")]
fn check(x: &[f64], lags: usize) -> Result<ResidualCheck> {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let n = x.len();
    if n <= lags + 1 {
        return Err(Error::Invalid {
            what: "residuals".into(),
            message: format!("{n} observed samples: too few for {lags} Ljung–Box lags"),
        });
    }
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let c0 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / nf;
    let variance = c0 * nf / (nf - 1.0);
    let mut q = 0.0;
    for j in 1..=lags {
        let cj = (j..n)
            .map(|k| (x[k] - mean) * (x[k - j] - mean))
            .sum::<f64>()
            / nf;
        let rho = cj / c0;
        q += rho * rho / (nf - j as f64);
    }
    let ljung_box = nf * (nf + 2.0) * q;
    let chi2 = ChiSquared::new(lags as f64).map_err(|e| Error::Invalid {
        what: "residuals".into(),
        message: format!("the χ² law with {lags} degrees of freedom: {e}"),
    })?;
    Ok(ResidualCheck {
        n,
        mean,
        variance,
        ljung_box,
        p_value: chi2.sf(ljung_box),
    })
}
