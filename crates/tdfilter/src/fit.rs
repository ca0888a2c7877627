//! Identification from a record (docs/identification.md): the log-likelihood of model.md §9
//! as a function of the delay and of constants — the profile over candidate delays with its
//! likelihood-ratio interval, and maximum likelihood for constants with standard errors
//! from the observed information.
//!
//! ```
//! use tdfilter::fit::{Problem, Record};
//! use tdfilter::scenario::Scenario;
//! use tdfilter::run::{Recorded, run};
//! use tdfilter::{Estimator, EstimatorSpec};
//!
//! let text = include_str!("../../../examples/consistent-h1.toml").replace("horizon = 20.0", "horizon = 5.0");
//! let scenario = Scenario::from_toml(&text)?;
//! let v = scenario.validate()?;
//! // a record simulated with h = 1
//! let mut rec = Recorded::new(v.model.dim(), v.model.obs_dim(), false);
//! run::<_, _, tdfilter::Error>(&mut v.simulation(3)?, &mut [], v.run.steps, &mut rec)?;
//! let y: Vec<f64> = (0..rec.len()).flat_map(|k| rec.sample_of(k).unwrap().to_vec()).collect();
//! let record = Record::new(0.0, v.run.dt, 1, y)?;
//! let problem = Problem::new(&scenario, record, EstimatorSpec::new(Estimator::GaussianClosure, 0), vec![])?;
//! let delays: Vec<f64> = (1..=20).map(|i| i as f64 * 0.1).collect();
//! let profile = problem.profile(&delays)?;
//! assert_eq!(profile.len(), 20);
//! # Ok::<(), tdfilter::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::estimator::EstimatorSpec;
use crate::extend::Entry;
use crate::filter::Grid;
use crate::scenario::{EntryValue, Scenario};
use nalgebra::DMatrix;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The LR threshold of a 95 % interval for one quantity: `χ²₁(0.95) / 2 = 3.84 / 2`.
pub const HALF_CHI2_95: f64 = 3.841_458_820_694_124 / 2.0;

/// A record on the grid `t0 + k dt`: `K + 1` samples of length `m`, row by row, NaN where a
/// component is missing (model.md §10). The estimators consume `y_0 .. y_{K-1}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    t0: f64,
    dt: f64,
    m: usize,
    y: Vec<f64>,
}

impl Record {
    /// Check the grid and the samples (finite or NaN, at least two rows of `m`).
    pub fn new(t0: f64, dt: f64, m: usize, y: Vec<f64>) -> Result<Self> {
        Grid::new(t0, dt)?;
        if m == 0 || !y.len().is_multiple_of(m) || y.len() / m < 2 {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "{} values are not at least two samples of length {m}",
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
        Ok(Self { t0, dt, m, y })
    }

    /// A record from times `t` and samples `y` (`t.len()` rows of `m`, row by row, NaN =
    /// missing) on the grid `t[0] + k dt`: every time must lie on it (`Grid::index_of`) and
    /// increase; grid times without a row become samples with nothing observed.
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
        let grid = Grid::new(t[0], dt)?;
        let mut steps = Vec::with_capacity(t.len());
        for (row, &ti) in t.iter().enumerate() {
            let k = grid.index_of(ti).ok_or_else(|| Error::Invalid {
                what: "record".into(),
                message: format!(
                    "row {row}: t = {ti} is not on the grid t0 + k dt (t0 = {}, dt = {dt})",
                    t[0]
                ),
            })?;
            if let Some(&p) = steps.last()
                && k <= p
            {
                return Err(Error::Invalid {
                    what: "record".into(),
                    message: format!(
                        "row {row}: t = {ti} does not come after the previous row's time"
                    ),
                });
            }
            steps.push(k);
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

    /// The number of steps `K` (samples consumed).
    pub fn steps(&self) -> usize {
        self.y.len() / self.m - 1
    }

    /// Sample `k`.
    pub fn sample(&self, k: usize) -> &[f64] {
        &self.y[k * self.m..(k + 1) * self.m]
    }

    /// `dt`.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `t0`.
    pub fn t0(&self) -> f64 {
        self.t0
    }
}

/// A quantity estimated as a constant by maximum likelihood (`--fit NAME`).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Constant {
    /// An unknown parameter of the scenario, taken out of the extended state.
    Parameter(String),
    /// A scale `s` of `model.b` (`b -> s b`), `"model.b"`.
    ModelNoise,
    /// A scale of `observation.b`, `"observation.b"`.
    ObservationNoise,
    /// The intensity of a parameter's model in the filter, `"NAME.intensity"`.
    Intensity(String),
}

impl std::str::FromStr for Constant {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "model.b" => Self::ModelNoise,
            "observation.b" => Self::ObservationNoise,
            _ => match s.strip_suffix(".intensity") {
                Some(name) => Self::Intensity(name.to_owned()),
                None => Self::Parameter(s.to_owned()),
            },
        })
    }
}

impl std::fmt::Display for Constant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Parameter(n) => f.write_str(n),
            Self::ModelNoise => f.write_str("model.b"),
            Self::ObservationNoise => f.write_str("observation.b"),
            Self::Intensity(n) => write!(f, "{n}.intensity"),
        }
    }
}

impl Constant {
    /// Whether it is optimised on the log scale (a scale or an intensity: positive).
    fn positive(&self) -> bool {
        !matches!(self, Self::Parameter(_))
    }
}

/// One evaluation of the log-likelihood.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The log-density of the record's samples: the estimator's `ℓ` (model.md §9) plus the
    /// no-signal density it is relative to, so that values with different noise scales
    /// compare.
    pub loglik: f64,
    /// The unknown parameters left in the extended state: `(name, m(T), var(T))`.
    pub online: Vec<(String, f64, f64)>,
}

/// The maximum-likelihood estimate of the constants at one delay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mle {
    /// The estimates, in the order of [`Problem::constants`].
    pub values: Vec<f64>,
    /// `ℓ` there.
    pub evaluation: Evaluation,
    /// Standard errors from the observed information (`None` where `−∇²ℓ` is not positive
    /// definite).
    pub se: Option<Vec<f64>>,
    /// Their correlations.
    pub correlation: Option<DMatrix<f64>>,
}

impl Mle {
    /// The "estimate" when nothing is fitted: the one evaluation.
    fn without_constants(evaluation: Evaluation) -> Self {
        Self {
            values: vec![],
            evaluation,
            se: Some(vec![]),
            correlation: Some(DMatrix::zeros(0, 0)),
        }
    }
}

/// What the profile over delays says about the delay.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayEstimate {
    /// `ĥ`: the best grid point, refined by the parabola through it and its neighbours.
    pub estimate: f64,
    /// `ℓ(ĥ)` (of the parabola).
    pub loglik: f64,
    /// The 95 % likelihood-ratio interval `{h : 2 (ℓ(ĥ) − ℓ(h)) <= 3.84}`, each end
    /// interpolated between grid points; `None` where it reaches the end of the range.
    pub ci95: (Option<f64>, Option<f64>),
    /// Whether the whole range lies within the threshold: the record does not identify
    /// the delay there.
    pub flat: bool,
}

/// `ℓ` as a function of the delay and of the constants, for one scenario and record.
#[derive(Debug)]
pub struct Problem {
    scenario: Scenario,
    record: Record,
    spec: EstimatorSpec,
    constants: Vec<Constant>,
    /// The scenario's unknown parameters, in the extended state's order, and `n`.
    parameters: Vec<String>,
    n: usize,
    evaluations: AtomicUsize,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Problem {
    /// Check that every constant names something in `scenario` and that the record lies on
    /// the scenario's grid spacing.
    pub fn new(
        scenario: &Scenario,
        record: Record,
        spec: EstimatorSpec,
        constants: Vec<Constant>,
    ) -> Result<Self> {
        let v = scenario.validate()?;
        let parameters = v.model.parameters.clone();
        if ((record.dt - v.run.dt) / v.run.dt).abs() > 1e-9 {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "its dt = {} is not the scenario's run.dt = {}",
                    record.dt, v.run.dt
                ),
            });
        }
        if record.m != v.model.obs_dim() {
            return Err(Error::Length {
                what: "record (its samples against observation.a's rows)".into(),
                expected: v.model.obs_dim(),
                found: record.m,
            });
        }
        for (i, c) in constants.iter().enumerate() {
            if constants[..i].contains(c) {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!("`{c}` is named twice"),
                });
            }
            if let Constant::Parameter(name) | Constant::Intensity(name) = c
                && !parameters.contains(name)
            {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!(
                        "`{c}`: the scenario has no unknown parameter `{name}` (it has: {}; the noise scales are model.b and observation.b)",
                        if parameters.is_empty() {
                            "none".to_string()
                        } else {
                            parameters.join(", ")
                        }
                    ),
                });
            }
            if let Constant::Intensity(name) = c
                && constants.contains(&Constant::Parameter(name.clone()))
            {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!(
                        "`{c}`: {name} is fitted as a constant, so it has no intensity"
                    ),
                });
            }
        }
        Ok(Self {
            scenario: scenario.clone(),
            record,
            spec,
            constants,
            parameters,
            n: v.model.n,
            evaluations: AtomicUsize::new(0),
            cancel: None,
        })
    }

    /// Stop (with [`Error::Cancelled`]) soon after `flag` is set, e.g. by an interrupt.
    pub fn cancel_on(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// [`Error::Cancelled`] once the cancel flag is set.
    fn check_cancel(&self) -> Result<()> {
        match &self.cancel {
            Some(f) if f.load(Ordering::Relaxed) => Err(Error::Cancelled),
            _ => Ok(()),
        }
    }

    /// The fitted constants.
    pub fn constants(&self) -> &[Constant] {
        &self.constants
    }

    /// The likelihood evaluations so far (each one run of the estimator over the record).
    pub fn evaluations(&self) -> usize {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The scenario's delay.
    pub fn delay(&self) -> f64 {
        self.scenario.model.delay
    }

    /// Where the optimiser starts: a parameter at its prior mean, a scale at 1, an intensity
    /// at the scenario's value.
    pub fn start(&self) -> Vec<f64> {
        self.constants
            .iter()
            .map(|c| match c {
                Constant::Parameter(name) => {
                    let i = self.n + self.index(name);
                    self.scenario.filter.m0[i]
                }
                Constant::ModelNoise | Constant::ObservationNoise => 1.0,
                Constant::Intensity(name) => self.scenario.parameters[name].intensity,
            })
            .collect()
    }

    fn index(&self, name: &str) -> usize {
        self.parameters.iter().position(|p| p == name).unwrap_or(0)
    }

    /// The scenario with `delay` and the constants at `values`.
    pub fn scenario_with(&self, delay: f64, values: &[f64]) -> Scenario {
        let mut s = self.scenario.clone();
        s.model.delay = delay;
        s.truth = None;
        let mut removed = Vec::new();
        for (c, &v) in self.constants.iter().zip(values) {
            match c {
                Constant::Parameter(name) => {
                    let known = |e: &mut EntryValue| {
                        if e.0 == Entry::Unknown(name.clone()) {
                            e.0 = Entry::Known(v);
                        }
                    };
                    s.model.a0.iter_mut().for_each(known);
                    s.model.a.iter_mut().flatten().for_each(known);
                    s.model.a_delay.iter_mut().flatten().for_each(known);
                    s.parameters.remove(name);
                    removed.push(self.n + self.index(name));
                }
                Constant::ModelNoise => s.model.b.iter_mut().flatten().for_each(|b| *b *= v),
                Constant::ObservationNoise => {
                    s.observation.b.iter_mut().flatten().for_each(|b| *b *= v)
                }
                Constant::Intensity(name) => {
                    if let Some(p) = s.parameters.get_mut(name) {
                        p.intensity = v;
                    }
                }
            }
        }
        removed.sort_unstable();
        let f = &mut s.filter;
        for &i in removed.iter().rev() {
            for v in [&mut f.m0, &mut f.history] {
                if i < v.len() {
                    v.remove(i);
                }
            }
            for m in [&mut f.p0, &mut f.cross_covariance0] {
                if i < m.len() {
                    m.remove(i);
                }
                for row in m.iter_mut().filter(|r| i < r.len()) {
                    row.remove(i);
                }
            }
        }
        s
    }

    /// `ℓ` of the record with the delay `delay` and the constants at `values`.
    pub fn loglik(&self, delay: f64, values: &[f64]) -> Result<Evaluation> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let s = self.scenario_with(delay, values);
        let v = s.validate()?;
        let grid = Grid::new(self.record.t0, v.run.dt)?;
        let steps = self.record.steps();
        let mut est = v.estimator_on(self.spec.horizon(steps), grid)?;
        let no_signal = self.no_signal(&v.model.obs_b, v.run.dt)?;
        self.consume(est.as_mut(), &v, no_signal)
    }

    /// Run `est` (at step 0) over the record, checking the cancel flag every 1024 steps:
    /// its `ℓ` plus `no_signal`, and the online estimates of `v`'s unknown parameters.
    fn consume(
        &self,
        est: &mut dyn crate::dims::RuntimeFilter,
        v: &crate::scenario::Validated,
        no_signal: f64,
    ) -> Result<Evaluation> {
        for k in 0..self.record.steps() {
            if k.is_multiple_of(1024) {
                self.check_cancel()?;
            }
            est.step(self.record.sample(k))?;
        }
        let n_all = v.model.dim();
        let online = v
            .model
            .parameters
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let i = v.model.n + j;
                (name.clone(), est.m()[i], est.p()[i * n_all + i])
            })
            .collect();
        Ok(Evaluation {
            loglik: est.loglik() + no_signal,
            online,
        })
    }

    /// `Σ_k log N(y_k,O; 0, R_OO / dt)` over the observed components of `y_0 .. y_{K-1}`:
    /// the no-signal density the estimators' `ℓ` is relative to (model.md §9). Added to
    /// it, `ℓ` is the log-density of the samples themselves, comparable between noise
    /// scales (docs/identification.md).
    fn no_signal(&self, obs_b: &DMatrix<f64>, dt: f64) -> Result<f64> {
        let r_dt = obs_b * obs_b.transpose() / dt;
        let m = self.record.m;
        let density = |observed: &[usize], y: &[f64]| -> Result<f64> {
            let r = DMatrix::from_fn(observed.len(), observed.len(), |i, j| {
                r_dt[(observed[i], observed[j])]
            });
            let chol = r.cholesky().ok_or_else(|| Error::NotPositiveDefinite {
                what: "observation.b bᵀ (R)".into(),
            })?;
            let logdet: f64 = chol.l_dirty().diagonal().iter().map(|v| 2.0 * v.ln()).sum();
            let yo = nalgebra::DVector::from_fn(observed.len(), |i, _| y[observed[i]]);
            let quad = yo.dot(&chol.solve(&yo));
            Ok(-0.5 * (quad + logdet + observed.len() as f64 * (2.0 * std::f64::consts::PI).ln()))
        };
        let all: Vec<usize> = (0..m).collect();
        let mut total = 0.0;
        for k in 0..self.record.steps() {
            let y = self.record.sample(k);
            total += if crate::missing::is_complete(y) {
                density(&all, y)?
            } else {
                let observed: Vec<usize> = (0..m).filter(|&i| !y[i].is_nan()).collect();
                if observed.is_empty() {
                    0.0
                } else {
                    density(&observed, y)?
                }
            };
        }
        Ok(total)
    }

    /// The maximum-likelihood estimate of the constants at `delay` (Nelder–Mead from
    /// [`Problem::start`], scales and intensities on the log scale), with standard errors
    /// from the numerical Hessian of `−ℓ` (central differences, step `1e-4 max(|x|, 1)`
    /// in each constant). With no constants, the one evaluation at `delay`.
    pub fn maximise(&self, delay: f64) -> Result<Mle> {
        if self.constants.is_empty() {
            return Ok(Mle::without_constants(self.loglik(delay, &[])?));
        }
        let to_internal = |x: &[f64]| -> Vec<f64> {
            x.iter()
                .zip(&self.constants)
                .map(|(v, c)| if c.positive() { v.ln() } else { *v })
                .collect()
        };
        let to_values = |u: &[f64]| -> Vec<f64> {
            u.iter()
                .zip(&self.constants)
                .map(|(v, c)| if c.positive() { v.exp() } else { *v })
                .collect()
        };
        #[cfg(not(feature = "optimise"))]
        {
            let _ = (to_internal, to_values);
            Err(Error::Invalid {
                what: "fit".into(),
                message: "estimating constants needs the `optimise` feature of tdfilter".into(),
            })
        }
        #[cfg(feature = "optimise")]
        self.nelder_mead(delay, &to_internal(&self.start()), &to_values)
    }

    /// Nelder–Mead from `u0` (internal coordinates), then the observed information.
    #[cfg(feature = "optimise")]
    fn nelder_mead(
        &self,
        delay: f64,
        u0: &[f64],
        to_values: &dyn Fn(&[f64]) -> Vec<f64>,
    ) -> Result<Mle> {
        let u0 = u0.to_vec();
        let cost = Cost {
            problem: self,
            delay,
            to_values,
        };
        let p = u0.len();
        let mut simplex = vec![u0.clone()];
        for i in 0..p {
            let mut v = u0.clone();
            v[i] += if self.constants[i].positive() {
                0.3
            } else {
                0.5 * v[i].abs().max(0.2)
            };
            simplex.push(v);
        }
        let solver = argmin::solver::neldermead::NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(optimiser)?;
        let result = argmin::core::Executor::new(cost, solver)
            .configure(|state| state.max_iters(400 * p as u64))
            .run()
            .map_err(optimiser)?;
        let best = result
            .state()
            .best_param
            .clone()
            .ok_or_else(|| optimiser("no point was evaluated"))?;
        let values = to_values(&best);
        let evaluation = self.loglik(delay, &values)?;
        let (se, correlation) = self.observed_information(delay, &values, evaluation.loglik);
        Ok(Mle {
            values,
            evaluation,
            se,
            correlation,
        })
    }

    /// Standard errors and correlations from `−∇²ℓ` at `x`, or `None` when it is not
    /// positive definite (or an evaluation fails).
    #[cfg(feature = "optimise")]
    fn observed_information(
        &self,
        delay: f64,
        x: &[f64],
        l0: f64,
    ) -> (Option<Vec<f64>>, Option<DMatrix<f64>>) {
        let p = x.len();
        let h: Vec<f64> = x.iter().map(|v| 1e-4 * v.abs().max(1.0)).collect();
        let f = |dx: &[(usize, f64)]| -> Option<f64> {
            let mut y = x.to_vec();
            for &(i, d) in dx {
                y[i] += d;
            }
            self.loglik(delay, &y).ok().map(|e| -e.loglik)
        };
        let mut hess = DMatrix::zeros(p, p);
        for i in 0..p {
            let (Some(a), Some(b)) = (f(&[(i, h[i])]), f(&[(i, -h[i])])) else {
                return (None, None);
            };
            hess[(i, i)] = (a - 2.0 * -l0 + b) / (h[i] * h[i]);
            for j in 0..i {
                let q = [
                    f(&[(i, h[i]), (j, h[j])]),
                    f(&[(i, h[i]), (j, -h[j])]),
                    f(&[(i, -h[i]), (j, h[j])]),
                    f(&[(i, -h[i]), (j, -h[j])]),
                ];
                let [Some(pp), Some(pm), Some(mp), Some(mm)] = q else {
                    return (None, None);
                };
                let v = (pp - pm - mp + mm) / (4.0 * h[i] * h[j]);
                hess[(i, j)] = v;
                hess[(j, i)] = v;
            }
        }
        let Some(chol) = hess.clone().cholesky() else {
            return (None, None);
        };
        let cov = chol.inverse();
        let se: Vec<f64> = (0..p).map(|i| cov[(i, i)].sqrt()).collect();
        let corr = DMatrix::from_fn(p, p, |i, j| cov[(i, j)] / (se[i] * se[j]));
        (Some(se), Some(corr))
    }

    /// The profile over `delays`: at each, the maximum over the constants (or the one
    /// evaluation without constants); a delay whose estimator fails has `ℓ = −∞` and its
    /// error. Candidates run in parallel (rayon) with the `parallel` feature.
    pub fn profile(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        if self.constants.is_empty() && self.spec.estimator.variant().is_some() {
            return self.profile_restarting(delays);
        }
        let one = |&d: &f64| (d, self.maximise(d));
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_iter().map(one).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = delays.iter().map(one).collect();
        Ok(points)
    }
}

impl Problem {
    /// [`Problem::profile`] without constants for a Theorem 1 filter: one filter per
    /// worker, built for the longest candidate and restarted for each
    /// ([`crate::dims::RuntimeFilter::restart_with_delay`]), so that a candidate allocates
    /// no filter storage. Bit-identical to building one per candidate (tested).
    fn profile_restarting(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        let longest = delays.iter().copied().fold(0.0, f64::max);
        let v = self
            .scenario_with(longest.max(self.delay()), &[])
            .validate()?;
        let dt = v.run.dt;
        let grid = Grid::new(self.record.t0, dt)?;
        let steps = self.record.steps();
        let no_signal = self.no_signal(&v.model.obs_b, dt)?;
        let spec = self.spec.horizon(steps);
        let one = |slot: &mut Option<Box<dyn crate::dims::RuntimeFilter>>, &h: &f64| {
            let run = |slot: &mut Option<Box<dyn crate::dims::RuntimeFilter>>| -> Result<Mle> {
                let d = crate::model::delay_steps(h, dt)?;
                let est = match slot {
                    Some(est) => est,
                    None => slot.insert(v.estimator_on(spec, grid)?),
                };
                est.restart_with_delay(&v.prior, d)?;
                self.evaluations.fetch_add(1, Ordering::Relaxed);
                let evaluation = self.consume(est.as_mut(), &v, no_signal)?;
                Ok(Mle::without_constants(evaluation))
            };
            (h, run(slot))
        };
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_iter().map_init(|| None, one).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = {
            let mut slot = None;
            delays.iter().map(|h| one(&mut slot, h)).collect()
        };
        Ok(points)
    }
}

#[cfg(feature = "optimise")]
struct Cost<'a> {
    problem: &'a Problem,
    delay: f64,
    to_values: &'a dyn Fn(&[f64]) -> Vec<f64>,
}

#[cfg(feature = "optimise")]
impl argmin::core::CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        // A point where the estimator fails (diverges, or a scale makes R singular) is
        // infinitely unlikely: the simplex moves away from it.
        Ok(self
            .problem
            .loglik(self.delay, &(self.to_values)(u))
            .map_or(f64::INFINITY, |e| {
                if e.loglik.is_finite() {
                    -e.loglik
                } else {
                    f64::INFINITY
                }
            }))
    }
}

#[cfg(feature = "optimise")]
fn optimiser(e: impl std::fmt::Display) -> Error {
    Error::Invalid {
        what: "fit (the optimiser)".into(),
        message: e.to_string(),
    }
}

/// The candidate delays `lo, lo + step, .., hi` on the grid of step `dt`: each a whole
/// number of steps (model.md §4), `0 < lo <= hi`, at most a million of them.
pub fn candidates(lo: f64, hi: f64, step: f64, dt: f64) -> Result<Vec<f64>> {
    let whole = |v: f64, what: &str| {
        crate::model::delay_steps(v, dt).map_err(|e| Error::Invalid {
            what: format!("delay {what}"),
            message: e.to_string(),
        })
    };
    let (a, b, s) = (whole(lo, "lo")?, whole(hi, "hi")?, whole(step, "step")?);
    if a == 0 || b < a || s == 0 {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "need 0 < lo <= hi and step > 0 (lo = {lo}, hi = {hi}, step = {step})"
            ),
        });
    }
    let count = (b - a) / s + 1;
    if count > 1_000_000 {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!("{count} candidates, more than 1,000,000"),
        });
    }
    Ok((0..count).map(|i| (a + i * s) as f64 * dt).collect())
}

/// The delay estimate from a profile `ℓ(delays)` on an increasing grid (see
/// [`DelayEstimate`]); `None` unless some `ℓ` is finite.
pub fn delay_estimate(delays: &[f64], loglik: &[f64]) -> Option<DelayEstimate> {
    let best = (0..loglik.len())
        .filter(|&i| loglik[i].is_finite())
        .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))?;
    let (mut estimate, mut top) = (delays[best], loglik[best]);
    if best > 0 && best + 1 < delays.len() {
        let (x0, x1, x2) = (delays[best - 1], delays[best], delays[best + 1]);
        let (y0, y1, y2) = (loglik[best - 1], loglik[best], loglik[best + 1]);
        if y0.is_finite() && y2.is_finite() {
            // The vertex of the parabola through the three points (it lies in [x0, x2]).
            let d01 = (y1 - y0) / (x1 - x0);
            let d12 = (y2 - y1) / (x2 - x1);
            let a = (d12 - d01) / (x2 - x0);
            if a < 0.0 {
                let b = d01 - a * (x0 + x1);
                let x = (-b / (2.0 * a)).clamp(x0, x2);
                estimate = x;
                top = y0 + d01 * (x - x0) + a * (x - x0) * (x - x1);
            }
        }
    }
    let cut = top - HALF_CHI2_95;
    let cross = |i: usize, j: usize| {
        // between grid points i (inside) and j (outside): linear in ℓ
        let t = (loglik[i] - cut) / (loglik[i] - loglik[j]);
        delays[i] + t * (delays[j] - delays[i])
    };
    let below = |i: usize| loglik[i] < cut || loglik[i].is_nan();
    let lo = (0..best).rev().find(|&i| below(i)).map(|i| {
        if loglik[i].is_finite() {
            cross(i + 1, i)
        } else {
            delays[i + 1]
        }
    });
    let hi = (best + 1..delays.len()).find(|&i| below(i)).map(|i| {
        if loglik[i].is_finite() {
            cross(i - 1, i)
        } else {
            delays[i - 1]
        }
    });
    let flat = (0..loglik.len()).all(|i| !below(i));
    Some(DelayEstimate {
        estimate,
        loglik: top,
        ci95: (lo, hi),
        flat,
    })
}

/// What `fit` reports (`tdfilter fit`, the Python `Scenario.fit`, the JSON schema of
/// `fit --json`): the profile, the best point's estimates and the warnings that name what
/// the record does not identify.
#[derive(Debug, Clone)]
pub struct Report {
    /// The estimator's name.
    pub estimator: &'static str,
    /// The candidate delays.
    pub delays: Vec<f64>,
    /// `ℓ` at each (`−∞` where the estimator failed).
    pub loglik: Vec<f64>,
    /// The delay estimate (when a range of delays was profiled).
    pub delay: Option<DelayEstimate>,
    /// The names of the fitted constants.
    pub names: Vec<String>,
    /// The estimates at the best candidate.
    pub mle: Mle,
    /// Sentences for what the record does not identify (and failed candidates).
    pub warnings: Vec<String>,
}

impl Problem {
    /// The report of a [`Problem::profile`] over `delays` (`profiled`: a range was asked
    /// for, so a delay estimate is made); an error if the estimator failed everywhere.
    pub fn report(
        &self,
        delays: &[f64],
        points: &[(f64, Result<Mle>)],
        profiled: bool,
    ) -> Result<Report> {
        let mut warnings = Vec::new();
        let loglik: Vec<f64> = points
            .iter()
            .map(|(_, r)| {
                r.as_ref()
                    .map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)
            })
            .collect();
        let failed: Vec<(f64, String)> = points
            .iter()
            .filter_map(|(h, r)| r.as_ref().err().map(|e| (*h, e.to_string())))
            .collect();
        if let Some((h, e)) = failed.first() {
            warnings.push(format!(
                "{} of {} candidate delays: the estimator failed (log-likelihood -inf), first at h = {h}: {e}",
                failed.len(),
                delays.len()
            ));
        }
        let best = (0..loglik.len())
            .filter(|&i| loglik[i].is_finite())
            .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))
            .ok_or_else(|| Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "the estimator failed at every candidate delay: {}",
                    failed.first().map_or("", |f| f.1.as_str())
                ),
            })?;
        let mle = points[best].1.as_ref().map_err(Clone::clone)?.clone();
        let delay = if profiled {
            delay_estimate(delays, &loglik)
        } else {
            None
        };
        if let Some(d) = &delay {
            delay_warnings(d, delays, &mut warnings);
        }
        let names: Vec<String> = self.constants.iter().map(ToString::to_string).collect();
        identifiability_warnings(&names, &mle, points, &delay, &mut warnings);
        Ok(Report {
            estimator: self.spec.estimator.name(),
            delays: delays.to_vec(),
            loglik,
            delay,
            names,
            mle,
            warnings,
        })
    }
}

impl Report {
    /// The JSON object of `fit --json`: `estimator`, `loglik`, `delay` (`estimate`,
    /// `ci95` with `null` for an open end, `grid`, `loglik` with `null` where the estimator
    /// failed) or `null`, `parameters` (`estimate`, `se`, `ci95`, `method`: `"mle"` with
    /// Wald intervals or `"online"` with the filtered mean and standard deviation at `T`),
    /// `evaluations`, `seconds`; and `warnings` when `with_warnings`.
    pub fn to_json(
        &self,
        evaluations: usize,
        seconds: f64,
        with_warnings: bool,
    ) -> serde_json::Value {
        use serde_json::json;
        let mle = &self.mle;
        let mut parameters = serde_json::Map::new();
        for (i, name) in self.names.iter().enumerate() {
            let se = mle.se.as_ref().map(|s| s[i]);
            let x = mle.values[i];
            parameters.insert(
                name.clone(),
                json!({"estimate": x, "se": se, "ci95": se.map(|s| [x - 1.96 * s, x + 1.96 * s]), "method": "mle"}),
            );
        }
        for (name, m, var) in &mle.evaluation.online {
            let sd = var.max(0.0).sqrt();
            parameters.insert(
                name.clone(),
                json!({"estimate": m, "se": sd, "ci95": [m - 1.96 * sd, m + 1.96 * sd], "method": "online"}),
            );
        }
        let mut report = json!({
            "estimator": self.estimator,
            "loglik": mle.evaluation.loglik,
            "delay": self.delay.as_ref().map(|d| json!({
                "estimate": d.estimate,
                "ci95": [d.ci95.0, d.ci95.1],
                "grid": self.delays,
                "loglik": self.loglik.iter().map(|l| l.is_finite().then_some(*l)).collect::<Vec<_>>(),
            })),
            "parameters": parameters,
            "evaluations": evaluations,
            "seconds": seconds,
        });
        if with_warnings {
            report["warnings"] = json!(self.warnings);
        }
        report
    }
}

/// What the profile says plainly: flat, or its interval open at an end of the range.
fn delay_warnings(d: &DelayEstimate, delays: &[f64], warnings: &mut Vec<String>) {
    let (lo, hi) = (delays[0], delays[delays.len() - 1]);
    if d.flat {
        warnings.push(format!(
            "the delay is not identified: the profile is flat within the 95 % likelihood-ratio threshold across {lo}..{hi} (the estimate is only the highest point)"
        ));
        return;
    }
    if d.ci95.0.is_none() {
        warnings.push(format!(
            "the 95 % interval of the delay is open at the lower end of the range ({lo}): it may extend below; widen --delay"
        ));
    }
    if d.ci95.1.is_none() {
        warnings.push(format!(
            "the 95 % interval of the delay is open at the upper end of the range ({hi}): it may extend above; widen --delay"
        ));
    }
}

/// A singular Hessian, correlated constants, and constants (or online estimates) that move
/// with the delay inside its interval: the record cannot separate them.
fn identifiability_warnings(
    names: &[String],
    mle: &Mle,
    points: &[(f64, Result<Mle>)],
    delay: &Option<DelayEstimate>,
    warnings: &mut Vec<String>,
) {
    if !names.is_empty() && mle.se.is_none() {
        warnings.push(format!(
            "the observed information (-Hessian of the log-likelihood) at the optimum is not positive definite: {} not identified by this record (no standard errors)",
            names.join(", ")
        ));
    }
    if let Some(c) = &mle.correlation {
        for i in 0..names.len() {
            for j in 0..i {
                if c[(i, j)].abs() > 0.95 {
                    warnings.push(format!(
                        "{} and {} are correlated {:.3}: the record barely separates them (only a combination is well determined)",
                        names[j], names[i], c[(i, j)]
                    ));
                }
            }
        }
    }
    let Some(d) = delay.as_ref().filter(|d| !d.flat) else {
        return;
    };
    let cut = d.loglik - HALF_CHI2_95;
    let inside: Vec<&Mle> = points
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .filter(|m| m.evaluation.loglik >= cut)
        .collect();
    let mut moves = |name: &str, value: &dyn Fn(&Mle) -> f64, sd: f64| {
        let (lo, hi) = inside
            .iter()
            .map(|m| value(m))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if hi - lo > 2.0 * sd && sd > 0.0 {
            warnings.push(format!(
                "{name} and the delay are confounded: over the delay's 95 % interval the best {name} moves from {lo:.4} to {hi:.4}, more than twice its own uncertainty ({sd:.4}); the record identifies a combination of the two (docs/identification.md)"
            ));
        }
    };
    for (i, name) in names.iter().enumerate() {
        if let Some(se) = &mle.se {
            moves(name, &|m: &Mle| m.values[i], se[i]);
        }
    }
    for (j, (name, _, var)) in mle.evaluation.online.iter().enumerate() {
        moves(
            name,
            &|m: &Mle| m.evaluation.online[j].1,
            var.max(0.0).sqrt(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_profile_gives_its_vertex_and_its_lr_interval() {
        // ℓ(h) = -(h - 1.234)² / (2 · 0.1²): ĥ = 1.234, interval ±1.96 · 0.1.
        let delays: Vec<f64> = (0..41).map(|i| 0.5 + i as f64 * 0.05).collect();
        let l: Vec<f64> = delays
            .iter()
            .map(|h| -(h - 1.234f64).powi(2) / 0.02)
            .collect();
        let e = delay_estimate(&delays, &l).unwrap();
        approx::assert_relative_eq!(e.estimate, 1.234, max_relative = 1e-12);
        let (lo, hi) = (e.ci95.0.unwrap(), e.ci95.1.unwrap());
        assert!(
            (lo - (1.234 - 0.196)).abs() < 2e-3 && (hi - (1.234 + 0.196)).abs() < 2e-3,
            "{lo} {hi}"
        );
        assert!(!e.flat);
        // cut at the range: open-ended, and a flat profile is flat
        let e = delay_estimate(&delays[..16], &l[..16]).unwrap();
        assert_eq!(e.ci95.1, None);
        let e = delay_estimate(&delays, &vec![3.0; delays.len()]).unwrap();
        assert!(e.flat && e.ci95 == (None, None));
    }

    #[test]
    fn a_restarted_filter_gives_the_profile_of_one_built_per_delay_bit_for_bit() {
        let text = include_str!("../../../examples/consistent-h1.toml")
            .replace("horizon = 20.0", "horizon = 4.0");
        let scenario = Scenario::from_toml(&text).unwrap();
        let v = scenario.validate().unwrap();
        let mut rec = crate::run::Recorded::new(v.model.dim(), v.model.obs_dim(), false);
        crate::run::run::<_, _, Error>(
            &mut v.simulation(2).unwrap(),
            &mut [],
            v.run.steps,
            &mut rec,
        )
        .unwrap();
        let mut y: Vec<f64> = (0..rec.len())
            .flat_map(|k| rec.sample_of(k).unwrap().to_vec())
            .collect();
        y[7] = f64::NAN; // and a missing sample
        let record = Record::new(0.0, v.run.dt, 1, y).unwrap();
        for e in [crate::Estimator::GaussianClosure, crate::Estimator::Paper] {
            let p =
                Problem::new(&scenario, record.clone(), EstimatorSpec::new(e, 0), vec![]).unwrap();
            // longest first, then shorter and longer ones again
            let delays = [1.5, 0.5, 1.0, 1.25, 0.75, 1.5];
            let profile = p.profile(&delays).unwrap();
            for (h, r) in &profile {
                let fresh = p.loglik(*h, &[]).unwrap();
                let restarted = r.as_ref().unwrap();
                assert_eq!(restarted.evaluation, fresh, "{e} at h = {h}");
            }
        }
    }

    #[test]
    fn constants_are_named_like_the_scenario() {
        for s in ["theta", "model.b", "observation.b", "theta.intensity"] {
            assert_eq!(s.parse::<Constant>().unwrap().to_string(), s);
        }
    }
}
