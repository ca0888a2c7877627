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
use crate::run::{Record, Row, Sink};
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

/// Collects the predictions of the rows from `first` on.
struct Predictions<'a> {
    model: &'a ExtendedModel,
    r_dt: DMatrix<f64>,
    first: usize,
    out: Vec<Prediction>,
}

impl Sink for Predictions<'_> {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        if row.k < self.first {
            return Ok(());
        }
        let Some(est) = row.estimate(0) else {
            return Ok(());
        };
        let (mean_y, cov_y) = sample_law(self.model, &self.r_dt, (est.m(), est.p()), row.u);
        let n = self.model.dim();
        self.out.push(Prediction {
            t: row.t,
            mean_z: est.m().to_vec(),
            var_z: (0..n).map(|i| est.p()[i * n + i]).collect(),
            mean_y: mean_y.iter().copied().collect(),
            var_y: cov_y.diagonal().iter().copied().collect(),
        });
        Ok(())
    }
}

/// Run the estimator (`spec` from `prior`) over every sample of `record` into `sink`: the
/// samples its likelihood left out at the start (the burn-in), or its failure.
fn run_over<S: Sink<Error = Error>>(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    spec: EstimatorSpec,
    record: &Record,
    sink: &mut S,
) -> Result<usize> {
    let r = record.steps();
    let mut est = [runtime_estimator(
        model,
        prior,
        record.grid(),
        spec.horizon(r),
    )?];
    let outcome = crate::run::run::<_, _, Error>(&mut &*record, &mut est, r, sink)?;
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
    /// The columns of a forecast table: `t, m_<z>.., var_<z>.., m_y1.., var_y1..` (the
    /// layout `tdfilter forecast` writes and Python returns).
    pub fn columns(&self) -> Vec<String> {
        let m = self.rows.first().map_or(0, |r| r.mean_y.len());
        let names = &self.state_names;
        use crate::run::Column;
        let samples = || (1..=m).map(|i| Column::Sample.numbered(i));
        std::iter::once(Column::Time.name().to_string())
            .chain(names.iter().map(|n| Column::Mean.of(n)))
            .chain(names.iter().map(|n| Column::Variance.of(n)))
            .chain(samples().map(|y| Column::Mean.of(&y)))
            .chain(samples().map(|y| Column::Variance.of(&y)))
            .collect()
    }

    /// Row `i` in the order of [`Forecast::columns`] into `out` (cleared first).
    pub fn row_into(&self, i: usize, out: &mut Vec<f64>) {
        out.clear();
        if let Some(p) = self.rows.get(i) {
            out.push(p.t);
            out.extend(&p.mean_z);
            out.extend(&p.var_z);
            out.extend(&p.mean_y);
            out.extend(&p.var_y);
        }
    }
}

/// The forecast of `steps` steps past the end of `record`: the estimator (`spec`, from
/// `prior`, on the record's grid) run over the record and on with every sample missing.
/// Row 0 of the result is `t_R`, the state after the record's last sample (the one-step
/// prediction); row `j` is `t_R + j dt`, `j = 0..=steps`.
pub fn forecast(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    spec: EstimatorSpec,
    record: &Record,
    steps: usize,
) -> Result<Forecast> {
    let (r, m) = (record.steps(), record.obs_dim());
    let total = r
        .checked_add(steps)
        .filter(|t| t.checked_mul(m.max(1)).is_some_and(|v| v <= 1 << 31));
    let Some(total) = total else {
        return Err(Error::Invalid {
            what: "forecast horizon".into(),
            message: format!("{steps} steps past a record of {r}: too many"),
        });
    };
    let mut y: Vec<f64> = record.samples().flatten().copied().collect();
    y.resize(total * m, f64::NAN);
    let mut extended = Record::new(record.t0(), record.dt(), m, y)?;
    if record.inputs() > 0 {
        // past the record the last input is held (model.md §12)
        let l = record.inputs();
        let u: Vec<f64> = (0..total)
            .flat_map(|k| record.input(k.min(r - 1)).unwrap_or(&[]).to_vec())
            .collect();
        extended = extended.with_input(l, u)?;
    }
    let mut sink = Predictions {
        model,
        r_dt: noise_per_sample(model, record.dt()),
        first: r,
        out: Vec::with_capacity(steps + 1),
    };
    run_over(model, prior, spec, &extended, &mut sink)?;
    Ok(Forecast {
        state_names: model.state_names(),
        rows: sink.out,
    })
}

/// The normalised innovations of a record and the checks on them (model.md §11).
#[derive(Debug, Clone, PartialEq)]
pub struct Residuals {
    /// `e_k = L_k⁻¹ (y_k − A0 − A m_k)` with `L_k Lₖᵀ = A P_k Aᵀ + R/dt` over the observed
    /// components, one column per component (`NaN` where it was not observed); rows
    /// from the end of the burn-in.
    pub e: Vec<Vec<f64>>,
    /// The samples left out at the start (the diffuse start's burn-in).
    pub burn_in: usize,
    /// Per component: the mean, the variance (both 0 and 1 for a correct model), and the
    /// Ljung–Box test of the first [`Residuals::lags`] autocorrelations.
    pub components: Vec<ResidualCheck>,
    /// The lags of the Ljung–Box statistic.
    pub lags: usize,
}

impl Residuals {
    /// The checks as JSON (`fit --residuals --json`'s `residuals`, Python's
    /// `Scenario.residuals`): the delay they were computed at, the lags, the burn-in and
    /// per component `n`, `mean`, `variance`, `ljung_box`, `p_value`.
    #[cfg(feature = "scenario")]
    pub fn to_json(&self, delay: f64) -> serde_json::Value {
        serde_json::json!({
            "delay": delay,
            "lags": self.lags,
            "burn_in": self.burn_in,
            "components": self.components.iter().map(|c| serde_json::json!({
                "n": c.n,
                "mean": c.mean,
                "variance": c.variance,
                "ljung_box": c.ljung_box,
                "p_value": c.p_value,
            })).collect::<Vec<_>>(),
        })
    }
}

/// The checks of one component's normalised innovations.
#[derive(Debug, Clone, Copy, PartialEq)]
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
pub fn residuals(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    spec: EstimatorSpec,
    record: &Record,
    lags: Option<usize>,
) -> Result<Residuals> {
    let r = record.steps();
    let mut sink = Innovations {
        model,
        r_dt: noise_per_sample(model, record.dt()),
        rows: r,
        e: Vec::with_capacity(r),
    };
    let burn_in = run_over(model, prior, spec, record, &mut sink)?;
    let e: Vec<Vec<f64>> = sink.e.split_off(burn_in.min(sink.e.len()));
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
