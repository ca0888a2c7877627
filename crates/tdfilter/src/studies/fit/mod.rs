//! Identification from a record (docs/identification.md): the log-likelihood of model.md §9
//! as a function of the delay and of constants — the profile over candidate delays with its
//! likelihood-ratio interval, and maximum likelihood for constants with standard errors
//! from the observed information.
//!
//! A model built in code — the paper's example (24)-(26) with `θ = −1`, `h = 0.5` —
//! simulated, then `θ` fitted as a constant at each candidate delay and the delay
//! profiled:
//!
//! ```
//! use tdfilter::estimators::runtime_simulator;
//! use tdfilter::model::{LinearDelaySystem, ParameterModel, extend};
//! use tdfilter::nalgebra::{DMatrix, DVector};
//! use tdfilter::run::{Record, Simulation, run};
//! use tdfilter::studies::fit::{FittedConstant, Problem, candidates, delay_estimate};
//! use tdfilter::{Estimator, EstimatorSpec, Grid, Prior, Truth};
//!
//! let system = LinearDelaySystem::paper_example(0.5);
//! let ext = extend(&system)?;
//! let grid = Grid::new(0.0, 0.05)?;
//! let z0 = DVector::from_vec(vec![0.0, 0.0, -1.0]); // x1, x2, θ
//! let truth = Truth::new(z0.clone(), z0, ext.noise_rows(ParameterModel::Constant))?;
//! let samples = 1000;
//! let sim = runtime_simulator(&ext, &truth, grid, 7, Some(samples))?;
//! let mut record = Record::recording(grid, 3, 1, false);
//! run::<_, _, tdfilter::Error>(&mut Simulation::new(sim, 3, 1), &mut [], samples - 1, &mut record)?;
//!
//! // the prior over z = [x1, x2, θ]; θ's entry is where the optimiser starts
//! let prior = Prior::gaussian(DVector::zeros(3), DMatrix::identity(3, 3))?;
//! let spec = EstimatorSpec::new(Estimator::GaussianClosure, 0);
//! let theta = FittedConstant::Parameter("theta".into());
//! let problem = Problem::new(system, prior, record, spec, vec![theta])?;
//! let delays = candidates(0.3, 0.7, 0.05, grid.dt())?;
//! let profile = problem.profile(&delays)?;
//! let loglik: Vec<f64> = profile.iter().map(|(_, r)| r.as_ref().map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)).collect();
//! let h = delay_estimate(&delays, &loglik).expect("a finite profile");
//! assert!((0.3..=0.7).contains(&h.estimate));
//! // θ at the best candidate, with its 95 % interval from the observed information
//! let best = delays.iter().position(|&d| d == h.grid_best.0).unwrap();
//! let mle = profile[best].1.as_ref().unwrap();
//! let (lo, hi) = mle.ci95[0].expect("an interior optimum has an interval");
//! assert!(lo < mle.values[0] && mle.values[0] < hi);
//! println!("h = {} (95 % {:?}), θ = {} [{lo}, {hi}]", h.estimate, h.ci95, mle.values[0]);
//! # Ok::<(), tdfilter::Error>(())
//! ```
//!
//! The same from a TOML scenario, for the delay alone:
//!
//! ```
//! use tdfilter::run::Record;
//! use tdfilter::studies::fit::Problem;
//! use tdfilter::io::scenario::Scenario;
//! use tdfilter::{Estimator, EstimatorSpec};
//!
//! let text = include_str!("../../../../../examples/consistent-h1.toml").replace("horizon = 20.0", "horizon = 5.0");
//! let scenario = Scenario::from_toml(&text)?;
//! let v = scenario.validate()?;
//! // a record simulated with h = 1
//! let record = Record::simulated(&v, 3)?;
//! let problem = Problem::from_case(&v, record, EstimatorSpec::new(Estimator::GaussianClosure, 0), vec![])?;
//! let delays: Vec<f64> = (1..=20).map(|i| i as f64 * 0.1).collect();
//! let profile = problem.profile(&delays)?;
//! assert_eq!(profile.len(), 20);
//! # Ok::<(), tdfilter::Error>(())
//! ```

use crate::case::Validated;
use crate::error::{Error, Num, Result, Time};
use crate::estimators::{Estimator, EstimatorSpec};
use crate::estimators::{RuntimeFilter, runtime_estimator};
use crate::model::{Entry, ExtendedModel, LinearDelaySystem, NameRole, Prior, extend};
use crate::run::Record;
use nalgebra::DMatrix;
use nalgebra::Dyn;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The largest standard error of a scale or an intensity on the log scale that is still an
/// interval (a factor `e^{±1.96·5} ≈ 1.8·10⁴` either way); beyond it the constant runs to
/// a bound of its own ([`Mle::boundary`]).
pub const MAX_LOG_SE: f64 = 5.0;

/// The LR threshold of a 95 % interval for one quantity: `χ²₁(0.95) / 2 = 3.84 / 2`.
pub const HALF_CHI2_95: f64 = 3.841_458_820_694_124 / 2.0;

/// A quantity estimated as a constant by maximum likelihood (`--fit NAME`).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum FittedConstant {
    /// An unknown parameter of the scenario, taken out of the extended state.
    Parameter(String),
    /// A scale `s` of `model.b` (`b -> s b`), `"model.b"`.
    ModelNoise,
    /// A scale of `observation.b`, `"observation.b"`.
    ObservationNoise,
    /// The intensity of a parameter's model in the filter, `"NAME.intensity"`.
    Intensity(String),
}

impl std::str::FromStr for FittedConstant {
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

impl std::fmt::Display for FittedConstant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Parameter(n) => f.write_str(n),
            Self::ModelNoise => f.write_str("model.b"),
            Self::ObservationNoise => f.write_str("observation.b"),
            Self::Intensity(n) => write!(f, "{n}.intensity"),
        }
    }
}

/// What `--fit` can name for `system` whose extended state holds `parameters`: each name
/// (with where it stands), the noise scales, each parameter's intensity — one line each,
/// as `tdfilter fit --list` prints them.
pub fn fittable(system: &LinearDelaySystem) -> Result<Vec<(String, String)>> {
    let parameters = extend(system)?.parameters;
    let mut out = Vec::new();
    for (name, role) in system.names() {
        let places = system.places(&name).join(", ");
        let what = match role {
            NameRole::Parameter if parameters.contains(&name) => format!(
                "a parameter of the extended state (in {places}): estimated online unless fitted as a constant"
            ),
            NameRole::Parameter => format!("a constant in {places} (it has a value)"),
            NameRole::Coefficient => {
                format!("a constant coefficient in {places}: fitted by maximum likelihood")
            }
            NameRole::NoiseFactor => format!(
                "a noise factor entry in {places} (fitted on the log scale: its sign is not identified)"
            ),
        };
        out.push((name, what));
    }
    fn has_name<'a>(mut entries: impl Iterator<Item = &'a Entry>) -> bool {
        entries.any(|e| matches!(e, Entry::Unknown(_)))
    }
    if !has_name(system.state.b.iter().flatten()) {
        out.push((
            "model.b".into(),
            "a common scale s of the state noise factor (b -> s b): a multiplier, not the noise"
                .into(),
        ));
    }
    let obs = &system.observation;
    if !has_name(obs.b.iter().flatten().chain(&obs.noise_std)) {
        out.push(("observation.b".into(), "a common scale s of the observation noise (b -> s b, noise_std -> s noise_std): a multiplier, not the noise".into()));
    }
    for p in &parameters {
        out.push((
            format!("{p}.intensity"),
            format!("the intensity q of {p}'s model dθ = sqrt(q) dW3 in the filter"),
        ));
    }
    Ok(out)
}

/// The estimator `fit` runs (docs/identification.md, "Which estimator"): `spec` where an
/// estimator was named (`--estimator`, `estimator=`, or the scenario's `[filter] variant`:
/// `named`), else the `ekf` where its likelihood is the exact one — the model linear in
/// the state once `constants` are fitted, nothing left to estimate online (model.md §8) —
/// and its memory at the longest state delay it will run with, `longest`, fits
/// `spec.max_memory` (its augmented covariance grows with the square of the delay); else
/// `spec`, whose likelihood [`Problem::report`] then warns is approximate.
pub fn fit_spec(
    spec: EstimatorSpec,
    named: bool,
    system: &LinearDelaySystem,
    constants: &[FittedConstant],
    dt: f64,
    longest: f64,
) -> Result<EstimatorSpec> {
    if named || spec.estimator == Estimator::Ekf {
        return Ok(spec);
    }
    let ext = extend(system)?;
    if !online_parameters(&ext.parameters, constants).is_empty() {
        return Ok(spec);
    }
    let ekf = EstimatorSpec {
        estimator: Estimator::Ekf,
        ..spec
    };
    let d = crate::model::delay_steps(longest.max(system.state.delay), dt).unwrap_or(usize::MAX);
    let bytes = ekf.memory_bytes(ext.dim(), ext.obs_dim(), d, ext.delayed_components());
    Ok(if bytes <= u128::from(spec.max_memory) {
        ekf
    } else {
        spec
    })
}

/// The parameters of the extended state that `constants` leave in it: estimated online.
fn online_parameters<'a>(parameters: &'a [String], constants: &[FittedConstant]) -> Vec<&'a str> {
    parameters
        .iter()
        .filter(|p| !constants.contains(&FittedConstant::Parameter((*p).clone())))
        .map(String::as_str)
        .collect()
}

fn fittable_list(system: &LinearDelaySystem) -> String {
    match fittable(system) {
        Ok(list) => list
            .into_iter()
            .map(|(n, _)| n)
            .collect::<Vec<_>>()
            .join(", "),
        Err(_) => "(the system does not extend)".into(),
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
    /// The samples, from the first, whose log-density is left out (the diffuse start's
    /// burn-in, model.md §2); 0 otherwise.
    pub burn_in: usize,
    /// For a filter with a cross-covariance `P(t, t-h)` (Theorem 1's): the largest
    /// `|Ptd_ij| / sqrt(P_ii P_jj(t-h))` at the end of the record, which no Gaussian law
    /// puts above 1 ([`crate::estimators::diagnostics::covariance_diagnostics`]).
    pub ptd_bound_ratio: Option<f64>,
}

/// The maximum-likelihood estimate of the constants at one delay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mle {
    /// The estimates, in the order of [`Problem::constants`].
    pub values: Vec<f64>,
    /// `ℓ` there.
    pub evaluation: Evaluation,
    /// Per constant, its standard error from the observed information (the inverse of
    /// `−∇²ℓ` in the optimiser's coordinates: the value, or its logarithm for a scale or
    /// an intensity, mapped back by the delta method); `None` where it has none: the
    /// constant is at a [`Mle::boundary`], the likelihood is flat in it, the Hessian of the
    /// others is not positive definite, or the objective is a Monte Carlo estimate
    /// ([`Mle::noisy`]).
    pub se: Vec<Option<f64>>,
    /// Per constant, its 95 % Wald interval, on the optimiser's coordinates (so a scale's
    /// interval is `exp(ln s ± 1.96 se)`, always positive); `None` with [`Mle::se`].
    pub ci95: Vec<Option<(f64, f64)>>,
    /// The correlations of the constants that have a standard error (NaN elsewhere).
    pub correlation: Option<DMatrix<f64>>,
    /// Per constant, the constraint it stands against where the optimum lies on the edge
    /// of the region the estimator accepts (a perturbation of it is refused or diverges),
    /// or where a scale or an intensity runs to its bound `0`.
    pub boundary: Vec<Option<String>>,
    /// Whether the likelihood is a Monte Carlo estimate (the particle filter), whose
    /// curvature says nothing about the uncertainty: no standard errors.
    pub noisy: bool,
    /// The likelihood evaluations refused or diverged during the optimisation, and the
    /// first refusal's message.
    pub refused: (usize, Option<String>),
}

impl Mle {
    /// The "estimate" when nothing is fitted: the one evaluation.
    fn without_constants(evaluation: Evaluation) -> Self {
        Self {
            values: vec![],
            evaluation,
            se: vec![],
            ci95: vec![],
            correlation: Some(DMatrix::zeros(0, 0)),
            boundary: vec![],
            noisy: false,
            refused: (0, None),
        }
    }
}

/// What the profile over delays says about the delay.
///
/// By construction `ci95` contains `estimate` (an open end stands for the end of the
/// range) and `estimate` lies on `[grid_best − step, grid_best + step]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayEstimate {
    /// `ĥ`: the best grid point, refined to the vertex of the parabola through it and its
    /// two neighbours only where the grid resolves the peak (both neighbours within the
    /// threshold of the vertex, [`DelayEstimate::refined`]); otherwise the best grid point.
    pub estimate: f64,
    /// The reference level of the interval: `ℓ` of the vertex where refined, else of the
    /// best grid point.
    pub loglik: f64,
    /// The best evaluated candidate and its `ℓ`.
    pub grid_best: (f64, f64),
    /// Whether `estimate` is the parabola's vertex rather than a grid point.
    pub refined: bool,
    /// The 95 % likelihood-ratio interval `{h : 2 (ℓ_ref − ℓ(h)) <= 3.84}` (`ℓ_ref` =
    /// [`DelayEstimate::loglik`]), each end interpolated linearly between the last
    /// candidate inside and the first outside; `None` where it reaches the end of the range.
    pub ci95: (Option<f64>, Option<f64>),
    /// Whether the whole range lies within the threshold: the record does not identify
    /// the delay there.
    pub flat: bool,
    /// Whether the grid is too coarse to locate the peak: no neighbour of the best
    /// candidate lies within the threshold, so the interval holds one candidate only (a
    /// dead time's then reaches the neighbours, [`dead_time_estimate`]).
    pub coarse: bool,
}

/// The most candidates a profile takes: on each axis, and the pairs of a joint profile.
pub const MAX_CANDIDATES: usize = 1_000_000;

/// What a [`Problem`] has done so far.
#[derive(Debug, Default)]
struct Counters {
    evaluations: AtomicUsize,
    candidates: AtomicUsize,
}

/// `ℓ` as a function of the delay and of the constants, for one model and record.
#[derive(Debug)]
pub struct Problem {
    system: LinearDelaySystem,
    prior: Prior<Dyn>,
    /// The prior without the components of the parameters fitted as constants: the
    /// marginal over what stays in the extended state.
    online_prior: Prior<Dyn>,
    record: Record,
    spec: EstimatorSpec,
    constants: Vec<FittedConstant>,
    /// Whether each constant is fitted on the log scale (a scale, an intensity, a name
    /// standing only in noise factors: its sign is not identified).
    #[cfg_attr(not(feature = "optimise"), allow(dead_code))]
    positive: Vec<bool>,
    /// The system's unknown parameters, in the extended state's order, and `n`.
    parameters: Vec<String>,
    n: usize,
    /// Likelihood evaluations and candidates finished so far: shared with the problems
    /// made from this one (a joint profile's rows, the model without the delayed term),
    /// so that they count in its totals and its progress.
    counters: std::sync::Arc<Counters>,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Whether "the delay" of the profile is the input's dead time `τ` (model.md §12)
    /// rather than the state delay `h`.
    input_delay: bool,
}

impl Problem {
    /// The likelihood of `record` under `system` (the user's linear delay system, model.md
    /// §3) with the filter's `prior` over the extended state `z = [x, θ]`, run by `spec`'s
    /// estimator on the record's grid, as a function of the delay and of `constants`:
    /// every constant must name something in the system (an unknown parameter, a noise
    /// scale), the prior must be over the extended state and the samples of the length
    /// the observation gives.
    pub fn new(
        system: LinearDelaySystem,
        prior: Prior<Dyn>,
        record: Record,
        spec: EstimatorSpec,
        constants: Vec<FittedConstant>,
    ) -> Result<Self> {
        let ext = extend(&system)?;
        prior.check_dim(ext.dim())?;
        if record.obs_dim() != ext.obs_dim() {
            return Err(Error::Length {
                what: "record (its samples against observation.a's rows)".into(),
                expected: ext.obs_dim(),
                found: record.obs_dim(),
            });
        }
        let parameters = ext.parameters.clone();
        for (i, c) in constants.iter().enumerate() {
            if constants[..i].contains(c) {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!("`{c}` is named twice"),
                });
            }
            let names = system.names();
            let unknown = |message: String| Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "`{c}`: {message} (what can be fitted: {})",
                    fittable_list(&system)
                ),
            };
            match c {
                FittedConstant::Parameter(name) if !names.iter().any(|(n, _)| n == name) => {
                    return Err(unknown(format!("the scenario has no name `{name}`")));
                }
                FittedConstant::Intensity(name) if !parameters.contains(name) => {
                    return Err(unknown(format!(
                        "`{name}` is not a parameter of the extended state, so it has no intensity"
                    )));
                }
                FittedConstant::ModelNoise
                    if system
                        .state
                        .b
                        .iter()
                        .flatten()
                        .any(|e| matches!(e, Entry::Unknown(_))) =>
                {
                    return Err(unknown(
                        "model.b has names: fit them, not a common scale".into(),
                    ));
                }
                FittedConstant::ObservationNoise
                    if system
                        .observation
                        .b
                        .iter()
                        .flatten()
                        .chain(&system.observation.noise_std)
                        .any(|e| matches!(e, Entry::Unknown(_))) =>
                {
                    return Err(unknown(
                        "the observation noise has names: fit them, not a common scale".into(),
                    ));
                }
                _ => {}
            }
            if let FittedConstant::Intensity(name) = c
                && constants.contains(&FittedConstant::Parameter(name.clone()))
            {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!(
                        "`{c}`: {name} is fitted as a constant, so it has no intensity"
                    ),
                });
            }
        }
        let n = ext.n;
        let fitted: Vec<usize> = constants
            .iter()
            .filter_map(|c| match c {
                FittedConstant::Parameter(name) => {
                    parameters.iter().position(|p| p == name).map(|j| n + j)
                }
                _ => None,
            })
            .collect();
        let keep: Vec<usize> = (0..ext.dim()).filter(|i| !fitted.contains(i)).collect();
        let online_prior = prior.marginal(&keep);
        let roles = system.names();
        let positive = constants
            .iter()
            .map(|c| match c {
                FittedConstant::Parameter(name) => roles
                    .iter()
                    .any(|(n, r)| n == name && *r == NameRole::NoiseFactor),
                _ => true,
            })
            .collect();
        Ok(Self {
            system,
            prior,
            online_prior,
            record,
            spec,
            constants,
            positive,
            parameters,
            n,
            counters: std::sync::Arc::default(),
            cancel: None,
            input_delay: false,
        })
    }

    /// [`Problem::new`] for a validated case's system and prior; the record must lie on
    /// the case's grid spacing.
    pub fn from_case(
        v: &Validated,
        record: Record,
        spec: EstimatorSpec,
        constants: Vec<FittedConstant>,
    ) -> Result<Self> {
        if ((record.dt() - v.run.dt) / v.run.dt).abs() > 1e-9 {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "its dt = {} is not the scenario's run.dt = {}",
                    record.dt(),
                    v.run.dt
                ),
            });
        }
        Self::new(v.system.clone(), v.prior.clone(), record, spec, constants)
    }

    /// Stop (with [`Error::Cancelled`]) soon after `flag` is set, e.g. by an interrupt.
    pub fn cancel_on(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// [`Error::Cancelled`] once the cancel flag is set.
    fn check_cancel(&self) -> Result<()> {
        crate::run::Cancellable::new(self.cancel.as_deref()).check()
    }

    /// The fitted constants.
    pub fn constants(&self) -> &[FittedConstant] {
        &self.constants
    }

    /// The likelihood evaluations so far (each one run of the estimator over the record).
    pub fn evaluations(&self) -> usize {
        self.counters.evaluations.load(Ordering::Relaxed)
    }

    /// The candidates (delays, pairs of a joint profile) whose maximum is done so far: the
    /// progress of [`Problem::profile`] and [`Problem::joint_profile`].
    pub fn candidates_done(&self) -> usize {
        self.counters.candidates.load(Ordering::Relaxed)
    }

    /// The same problem profiling the known input's dead time `τ` (model.md §12) instead
    /// of the state delay: every "delay" of [`Problem::profile`], [`Problem::loglik`] and
    /// the report is then `τ`. An error unless the model has a delayed input term.
    pub fn profiling_input_delay(mut self) -> Result<Self> {
        if self.system.state.bu_delay.is_empty() {
            return Err(Error::Invalid {
                what: "--input-delay".into(),
                message: "the model has no delayed input term (bu_delay, model.md §12)".into(),
            });
        }
        self.input_delay = true;
        Ok(self)
    }

    /// Whether the profiled delay is the input's dead time.
    pub fn profiles_input_delay(&self) -> bool {
        self.input_delay
    }

    /// Whether the record's input is the same at every row (then it excites nothing and
    /// its dead time is not identified).
    fn constant_input(&self) -> bool {
        let r = &self.record;
        r.inputs() > 0 && (1..r.steps()).all(|k| r.input(k) == r.input(0))
    }

    /// The system's delay (the input's dead time when that is profiled).
    pub fn delay(&self) -> f64 {
        if self.input_delay {
            self.system.state.input_delay.unwrap_or(0.0)
        } else {
            self.system.state.delay
        }
    }

    /// Where the optimiser starts: a parameter at its prior mean, a scale at 1, an intensity
    /// at the system's value (1 unless given).
    pub fn start(&self) -> Vec<f64> {
        self.constants
            .iter()
            .map(|c| match c {
                FittedConstant::Parameter(name) => match self.system.values.get(name) {
                    Some(&v) => v,
                    None => self.prior.m0()[self.n + self.index(name)],
                },
                FittedConstant::ModelNoise | FittedConstant::ObservationNoise => 1.0,
                FittedConstant::Intensity(name) => {
                    self.system.intensities.get(name).copied().unwrap_or(1.0)
                }
            })
            .collect()
    }

    fn index(&self, name: &str) -> usize {
        self.parameters.iter().position(|p| p == name).unwrap_or(0)
    }

    /// The system with `delay` and the constants at `values`: a parameter fitted as a
    /// constant is a known entry (and leaves the extended state), a noise scale multiplies
    /// its factor, an intensity replaces the parameter's.
    pub fn system_with(&self, delay: f64, values: &[f64]) -> LinearDelaySystem {
        let mut s = self.system.clone();
        if self.input_delay {
            s.state.input_delay = Some(delay);
        } else {
            s.state.delay = delay;
        }
        let scale = |entries: &mut dyn Iterator<Item = &mut Entry>, v: f64| {
            for e in entries {
                if let Entry::Known(b) = e {
                    *b *= v;
                }
            }
        };
        for (c, &v) in self.constants.iter().zip(values) {
            match c {
                FittedConstant::Parameter(name) => s = s.with_constant(name, v),
                FittedConstant::ModelNoise => scale(&mut s.state.b.iter_mut().flatten(), v),
                FittedConstant::ObservationNoise => {
                    let obs = &mut s.observation;
                    scale(&mut obs.b.iter_mut().flatten().chain(&mut obs.noise_std), v)
                }
                FittedConstant::Intensity(name) => {
                    s.intensities.insert(name.clone(), v);
                }
            }
        }
        s
    }

    /// The same problem for the model without the delayed term (`a_delay = 0`, model.md
    /// §9 "Model choice"): the names that stood only there leave the fitted constants and
    /// the extended state (the prior's marginal over what stays). Its maximum against this
    /// one's is the likelihood-ratio test of the delay.
    pub fn without_delayed_term(&self) -> Result<Self> {
        let mut system = self.system.clone();
        for e in system.state.a_delay.iter_mut().flatten() {
            *e = Entry::Known(0.0);
        }
        let names: Vec<String> = system.names().into_iter().map(|(n, _)| n).collect();
        system.values.retain(|n, _| names.contains(n));
        system.intensities.retain(|n, _| names.contains(n));
        let remaining = extend(&system)?.parameters;
        let keep: Vec<usize> = (0..self.n)
            .chain(
                self.parameters
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| remaining.contains(p))
                    .map(|(j, _)| self.n + j),
            )
            .collect();
        let constants = self
            .constants
            .iter()
            .filter(|c| match c {
                FittedConstant::Parameter(n) => names.contains(n),
                FittedConstant::Intensity(n) => remaining.contains(n),
                _ => true,
            })
            .cloned()
            .collect();
        let mut problem = Self::new(
            system,
            self.prior.marginal(&keep),
            self.record.clone(),
            self.spec,
            constants,
        )?;
        problem.cancel = self.cancel.clone();
        problem.counters = self.counters.clone();
        // a profile of the input's dead time profiles it in the null model too
        problem.input_delay = self.input_delay;
        Ok(problem)
    }

    /// The forecast `steps` steps past the record with the delay `delay` and the
    /// constants at `values`, kept ([`crate::studies::predictive::forecast`]: refused
    /// above the memory limit).
    pub fn forecast(
        &self,
        delay: f64,
        values: &[f64],
        steps: usize,
    ) -> Result<crate::studies::predictive::Forecast> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::forecast(
            &ext,
            &self.online_prior,
            self.spec,
            &self.record,
            steps,
            self.cancel.as_deref(),
        )
    }

    /// The same forecast streamed to `each`, prediction by prediction, in flat memory
    /// ([`crate::studies::predictive::forecast_each`]); the names of the state's
    /// components are [`Problem::state_names`].
    pub fn forecast_each(
        &self,
        delay: f64,
        values: &[f64],
        steps: usize,
        each: impl FnMut(&crate::studies::predictive::Prediction) -> Result<()>,
    ) -> Result<()> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::forecast_each(
            &ext,
            &self.online_prior,
            self.spec,
            &self.record,
            steps,
            self.cancel.as_deref(),
            each,
        )
    }

    /// The names of the extended state's components with the constants fitted (`x1 ..
    /// xn`, then the parameters left in it): a forecast's columns.
    pub fn state_names(&self) -> Result<Vec<String>> {
        let values = self.start();
        Ok(self.extended(self.delay(), &values)?.state_names())
    }

    /// The extended model (Theorem 2's construction) of [`Problem::system_with`]: what each
    /// evaluation, forecast and residual check runs on.
    fn extended(&self, delay: f64, values: &[f64]) -> Result<ExtendedModel> {
        extend(&self.system_with(delay, values))
    }

    /// The normalised innovations of the record and their checks with the delay `delay`
    /// and the constants at `values` ([`crate::studies::predictive::residuals`]).
    #[cfg(feature = "optimise")]
    pub fn residuals(
        &self,
        delay: f64,
        values: &[f64],
        lags: Option<usize>,
    ) -> Result<crate::studies::predictive::Residuals> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::residuals(
            &ext,
            &self.online_prior,
            self.spec,
            &self.record,
            lags,
        )
    }

    /// `ℓ` of the record with the delay `delay` and the constants at `values`.
    pub fn loglik(&self, delay: f64, values: &[f64]) -> Result<Evaluation> {
        self.check_cancel()?;
        self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
        let ext = self.extended(delay, values)?;
        let spec = self.spec.horizon(self.record.steps());
        let mut est = [runtime_estimator(
            &ext,
            &self.online_prior,
            self.record.grid(),
            spec,
        )?];
        self.consume(&mut est, &ext)
    }

    /// Run `est` (at step 0) over the record through the run layer, checking the cancel
    /// flag at every row: its `ℓ` plus `no_signal`, and the online estimates of `ext`'s
    /// unknown parameters.
    fn consume(
        &self,
        estimator: &mut [Box<dyn RuntimeFilter>],
        ext: &ExtendedModel,
    ) -> Result<Evaluation> {
        let mut sink = crate::run::Cancellable::new(self.cancel.as_deref());
        let outcome = crate::run::run::<_, _, Error>(
            &mut &self.record,
            estimator,
            self.record.steps(),
            &mut sink,
        )?;
        if let Some(Some(failure)) = outcome.failures.into_iter().next() {
            return Err(failure.error);
        }
        let est = estimator.first().ok_or_else(|| Error::Invalid {
            what: "fit".into(),
            message: "no estimator to run".into(),
        })?;
        let burn = est.loglik_burn_rows();
        let no_signal = self.no_signal(&ext.obs_b, self.record.dt(), burn)?;
        let n_all = ext.dim();
        let online = ext
            .parameters
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let i = ext.n + j;
                (name.clone(), est.m()[i], est.p()[i * n_all + i])
            })
            .collect();
        let ptd_bound_ratio = est.ptd().map(|ptd| {
            crate::estimators::diagnostics::covariance_diagnostics(
                n_all,
                est.p(),
                Some(ptd),
                est.p_delayed(),
            )
            .ptd_bound_ratio
        });
        let evaluation = Evaluation {
            loglik: est.loglik() + no_signal,
            burn_in: burn,
            online,
            ptd_bound_ratio,
        };
        Ok(evaluation)
    }

    /// `Σ_k log N(y_k,O; 0, R_OO / dt)` over the observed components of `y_0 .. y_{R-1}`:
    /// the no-signal density the estimators' `ℓ` is relative to (model.md §9). Added to
    /// it, `ℓ` is the log-density of the samples themselves, comparable between noise
    /// scales (docs/identification.md).
    fn no_signal(&self, obs_b: &DMatrix<f64>, dt: f64, burn: usize) -> Result<f64> {
        let r_dt = obs_b * obs_b.transpose() / dt;
        let m = self.record.obs_dim();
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
        for y in self.record.samples().skip(burn) {
            total += if crate::estimators::is_complete(y) {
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
    /// from the numerical Hessian of `−ℓ` in those coordinates (central differences, step
    /// `1e-4 max(|u|, 1)` in each coordinate `u`). With no constants, the one evaluation
    /// at `delay`.
    pub fn maximise(&self, delay: f64) -> Result<Mle> {
        self.maximise_from(delay, None)
    }

    /// [`Problem::maximise`] with the optimiser started at `start` (the constants' values,
    /// a neighbouring delay's optimum) instead of [`Problem::start`].
    pub fn maximise_from(&self, delay: f64, start: Option<&[f64]>) -> Result<Mle> {
        if self.constants.is_empty() {
            return Ok(Mle::without_constants(self.loglik(delay, &[])?));
        }
        #[cfg(not(feature = "optimise"))]
        {
            let _ = start; // where the optimiser would start
            Err(Error::Invalid {
                what: "fit".into(),
                message: "estimating constants needs the `optimise` feature of tdfilter".into(),
            })
        }
        #[cfg(feature = "optimise")]
        {
            // from a neighbour's optimum the simplex starts a tenth the size
            let (start, scale) = match start {
                Some(v) if v.len() == self.constants.len() => (v.to_vec(), 0.1),
                _ => (self.start(), 1.0),
            };
            self.nelder_mead(delay, &self.to_internal(&start), scale)
        }
    }

    /// The optimiser's coordinates `u` of constants `x`: `ln x` for a scale or an intensity.
    #[cfg(feature = "optimise")]
    fn to_internal(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.positive)
            .map(|(v, &positive)| if positive { v.ln() } else { *v })
            .collect()
    }

    /// The constants at the optimiser's coordinates `u`.
    #[cfg(feature = "optimise")]
    fn to_values(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(&self.positive)
            .map(|(v, &positive)| if positive { v.exp() } else { *v })
            .collect()
    }

    /// `−ℓ` at the optimiser's coordinates `u`, or why the estimator refused the point (a
    /// divergence, an infinite `ℓ` included, or a refused scale): the optimiser's
    /// objective and the Hessian's.
    #[cfg(feature = "optimise")]
    fn neg_loglik(&self, delay: f64, u: &[f64]) -> Result<f64> {
        self.loglik(delay, &self.to_values(u)).map(|e| -e.loglik)
    }

    /// Nelder–Mead from `u0` (internal coordinates), its first simplex's edges `scale`
    /// times the default, then the observed information.
    #[cfg(feature = "optimise")]
    fn nelder_mead(&self, delay: f64, u0: &[f64], scale: f64) -> Result<Mle> {
        let u0 = u0.to_vec();
        let cost = Cost {
            problem: self,
            delay,
            refused: AtomicUsize::new(0),
            first_refusal: std::sync::Mutex::new(None),
        };
        let p = u0.len();
        let mut simplex = vec![u0.clone()];
        for i in 0..p {
            let mut v = u0.clone();
            v[i] += scale
                * if self.positive[i] {
                    0.3
                } else {
                    0.5 * v[i].abs().max(0.2)
                };
            simplex.push(v);
        }
        let solver = argmin::solver::neldermead::NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(optimiser)?;
        let result = argmin::core::Executor::new(&cost, solver)
            .configure(|state| state.max_iters(400 * p as u64))
            .run()
            .map_err(|e| {
                if self.check_cancel().is_err() {
                    Error::Cancelled
                } else {
                    optimiser(e)
                }
            })?;
        let best = result
            .state()
            .best_param
            .clone()
            .ok_or_else(|| optimiser("no point was evaluated"))?;
        let values = self.to_values(&best);
        let evaluation = self.loglik(delay, &values)?;
        let refused = (
            cost.refused.load(Ordering::Relaxed),
            cost.first_refusal.lock().ok().and_then(|g| g.clone()),
        );
        let mle = self.observed_information(delay, &best, values, evaluation, refused);
        // an interrupt during the Hessian's evaluations is not a boundary
        self.check_cancel()?;
        Ok(mle)
    }

    /// The standard errors, intervals, correlations and boundaries at the optimum `u`
    /// (internal coordinates) from the Hessian of `−ℓ` there.
    #[cfg(feature = "optimise")]
    fn observed_information(
        &self,
        delay: f64,
        u: &[f64],
        values: Vec<f64>,
        evaluation: Evaluation,
        refused: (usize, Option<String>),
    ) -> Mle {
        let p = u.len();
        let l0 = evaluation.loglik;
        let h: Vec<f64> = u.iter().map(|v| 1e-4 * v.abs().max(1.0)).collect();
        // −ℓ at u + Σ dx, or the estimator's refusal.
        let f = |dx: &[(usize, f64)]| -> Result<f64> {
            let mut y = u.to_vec();
            for &(i, d) in dx {
                y[i] += d;
            }
            self.neg_loglik(delay, &y)
        };
        let start = self.start();
        let mut boundary: Vec<Option<String>> = vec![None; p];
        let mut hess = DMatrix::from_element(p, p, f64::NAN);
        for i in 0..p {
            if self.positive[i] && values[i] < 1e-8 * start[i].abs().max(1e-300) {
                boundary[i] = Some(format!(
                    "its lower bound 0 (the estimate {} is effectively zero)",
                    Num(values[i])
                ));
                continue;
            }
            match (f(&[(i, h[i])]), f(&[(i, -h[i])])) {
                (Ok(a), Ok(b)) => hess[(i, i)] = (a - 2.0 * -l0 + b) / (h[i] * h[i]),
                (Err(e), _) | (_, Err(e)) => {
                    boundary[i] = Some(format!(
                        "the edge of what the estimator accepts, which refuses a small step from it: {e} (change the prior, dt or the estimator to move the edge)"
                    ))
                }
            }
        }
        // The constants with an interior curvature.
        let free: Vec<usize> = (0..p)
            .filter(|&i| boundary[i].is_none() && hess[(i, i)] > 0.0)
            .collect();
        let mut complete = true;
        for (a, &i) in free.iter().enumerate() {
            for &j in &free[..a] {
                let q = [
                    f(&[(i, h[i]), (j, h[j])]),
                    f(&[(i, h[i]), (j, -h[j])]),
                    f(&[(i, -h[i]), (j, h[j])]),
                    f(&[(i, -h[i]), (j, -h[j])]),
                ];
                if let [Ok(pp), Ok(pm), Ok(mp), Ok(mm)] = q {
                    let v = (pp - pm - mp + mm) / (4.0 * h[i] * h[j]);
                    hess[(i, j)] = v;
                    hess[(j, i)] = v;
                } else {
                    complete = false;
                }
            }
        }
        let noisy = self.spec.estimator == crate::estimators::Estimator::Pf;
        let mut se = vec![None; p];
        let mut ci95 = vec![None; p];
        let mut correlation = None;
        let mut free = free;
        // Twice at most: a scale or an intensity whose log-scale error is beyond
        // `MAX_LOG_SE` (its interval would span more than a factor e^{±9.8}) runs to a
        // bound of its own, 0 or ∞; it is moved to the boundaries and the others' errors
        // are taken without it.
        for _ in 0..2 {
            let sub = DMatrix::from_fn(free.len(), free.len(), |a, b| hess[(free[a], free[b])]);
            let Some(chol) = sub.cholesky().filter(|_| !noisy && complete) else {
                break;
            };
            let cov = chol.inverse();
            let unbounded: Vec<usize> = free
                .iter()
                .enumerate()
                .filter(|&(a, &i)| {
                    let su = cov[(a, a)].sqrt();
                    self.positive[i] && (su > MAX_LOG_SE || su.is_nan())
                })
                .map(|(_, &i)| i)
                .collect();
            if !unbounded.is_empty() {
                for &i in &unbounded {
                    boundary[i] = Some(if values[i] < start[i] {
                        format!(
                            "its lower bound 0: the likelihood is flat as it goes to 0 (the estimate {}; its log-scale standard error would be beyond {MAX_LOG_SE})",
                            Num(values[i])
                        )
                    } else {
                        format!(
                            "no upper bound: the likelihood is flat as it grows (the estimate {}; its log-scale standard error would be beyond {MAX_LOG_SE})",
                            Num(values[i])
                        )
                    });
                }
                free.retain(|i| !unbounded.contains(i));
                continue;
            }
            let mut corr = DMatrix::from_element(p, p, f64::NAN);
            for (a, &i) in free.iter().enumerate() {
                let su = cov[(a, a)].sqrt();
                let (lo, hi) = (u[i] - 1.96 * su, u[i] + 1.96 * su);
                if self.positive[i] {
                    se[i] = Some(values[i] * su);
                    ci95[i] = Some((lo.exp(), hi.exp()));
                } else {
                    se[i] = Some(su);
                    ci95[i] = Some((lo, hi));
                }
                for (b, &j) in free.iter().enumerate() {
                    corr[(i, j)] = cov[(a, b)] / (su * cov[(b, b)].sqrt());
                }
            }
            correlation = Some(corr);
            break;
        }
        Mle {
            values,
            evaluation,
            se,
            ci95,
            correlation,
            boundary,
            noisy,
            refused,
        }
    }

    /// The profile over `delays`: at each, the maximum over the constants (or the one
    /// evaluation without constants); a delay whose estimator fails has `ℓ = −∞` and its
    /// error. Runs of [`WARM_RUN`] consecutive candidates run in parallel (rayon) with the
    /// `parallel` feature; within a run, each candidate's optimiser starts from its
    /// neighbour's optimum (the first from [`Problem::start`]), so the result does not
    /// depend on the number of threads. A candidate whose warm start fails (a neighbour's
    /// optimum where this delay's model is refused, e.g. not stationary) is started again
    /// from [`Problem::start`]; only what fails from there too is a failed candidate.
    pub fn profile(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        if self.constants.is_empty() && self.spec.estimator.variant().is_some() && !self.input_delay
        {
            return self.profile_restarting(delays);
        }
        let run = |run: &[f64]| {
            let mut start: Option<Vec<f64>> = None;
            run.iter()
                .map(|&d| {
                    let mut mle = self.maximise_from(d, start.as_deref());
                    if start.is_some() && matches!(&mle, Err(e) if !matches!(e, Error::Cancelled)) {
                        mle = self.maximise_from(d, None);
                    }
                    if let Ok(m) = &mle {
                        start = Some(m.values.clone()).filter(|v| !v.is_empty());
                    }
                    self.counters.candidates.fetch_add(1, Ordering::Relaxed);
                    (d, mle)
                })
                .collect::<Vec<_>>()
        };
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_chunks(WARM_RUN).flat_map_iter(run).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = delays.chunks(WARM_RUN).flat_map(run).collect();
        Ok(points)
    }
}

/// `ℓ` at each candidate of a profile (−∞ where the estimator failed).
fn profile_loglik(points: &[(f64, Result<Mle>)]) -> Vec<f64> {
    points
        .iter()
        .map(|(_, r)| {
            r.as_ref()
                .map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)
        })
        .collect()
}

/// The warning of a dead-time profile on a record whose input never changes.
const CONSTANT_INPUT: &str = "the input is constant over the record: it does not excite the system, so its dead time is not identified; whatever the profile shows comes only from the input's switch-on at t0 (the model holds it at zero before t0, model.md §12), which a system already driven at that level does not have; drive the experiment with a step, pulses or a PRBS";

impl DelayEstimate {
    /// As the fit's JSON gives it: the estimate, its interval, the best candidate, the
    /// flags, and the profile (`grid`, `loglik`, null where the estimator failed).
    pub fn to_json(&self, grid: &[f64], loglik: &[f64]) -> serde_json::Value {
        serde_json::json!({
            "estimate": self.estimate,
            "ci95": [self.ci95.0, self.ci95.1],
            "grid_best": {"delay": self.grid_best.0, "loglik": self.grid_best.1},
            "refined": self.refined,
            "flat": self.flat,
            "coarse": self.coarse,
            "grid": grid,
            "loglik": loglik.iter().map(|l| l.is_finite().then_some(*l)).collect::<Vec<_>>(),
        })
    }
}

/// The joint profile over the state delay `h` and the input's dead time `τ` (model.md
/// §12): `ℓ` maximised over the constants at every pair, the best pair, and each delay's
/// own profile with the other maximised out (its interval from that profile).
#[derive(Debug, Clone)]
pub struct JointProfile {
    /// The candidates of `h`.
    pub delays: Vec<f64>,
    /// The candidates of `τ`.
    pub input_delays: Vec<f64>,
    /// `ℓ` at each pair: `loglik[i][j]` at `(h_j, τ_i)` (−∞ where the estimator failed).
    pub loglik: Vec<Vec<f64>>,
    /// The best candidate pair's row `i` (its `τ`), and the report of the `h` profile at it
    /// (its constants' estimates), with `delay` replaced by `h`'s profile over the pairs
    /// with `τ` maximised out.
    pub report: Report,
    /// `τ`'s profile with `h` maximised out, and what it says.
    pub input_delay: Option<DelayEstimate>,
    /// `τ`'s profile values (the maximum over `h` of each row).
    pub input_loglik: Vec<f64>,
}

impl Problem {
    /// The same problem with the input's dead time held at `tau` (its cancel flag kept).
    fn at_input_delay(&self, tau: f64) -> Result<Self> {
        let mut system = self.system.clone();
        system.state.input_delay = Some(tau);
        let mut at = Self::new(
            system,
            self.prior.clone(),
            self.record.clone(),
            self.spec,
            self.constants.clone(),
        )?;
        at.cancel = self.cancel.clone();
        at.counters = self.counters.clone();
        Ok(at)
    }

    /// The joint profile over `delays` (`h`) and `input_delays` (`τ`): for each `τ` the
    /// profile over `h` ([`Problem::profile`], parallel within), then the best pair and each
    /// delay's profile with the other maximised out. An error unless the model has a delayed
    /// input term.
    pub fn joint_profile(&self, delays: &[f64], input_delays: &[f64]) -> Result<JointProfile> {
        if self.system.state.bu_delay.is_empty() {
            return Err(Error::Invalid {
                what: "--input-delay".into(),
                message: "the model has no delayed input term (bu_delay, model.md §12)".into(),
            });
        }
        check_joint_grid(delays.len(), input_delays.len())?;
        let mut rows = Vec::with_capacity(input_delays.len());
        // (row, its highest ℓ, its profile)
        type Row = (usize, f64, Vec<(f64, Result<Mle>)>);
        let mut best: Option<Row> = None;
        // the cells where the estimator failed, started again from the scenario's values
        // too ([`Problem::profile`]): (h, τ) and the first one's reason
        let mut holes: Vec<(f64, f64)> = Vec::new();
        let mut first_hole: Option<String> = None;
        for (i, &tau) in input_delays.iter().enumerate() {
            self.check_cancel()?;
            let at = self.at_input_delay(tau)?;
            let points = at.profile(delays)?;
            for (h, r) in &points {
                if let Err(e) = r {
                    if matches!(e, Error::Cancelled) {
                        return Err(Error::Cancelled);
                    }
                    holes.push((*h, tau));
                    first_hole.get_or_insert_with(|| e.to_string());
                }
            }
            let row = profile_loglik(&points);
            let top = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if best.as_ref().is_none_or(|b| top > b.1) {
                best = Some((i, top, points));
            }
            rows.push(row);
        }
        let (i, _, points) = best
            .filter(|b| b.1.is_finite())
            .ok_or_else(|| Error::Invalid {
                what: "fit".into(),
                message: "the estimator failed at every candidate pair (h, τ)".into(),
            })?;
        let mut report = self
            .at_input_delay(input_delays[i])?
            .report(delays, &points)?;
        // the slice's count of failed candidates gives way to the grid's
        report
            .warnings
            .retain(|w| !w.message.contains("candidate delays: the estimator failed"));
        if let Some(reason) = &first_hole {
            let cells = delays.len() * input_delays.len();
            let listed: Vec<String> = holes
                .iter()
                .take(5)
                .map(|(h, tau)| format!("({}, {})", Time(*h), Time(*tau)))
                .collect();
            report.warnings.push(Warning::new(
                WarningKind::Grid,
                format!(
                    "{} of {cells} candidate pairs (h, τ) failed even started from the scenario's values, at {}{}: {reason}; the best pair and both intervals rest on a grid with these holes (their log-likelihood is unknown, not low)",
                    holes.len(),
                    listed.join(", "),
                    if holes.len() > listed.len() { ", …" } else { "" }
                ),
            ));
        }
        let (h_profile, input_loglik) = joint_profiles(&rows, delays.len());
        let dt = self.record.dt();
        if let Some(d) = &report.delay {
            // the slice's own delay warnings give way to those of the maximised profile
            let mut slice = Vec::new();
            delay_warnings(d, delays, dt, DelayKind::State, &mut slice);
            report.warnings.retain(|w| !slice.contains(w));
        }
        if delays.len() > 1 {
            report.delay = delay_estimate(delays, &h_profile);
            report.loglik = h_profile;
            if let Some(d) = &report.delay {
                delay_warnings(d, delays, dt, DelayKind::State, &mut report.warnings);
            }
        }
        let input_delay = (input_delays.len() > 1)
            .then(|| dead_time_estimate(input_delays, &input_loglik))
            .flatten();
        if self.constant_input() && !report.warnings.iter().any(|w| w.message == CONSTANT_INPUT) {
            report
                .warnings
                .push(Warning::new(WarningKind::Identification, CONSTANT_INPUT));
        }
        if let Some(d) = &input_delay {
            let mut w = Vec::new();
            delay_warnings(d, input_delays, dt, DelayKind::Input, &mut w);
            report.warnings.extend(w);
        }
        // the pair counts as two fitted quantities when both are profiled
        if input_delays.len() > 1 {
            report.fitted += 1;
        }
        Ok(JointProfile {
            delays: delays.to_vec(),
            input_delays: input_delays.to_vec(),
            loglik: rows,
            report,
            input_delay,
            input_loglik,
        })
    }
}

impl JointProfile {
    /// As the fit's JSON gives it: the report of the best pair ([`Report::to_json`]) with
    /// `profiled` `"delay,input_delay"`, `input_delay` next to `delay`, and the grid as
    /// `joint` (`delays`, `input_delays`, `loglik[i][j]` at `(h_j, τ_i)`).
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        let finite = |r: &[f64]| {
            r.iter()
                .map(|l| l.is_finite().then_some(*l))
                .collect::<Vec<_>>()
        };
        let mut report = self.report.to_json(evaluations, seconds);
        report["profiled"] = "delay,input_delay".into();
        report["input_delay"] = self
            .input_delay
            .as_ref()
            .map_or(serde_json::Value::Null, |d| {
                d.to_json(&self.input_delays, &self.input_loglik)
            });
        report["joint"] = serde_json::json!({
            "delays": self.delays,
            "input_delays": self.input_delays,
            "loglik": self.loglik.iter().map(|r| finite(r)).collect::<Vec<_>>(),
        });
        report
    }
}

/// Each delay's profile from a joint grid `loglik[i][j]` at `(h_j, τ_i)` (`delays` values
/// of `h` a row), the other delay maximised out: `h`'s (the maximum of each column) and
/// `τ`'s (of each row), `−∞` where every cell is. What [`Problem::joint_profile`] takes
/// the intervals from.
pub fn joint_profiles(loglik: &[Vec<f64>], delays: usize) -> (Vec<f64>, Vec<f64>) {
    let cell = |r: &Vec<f64>, j: usize| r.get(j).copied().unwrap_or(f64::NEG_INFINITY);
    let h = (0..delays)
        .map(|j| {
            loglik
                .iter()
                .map(|r| cell(r, j))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let tau = loglik
        .iter()
        .map(|r| {
            (0..delays)
                .map(|j| cell(r, j))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    (h, tau)
}

/// The joint grid of `h` candidates by `τ` candidates: an error above [`MAX_CANDIDATES`]
/// pairs, before anything runs.
pub fn check_joint_grid(delays: usize, input_delays: usize) -> Result<usize> {
    delays
        .checked_mul(input_delays)
        .filter(|&cells| cells <= MAX_CANDIDATES)
        .ok_or_else(|| Error::Invalid {
            what: "fit (the joint profile)".into(),
            message: format!(
                "{delays} delays × {input_delays} dead times = {} candidate pairs (h, τ), more than {}: coarsen a grid or profile one delay at a time",
                Num(delays as f64 * input_delays as f64),
                Num(MAX_CANDIDATES as f64)
            ),
        })
}

/// Consecutive candidate delays whose optimisers start from their neighbour's optimum
/// ([`Problem::profile`]): the unit of parallel work.
pub const WARM_RUN: usize = 8;

impl Problem {
    /// [`Problem::profile`] without constants for a Theorem 1 filter: one filter per
    /// worker, built for the longest candidate and restarted for each
    /// ([`crate::estimators::RuntimeFilter::restart_with_delay`]), so that a candidate allocates
    /// no filter storage. Bit-identical to building one per candidate (tested).
    fn profile_restarting(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        let longest = delays.iter().copied().fold(0.0, f64::max);
        let ext = extend(&self.system_with(longest.max(self.delay()), &[]))?;
        let (grid, dt) = (self.record.grid(), self.record.dt());
        let spec = self.spec.horizon(self.record.steps());
        let one = |slot: &mut Option<Box<dyn RuntimeFilter>>, &h: &f64| {
            let run = |slot: &mut Option<Box<dyn RuntimeFilter>>| -> Result<Mle> {
                self.check_cancel()?;
                let d = crate::model::delay_steps(h, dt)?;
                let est = match slot {
                    Some(est) => est,
                    None => slot.insert(runtime_estimator(&ext, &self.prior, grid, spec)?),
                };
                est.restart_with_delay(&self.prior, d)?;
                self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
                let evaluation = self.consume(slot.as_mut_slice(), &ext)?;
                Ok(Mle::without_constants(evaluation))
            };
            let point = (h, run(slot));
            self.counters.candidates.fetch_add(1, Ordering::Relaxed);
            point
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
    /// Evaluations refused or diverged, and the first one's message.
    refused: AtomicUsize,
    first_refusal: std::sync::Mutex<Option<String>>,
}

#[cfg(feature = "optimise")]
impl argmin::core::CostFunction for &Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        // A point where the estimator fails (diverges, or a scale makes R singular) is
        // infinitely unlikely: the simplex moves away from it. It is counted, and an
        // optimum next to such points is reported as on their boundary. Once cancelled,
        // every point is infinitely unlikely without a run (argmin's Nelder–Mead unwraps
        // the cost of its first simplex, so an error there would be a panic): the simplex
        // stops at once, and `nelder_mead` reports the cancellation.
        let refusal = match self.problem.neg_loglik(self.delay, u) {
            Ok(cost) => return Ok(cost),
            Err(Error::Cancelled) => return Ok(f64::INFINITY),
            Err(e) => e.to_string(),
        };
        self.refused.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut first) = self.first_refusal.lock() {
            first.get_or_insert(refusal);
        }
        Ok(f64::INFINITY)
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
    if count > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!("{count} candidates, more than 1,000,000"),
        });
    }
    Ok((0..count).map(|i| (a + i * s) as f64 * dt).collect())
}

/// Explicit candidate delays (`--delay 1.2,1.3,1.4`, a 1-D array in Python): each a
/// positive whole number of steps `dt`, returned in increasing order; a repeated delay (on
/// the grid of `dt`) is an error, as is an empty list or more than a million.
pub fn candidate_list(values: &[f64], dt: f64) -> Result<Vec<f64>> {
    if values.is_empty() || values.len() > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "{} candidates: expected between 1 and 1,000,000",
                values.len()
            ),
        });
    }
    let mut steps = Vec::with_capacity(values.len());
    for (i, &h) in values.iter().enumerate() {
        let d = crate::model::delay_steps(h, dt).map_err(|e| Error::Invalid {
            what: format!("delay candidate {i} ({h})"),
            message: e.to_string(),
        })?;
        if d == 0 {
            return Err(Error::Invalid {
                what: format!("delay candidate {i}"),
                message: format!("{h} is not positive"),
            });
        }
        steps.push((d, h));
    }
    steps.sort_by_key(|&(d, _)| d);
    if let Some(w) = steps.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "{} and {} are the same candidate ({} steps of dt = {dt})",
                w[0].1, w[1].1, w[0].0
            ),
        });
    }
    Ok(steps.into_iter().map(|(d, _)| d as f64 * dt).collect())
}

/// Which delay a grid of candidates is for: what values it may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DelayKind {
    /// The state's delay `h`: positive whole numbers of steps (model.md §4).
    State,
    /// The known input's dead time `τ`: any `τ >= 0`, a fraction of a step included
    /// (model.md §12, "A dead time between samples").
    Input,
}

impl DelayKind {
    /// What it is called in sentences and on a figure's axis.
    pub const fn noun(self) -> &'static str {
        match self {
            DelayKind::State => "the delay h",
            DelayKind::Input => "the input's dead time τ",
        }
    }

    /// The option of `fit` that gives its candidates (Python's keyword of the same name
    /// without the dashes, `-` as `_`).
    pub const fn option(self) -> &'static str {
        match self {
            DelayKind::State => "--delay",
            DelayKind::Input => "--input-delay",
        }
    }

    /// The name of its column in a profile table (`fit -o`) and its key in the JSON.
    pub const fn column(self) -> &'static str {
        match self {
            DelayKind::State => crate::run::Column::Delay.name(),
            DelayKind::Input => crate::run::Column::InputDelay.name(),
        }
    }
}

/// The candidate dead times `lo, lo + step, .., hi` of a known input (model.md §12):
/// `0 <= lo <= hi`, `step > 0`, at most a million. Where `lo`, `hi` and `step` are whole
/// numbers of steps `dt` the candidates are those of [`candidates`] (multiples of `dt`),
/// else `lo + i step`.
pub fn dead_time_candidates(lo: f64, hi: f64, step: f64, dt: f64) -> Result<Vec<f64>> {
    let whole = |v: f64| crate::model::delay_steps(v, dt).is_ok();
    if lo > 0.0 && whole(lo) && whole(hi) && whole(step) {
        return candidates(lo, hi, step, dt);
    }
    if !(lo >= 0.0 && hi >= lo && step > 0.0 && hi.is_finite() && step.is_finite()) {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!(
                "need 0 <= lo <= hi and step > 0 (lo = {lo}, hi = {hi}, step = {step})"
            ),
        });
    }
    let count = ((hi - lo) / step * (1.0 + 1e-9)).floor() + 1.0;
    if count > 1e6 {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!("{count} candidates, more than 1,000,000"),
        });
    }
    // decimals as typed (`1.4:1.6:0.05` holds 1.55, not 1.5499999999999998): with lo and
    // step whole multiples of 10^-p, each candidate is one correctly rounded division
    let decimal = (0..=9).map(|p| 10f64.powi(p)).find(|&scale| {
        [lo, step].iter().all(|v| {
            let x = v * scale;
            (x - x.round()).abs() <= 1e-9 * x.abs().max(1.0) && x.abs() < 1e15
        })
    });
    Ok((0..count as usize)
        .map(|i| match decimal {
            Some(scale) => ((lo * scale).round() + i as f64 * (step * scale).round()) / scale,
            None => lo + i as f64 * step,
        })
        .collect())
}

/// Explicit candidate dead times of a known input: each finite and `>= 0` (a whole
/// number of steps `dt` is taken as that multiple of `dt`), returned in increasing order;
/// a repeated one is an error, as is an empty list or more than a million.
pub fn dead_time_candidate_list(values: &[f64], dt: f64) -> Result<Vec<f64>> {
    if values.is_empty() || values.len() > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!(
                "{} candidates: expected between 1 and 1,000,000",
                values.len()
            ),
        });
    }
    let mut out = Vec::with_capacity(values.len());
    for (i, &tau) in values.iter().enumerate() {
        let (steps, frac) = crate::model::dead_time_steps(tau, dt).map_err(|e| Error::Invalid {
            what: format!("input delay candidate {i} ({tau})"),
            message: e.to_string(),
        })?;
        out.push(if frac == 0.0 { steps as f64 * dt } else { tau });
    }
    out.sort_by(f64::total_cmp);
    if let Some(w) = out.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!("{} is given twice", w[0]),
        });
    }
    Ok(out)
}

/// The candidate delays of a text, as `fit --delay` (`kind` [`DelayKind::State`]) and
/// `fit --input-delay` ([`DelayKind::Input`]) take it: a range `LO:HI[:STEP]` (default
/// `STEP`: `dt`; [`candidates`], [`dead_time_candidates`]) or a list `H1,H2,..` (one
/// number is a list of one; [`candidate_list`], [`dead_time_candidate_list`]).
pub fn parse_delays(text: &str, dt: f64, kind: DelayKind) -> Result<Vec<f64>> {
    let bad = |message: String| Error::Invalid {
        what: format!("delay `{}`", crate::error::printable(text)),
        message,
    };
    let num = |s: &str, what: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                bad(format!(
                    "{what} `{}` is not a finite number",
                    crate::error::printable(s.trim())
                ))
            })
    };
    if text.contains(':') {
        if text.contains(',') {
            return Err(bad(
                "give a range LO:HI[:STEP] or a list H1,H2,.., not both".into(),
            ));
        }
        let parts: Vec<&str> = text.split(':').collect();
        let (lo, hi, step) = match parts.as_slice() {
            [lo, hi] => (num(lo, "LO")?, num(hi, "HI")?, dt),
            [lo, hi, step] => (num(lo, "LO")?, num(hi, "HI")?, num(step, "STEP")?),
            _ => return Err(bad("expected LO:HI, LO:HI:STEP or H1,H2,..".into())),
        };
        return match kind {
            DelayKind::State => candidates(lo, hi, step, dt),
            DelayKind::Input => dead_time_candidates(lo, hi, step, dt),
        };
    }
    let values = text
        .split(',')
        .map(|s| num(s, "candidate"))
        .collect::<Result<Vec<f64>>>()?;
    match kind {
        DelayKind::State => candidate_list(&values, dt),
        DelayKind::Input => dead_time_candidate_list(&values, dt),
    }
}

/// The dead time's estimate from its profile (model.md §12): [`delay_estimate`], except
/// that on a grid too coarse for the peak the interval reaches the neighbouring candidates
/// — a dead time may lie between them, where the profile was not evaluated, so the ends
/// interpolated between candidates would claim more than the grid shows.
pub fn dead_time_estimate(delays: &[f64], loglik: &[f64]) -> Option<DelayEstimate> {
    let mut d = delay_estimate(delays, loglik)?;
    if d.coarse
        && let Some(i) = delays.iter().position(|&h| h == d.grid_best.0)
    {
        d.ci95 = (
            i.checked_sub(1).map(|j| delays[j]),
            delays.get(i + 1).copied(),
        );
    }
    Some(d)
}

/// The delay estimate from a profile `ℓ(delays)` on a strictly increasing grid (see
/// [`DelayEstimate`]); `None` unless some `ℓ` is finite. A candidate whose `ℓ` is not
/// finite (the estimator failed there) counts as outside every interval.
pub fn delay_estimate(delays: &[f64], loglik: &[f64]) -> Option<DelayEstimate> {
    let n = loglik.len().min(delays.len());
    let best = (0..n)
        .filter(|&i| loglik[i].is_finite())
        .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))?;
    let grid_best = (delays[best], loglik[best]);
    let (mut estimate, mut top, mut refined) = (grid_best.0, grid_best.1, false);
    if best > 0 && best + 1 < n {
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
                let vertex = y0 + d01 * (x - x0) + a * (x - x0) * (x - x1);
                // Only where both neighbours lie within the threshold of the vertex does
                // the grid resolve the peak: then the interval, cut against the vertex,
                // still holds both neighbours and so the vertex between them.
                if vertex >= y1 && y0 >= vertex - HALF_CHI2_95 && y2 >= vertex - HALF_CHI2_95 {
                    (estimate, top, refined) = (x, vertex, true);
                }
            }
        }
    }
    let cut = top - HALF_CHI2_95;
    let below = |i: usize| loglik[i] < cut || loglik[i].is_nan();
    let cross = |i: usize, j: usize| {
        // between candidates i (inside) and j (outside): linear in ℓ
        if loglik[j].is_finite() {
            let t = (loglik[i] - cut) / (loglik[i] - loglik[j]);
            delays[i] + t * (delays[j] - delays[i])
        } else {
            delays[i]
        }
    };
    let lo = (0..best).rev().find(|&i| below(i)).map(|i| cross(i + 1, i));
    let hi = (best + 1..n).find(|&i| below(i)).map(|i| cross(i - 1, i));
    let flat = (0..n).all(|i| !below(i));
    let inside = |i: Option<usize>| i.is_some_and(|i| i < n && !below(i));
    let coarse = n > 1 && !inside(best.checked_sub(1)) && !inside(Some(best + 1));
    Some(DelayEstimate {
        estimate,
        loglik: top,
        grid_best,
        refined,
        ci95: (lo, hi),
        flat,
        coarse,
    })
}

/// What a warning of `fit` says about the estimates: the JSON's `warning_kinds`, and the
/// Python warning class of the same name (`IdentificationWarning`, …; `FitNotice` for
/// [`WarningKind::Notice`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum WarningKind {
    /// The record does not identify a quantity (flat profile, confounded or correlated
    /// quantities, a singular information matrix, a constant input).
    Identification,
    /// An interval open at an end of the candidates, or an optimum on a constraint's edge.
    Boundary,
    /// The candidate grid is too coarse, or has holes where the estimator failed.
    Grid,
    /// The likelihood is only approximate (a Theorem 1 filter's, a Monte Carlo estimate,
    /// moments no Gaussian law has).
    Approximation,
    /// The model misses structure the record has (autocorrelated normalised
    /// innovations): its estimates answer a question about the wrong model.
    Misspecification,
    /// How the fit went, not a doubt about its estimates (evaluations the optimiser's
    /// simplex stepped onto and the estimator refused).
    Notice,
}

crate::names::named!(WarningKind, "warning kind" {
    Identification => "identification", "the record does not identify a quantity";
    Boundary => "boundary", "an interval open at an end, or an optimum on a constraint's edge";
    Grid => "grid", "the candidate grid is too coarse or has holes";
    Approximation => "approximation", "the likelihood used is approximate";
    Misspecification => "misspecification", "the residual checks find structure the model misses";
    Notice => "notice", "how the fit went, not a doubt about its estimates";
});

/// One of `fit`'s warnings: its sentence and what kind of doubt it raises.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// What it says about the estimates.
    pub kind: WarningKind,
    /// The sentence.
    pub message: String,
}

impl Warning {
    /// A warning of `kind` saying `message`.
    pub fn new(kind: WarningKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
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
    pub warnings: Vec<Warning>,
    /// The samples the log-likelihood counts: rows with at least one observed component,
    /// after the burn-in.
    pub nobs: usize,
    /// The quantities fitted: the constants, and the delay when a range was profiled
    /// (parameters left in the extended state are filtered, not counted).
    pub fitted: usize,
    /// The law of the initial data, and the samples the diffuse start leaves out.
    pub start: crate::model::Start,
    /// Leading samples whose log-density is left out (the diffuse start's burn-in).
    pub burn_in: usize,
    /// Whether the profiled delay is the known input's dead time `τ` (model.md §12)
    /// rather than the state delay `h`: the JSON's `profiled`.
    pub input_delay: bool,
    /// Per constant of `names`, whether it is fitted on the log scale (a scale, an
    /// intensity: its Wald interval is `exp(ln v ± z se_ln)`): the JSON's `scale`.
    pub log_scale: Vec<bool>,
}

/// The delayed model against the same model without the delayed term (`fit
/// --without-delay`, model.md §9 "Model choice").
#[derive(Debug, Clone, PartialEq)]
pub struct DelayTest {
    /// `ℓ` of the model without the delayed term, at its maximum.
    pub loglik: f64,
    /// Its fitted quantities (the constants left, and the input's dead time where it is
    /// profiled) and its criteria.
    pub fitted: usize,
    /// `2 k0 − 2 ℓ0`.
    pub aic: f64,
    /// `k0 ln(nobs) − 2 ℓ0`.
    pub bic: f64,
    /// The likelihood-ratio statistic `2 (ℓ − ℓ0)`.
    pub statistic: f64,
    /// Its degrees of freedom: the quantities the delayed model has more (at least 1).
    pub df: usize,
    /// `P(χ²_df > statistic)`.
    pub p_value: f64,
    /// Whether the χ² law is only approximate: the state delay `h` was profiled, and `h`
    /// is not identified without the delayed term (the test's regularity fails; compare
    /// the criteria too). With `h` held fixed — the input's dead time profiled in both
    /// models, or no delay profiled — the test is the regular one.
    pub approximate: bool,
    /// The input's dead time at the null model's maximum, where it is profiled.
    pub input_delay: Option<f64>,
}

impl Report {
    /// The test of the delayed term: `without` is [`Problem::without_delayed_term`] of the
    /// problem this report is of. The null model is maximised over everything this one
    /// was maximised over that it still has: its constants and, where this report
    /// profiles the input's dead time `τ`, `τ` over the same candidates (so the statistic
    /// does not depend on the scenario's `τ`, which is only a start).
    #[cfg(feature = "optimise")]
    pub fn test_delay(&self, without: &Problem) -> Result<DelayTest> {
        use statrs::distribution::{ChiSquared, ContinuousCDF};
        let profiles_tau = self.input_delay && self.delays.len() > 1;
        let (mle, input_delay) = if profiles_tau {
            let points = without.profile(&self.delays)?;
            let best = points
                .iter()
                .filter_map(|(tau, r)| r.as_ref().ok().map(|m| (*tau, m)))
                .filter(|(_, m)| m.evaluation.loglik.is_finite())
                .max_by(|a, b| a.1.evaluation.loglik.total_cmp(&b.1.evaluation.loglik))
                .ok_or_else(|| Error::Invalid {
                    what: "fit (the model without the delayed term)".into(),
                    message: format!(
                        "the estimator failed at every candidate dead time: {}",
                        points
                            .iter()
                            .find_map(|(_, r)| r.as_ref().err())
                            .map_or(String::new(), ToString::to_string)
                    ),
                })?;
            (best.1.clone(), Some(best.0))
        } else {
            let delay = self
                .delay
                .as_ref()
                .map_or(self.delays[0], |d| d.grid_best.0);
            (without.maximise(delay)?, None)
        };
        let loglik = mle.evaluation.loglik;
        let fitted = without.constants().len() + usize::from(profiles_tau);
        let df = self.fitted.saturating_sub(fitted).max(1);
        let statistic = (2.0 * (self.mle.evaluation.loglik - loglik)).max(0.0);
        let chi2 = ChiSquared::new(df as f64).map_err(|e| Error::Invalid {
            what: "fit".into(),
            message: format!("the χ² law with {df} degrees of freedom: {e}"),
        })?;
        let k = fitted as f64;
        Ok(DelayTest {
            loglik,
            fitted,
            aic: 2.0 * k - 2.0 * loglik,
            bic: k * (self.nobs as f64).ln() - 2.0 * loglik,
            statistic,
            df,
            p_value: chi2.sf(statistic),
            approximate: !self.input_delay && self.delay.is_some(),
            input_delay,
        })
    }
}

impl Report {
    /// Akaike's criterion, `2 k − 2 ℓ` (`k` = [`Report::fitted`]).
    pub fn aic(&self) -> f64 {
        2.0 * self.fitted as f64 - 2.0 * self.mle.evaluation.loglik
    }

    /// The Bayesian (Schwarz) criterion, `k ln(nobs) − 2 ℓ`.
    pub fn bic(&self) -> f64 {
        self.fitted as f64 * (self.nobs as f64).ln() - 2.0 * self.mle.evaluation.loglik
    }
}

impl Problem {
    /// Why this problem's likelihood is not the exact one, if it is not
    /// (docs/identification.md, "Which estimator"): a Theorem 1 filter's or the chain's on a
    /// model whose exact filter is the `ekf`, or any estimator's where parameters are
    /// estimated online (the `ekf` then linearises `θ x`, model.md §8). The particle
    /// filter's Monte Carlo likelihood has a warning of its own.
    fn approximate_likelihood(&self) -> Option<Warning> {
        let e = self.spec.estimator;
        let online = online_parameters(&self.parameters, &self.constants);
        let message = if !online.is_empty() {
            if e == Estimator::Pf {
                return None;
            }
            format!(
                "{} {} estimated online in the extended state, so the {e} likelihood is approximate (a linearisation of θ x or the paper's moment equations, model.md §8; docs/identification.md): fit {} as {} (--fit {}) for the exact likelihood of the ekf",
                online.join(", "),
                if online.len() == 1 { "is" } else { "are" },
                if online.len() == 1 { "it" } else { "them" },
                if online.len() == 1 {
                    "a constant"
                } else {
                    "constants"
                },
                online.join(",")
            )
        } else {
            match e {
                Estimator::Ekf | Estimator::Pf => return None,
                Estimator::ErlangChain => format!(
                    "the erlang-chain likelihood is approximate: its {} stages spread the delay over an Erlang law (model.md §8); the ekf is exact for this model (--estimator ekf)",
                    self.spec.stages()
                ),
                _ => format!(
                    "the {e} filter's likelihood is approximate and biased for identification (docs/identification.md): the ekf is exact for this model (--estimator ekf)"
                ),
            }
        };
        Some(Warning::new(WarningKind::Approximation, message))
    }

    /// The report of a [`Problem::profile`] over `delays`: with more than one candidate
    /// the delay is estimated (and counts as a fitted quantity), with one it is held
    /// fixed; an error if the estimator failed everywhere.
    pub fn report(&self, delays: &[f64], points: &[(f64, Result<Mle>)]) -> Result<Report> {
        let profiled = delays.len() > 1;
        let mut warnings = Vec::new();
        let loglik = profile_loglik(points);
        if self.input_delay && self.constant_input() {
            warnings.push(Warning::new(WarningKind::Identification, CONSTANT_INPUT));
        }
        let failed: Vec<(f64, String)> = points
            .iter()
            .filter_map(|(h, r)| r.as_ref().err().map(|e| (*h, e.to_string())))
            .collect();
        if let Some((h, e)) = failed.first() {
            warnings.push(Warning::new(WarningKind::Grid, format!(
                "{} of {} candidate delays: the estimator failed (log-likelihood -inf), first at h = {h}: {e}",
                failed.len(),
                delays.len()
            )));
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
        let delay = if profiled && self.input_delay {
            dead_time_estimate(delays, &loglik)
        } else if profiled {
            delay_estimate(delays, &loglik)
        } else {
            None
        };
        if let Some(d) = &delay {
            delay_warnings(
                d,
                delays,
                self.record.dt(),
                if self.input_delay {
                    DelayKind::Input
                } else {
                    DelayKind::State
                },
                &mut warnings,
            );
        }
        let names: Vec<String> = self.constants.iter().map(ToString::to_string).collect();
        if let Some(r) = mle.evaluation.ptd_bound_ratio.filter(|r| *r > 1.01) {
            warnings.push(Warning::new(WarningKind::Approximation, format!(
                "the {} filter's cross-covariance P(t,t-h) breaks the bound |Ptd_ij| <= sqrt(P_ii P_jj(t-h)) by a factor {} at the end of the record: no Gaussian law has these moments, so its likelihood and its online estimates' uncertainties are not to be believed (docs/reproduction.md §2; gaussian-closure or ekf are consistent)",
                self.spec.estimator.name(),
                Num(r)
            )));
        }
        if let Some(w) = self.approximate_likelihood() {
            warnings.push(w);
        }
        identifiability_warnings(&names, &mle, points, &delay, &mut warnings);
        let burn_in = mle.evaluation.burn_in;
        let nobs = self
            .record
            .samples()
            .skip(burn_in)
            .filter(|y| y.iter().any(|v| !v.is_nan()))
            .count();
        let fitted = self.constants.len() + usize::from(delay.is_some());
        Ok(Report {
            estimator: self.spec.estimator.name(),
            delays: delays.to_vec(),
            loglik,
            delay,
            names,
            mle,
            warnings,
            nobs,
            fitted,
            start: self.prior.start(),
            burn_in,
            input_delay: self.input_delay,
            log_scale: self.positive.clone(),
        })
    }
}

impl Report {
    /// The JSON object of `fit --json`: `estimator`, `loglik`, `delay` (`estimate`,
    /// `ci95` with `null` for an open end, `grid`, `loglik` with `null` where the estimator
    /// failed) or `null`, `parameters` (`estimate`, `se`, `ci95`, `method`: `"mle"` with
    /// Wald intervals or `"online"` with the filtered mean and standard deviation at `T`;
    /// `scale`: `"log"` where the Wald interval is formed on the logarithm, else
    /// `"linear"`; `boundary`: the constraint an optimum on an edge stands against, or `null`),
    /// `nobs`, `fitted` (the quantities counted by the criteria), `aic`, `bic`, `start`,
    /// `burn_in`, `evaluations`, `seconds`, `warnings` (the sentences of
    /// [`Report::warnings`]) and `warning_kinds` (each one's [`WarningKind`], by name).
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        use serde_json::json;
        let mle = &self.mle;
        let mut parameters = serde_json::Map::new();
        for (i, name) in self.names.iter().enumerate() {
            parameters.insert(
                name.clone(),
                json!({
                    "estimate": mle.values[i],
                    "se": mle.se.get(i).copied().flatten(),
                    "ci95": mle.ci95.get(i).copied().flatten().map(|(a, b)| [a, b]),
                    "method": "mle",
                    "scale": if self.log_scale.get(i).copied().unwrap_or(false) { "log" } else { "linear" },
                    "boundary": mle.boundary.get(i).cloned().flatten(),
                }),
            );
        }
        for (name, m, var) in &mle.evaluation.online {
            let sd = var.max(0.0).sqrt();
            parameters.insert(
                name.clone(),
                json!({"estimate": m, "se": sd, "ci95": [m - 1.96 * sd, m + 1.96 * sd], "method": "online", "scale": "linear"}),
            );
        }
        let mut report = json!({
            "estimator": self.estimator,
            "loglik": mle.evaluation.loglik,
            "delay": self.delay.as_ref().map(|d| d.to_json(&self.delays, &self.loglik)),
            "parameters": parameters,
            // the constants' correlation matrix (rows in the order of the names fitted),
            // from the observed information: what a derived quantity's interval needs
            "correlation": mle.correlation.as_ref().map(|c| {
                json!({
                    "names": self.names,
                    "matrix": c.row_iter().map(|r| r.iter().copied().collect::<Vec<f64>>()).collect::<Vec<_>>(),
                })
            }),
            "nobs": self.nobs,
            "fitted": self.fitted,
            "aic": self.aic(),
            "bic": self.bic(),
            "start": self.start.name(),
            "burn_in": self.burn_in,
            "profiled": if self.input_delay { "input_delay" } else { "delay" },
            "evaluations": evaluations,
            "seconds": seconds,
        });
        report["warnings"] = json!(self.warnings.iter().map(|w| &w.message).collect::<Vec<_>>());
        report["warning_kinds"] = json!(self.warnings.iter().map(|w| w.kind).collect::<Vec<_>>());
        report
    }
}

/// What the profile says plainly: flat, or its interval open at an end of the range.
fn delay_warnings(
    d: &DelayEstimate,
    delays: &[f64],
    dt: f64,
    kind: DelayKind,
    warnings: &mut Vec<Warning>,
) {
    let (lo, hi) = (Time(delays[0]), Time(delays[delays.len() - 1]));
    let one_step = |h: f64| (h - dt).abs() <= 1e-9 * dt;
    if d.flat {
        warnings.push(Warning::new(WarningKind::Identification, format!(
            "{} is not identified: the profile is flat within the 95 % likelihood-ratio threshold across {lo}..{hi} (the estimate is only the highest point)",
            kind.noun()
        )));
        return;
    }
    let best = delays.iter().position(|&h| h == d.grid_best.0);
    let neighbours_one_step_away = best.is_some_and(|i| {
        let gap = |a: f64, b: f64| ((a - b).abs() - dt).abs() <= 1e-9 * dt;
        (i == 0 || gap(delays[i], delays[i - 1]))
            && (i + 1 == delays.len() || gap(delays[i], delays[i + 1]))
    });
    if d.coarse && neighbours_one_step_away && kind == DelayKind::Input {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the profile of {} falls by more than the 95 % threshold within one step of the best candidate {}: profile a grid finer than dt = {} around it (a dead time may lie between samples, model.md §12)",
            kind.noun(),
            Time(d.grid_best.0),
            Time(dt)
        )));
    } else if d.coarse && neighbours_one_step_away {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the profile of {} falls by more than the 95 % threshold within one step of the best candidate {}: the delay is resolved only to the step dt = {} (a finer grid needs a finer dt, with the record's samples missing in between)",
            kind.noun(),
            Time(d.grid_best.0),
            Time(dt)
        )));
    } else if d.coarse {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the candidate grid is too coarse to locate the peak of the profile of {}: neither neighbour of the best candidate {} lies within the 95 % threshold, so the interval holds one candidate; profile a finer grid around it",
            kind.noun(),
            Time(d.grid_best.0)
        )));
    }
    if d.ci95.0.is_none() && one_step(delays[0]) && kind == DelayKind::State {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of the delay is open at one step (dt = {lo}), the shortest delay the grid has: the record may prefer a shorter delay or none (fit --without-delay compares the model without the delayed term)"
        )));
    } else if d.ci95.0.is_none() {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of {} is open at the lower end of the range ({lo}): it may extend below; widen the range of candidates ({})",
            kind.noun(),
            kind.option()
        )));
    }
    if d.ci95.1.is_none() {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of {} is open at the upper end of the range ({hi}): it may extend above; widen the range of candidates ({})",
            kind.noun(),
            kind.option()
        )));
    }
}

/// A singular Hessian, correlated constants, and constants (or online estimates) that move
/// with the delay inside its interval: the record cannot separate them.
fn identifiability_warnings(
    names: &[String],
    mle: &Mle,
    points: &[(f64, Result<Mle>)],
    delay: &Option<DelayEstimate>,
    warnings: &mut Vec<Warning>,
) {
    let refused: usize = points
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .map(|m| m.refused.0)
        .sum();
    if refused > 0 {
        let first = points
            .iter()
            .filter_map(|(_, r)| r.as_ref().ok())
            .find_map(|m| m.refused.1.clone())
            .unwrap_or_default();
        warnings.push(Warning::new(WarningKind::Notice, format!(
            "{refused} likelihood evaluations of the optimiser were refused or diverged (counted as infinitely unlikely), first: {first}"
        )));
    }
    for (i, name) in names.iter().enumerate() {
        if let Some(Some(why)) = mle.boundary.get(i) {
            warnings.push(Warning::new(WarningKind::Boundary, format!(
                "{name} = {} is on a boundary, not at an interior optimum: {why}; it has no standard error",
                Num(mle.values[i])
            )));
        }
    }
    if mle.noisy && !names.is_empty() {
        warnings.push(Warning::new(WarningKind::Approximation, format!(
            "the particle filter's log-likelihood is a Monte Carlo estimate, noisy in the constants: its curvature gives no standard error for {} (use ekf or erlang-chain for intervals)",
            names.join(", ")
        )));
    }
    // interior constants (not on a boundary) left without a standard error
    let lacking: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|&(i, _)| {
            mle.boundary.get(i).is_none_or(Option::is_none)
                && mle.se.get(i).is_none_or(Option::is_none)
        })
        .map(|(_, n)| n.as_str())
        .collect();
    if !mle.noisy && !lacking.is_empty() {
        warnings.push(Warning::new(WarningKind::Identification, format!(
            "the observed information (-Hessian of the log-likelihood) at the optimum is not positive definite in {}: not identified by this record (no standard errors)",
            lacking.join(", ")
        )));
    }
    if let Some(c) = &mle.correlation {
        for i in 0..names.len() {
            for j in 0..i {
                if c[(i, j)].abs() > 0.95 && c[(i, j)].is_finite() {
                    warnings.push(Warning::new(WarningKind::Identification, format!(
                        "{} and {} are correlated {:.3}: the record barely separates them (only a combination is well determined)",
                        names[j], names[i], c[(i, j)]
                    )));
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
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "{name} and the delay are confounded: over the delay's 95 % interval the best {name} moves from {lo:.4} to {hi:.4}, more than twice its own uncertainty ({sd:.4}); the record identifies a combination of the two (docs/identification.md)"
            )));
        }
    };
    for (i, name) in names.iter().enumerate() {
        if let Some(Some(se)) = mle.se.get(i) {
            moves(name, &|m: &Mle| m.values[i], *se);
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
    fn a_dead_time_grid_may_fall_between_samples_a_state_delay_grid_may_not() {
        let dt = 0.1;
        // whole steps: the state delay's candidates exactly (multiples of dt)
        let whole = parse_delays("0.5:1.0:0.1", dt, DelayKind::Input).unwrap();
        assert_eq!(
            whole,
            parse_delays("0.5:1.0:0.1", dt, DelayKind::State).unwrap()
        );
        assert!(whole.iter().zip(5..).all(|(&h, k)| h == k as f64 * dt));
        // between samples: lo + i step, hi included, zero allowed
        let fine = parse_delays("1.3:1.4:0.02", dt, DelayKind::Input).unwrap();
        assert_eq!(
            fine,
            vec![1.3, 1.32, 1.34, 1.36, 1.38, 1.4],
            "the decimals as typed"
        );
        assert_eq!(
            parse_delays("1.4:1.6:0.05", dt, DelayKind::Input).unwrap()[3],
            1.55
        );
        assert_eq!(
            parse_delays("0:0.2:0.05", dt, DelayKind::Input)
                .unwrap()
                .len(),
            5
        );
        assert!(parse_delays("1.3:1.4:0.02", dt, DelayKind::State).is_err());
        // a list: sorted, whole steps snapped to the grid, a repeat refused
        let list = parse_delays("1.55,0.3,0", dt, DelayKind::Input).unwrap();
        assert_eq!(list, vec![0.0, 3.0 * dt, 1.55]);
        assert!(parse_delays("1.55,1.55", dt, DelayKind::Input).is_err());
        assert!(parse_delays("-0.1,1", dt, DelayKind::Input).is_err());
        assert!(parse_delays("1.0:0.5:0.1", dt, DelayKind::Input).is_err());
        assert!(parse_delays("0:1e9:1e-9", dt, DelayKind::Input).is_err());
    }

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
    fn constants_are_named_like_the_scenario() {
        for s in ["theta", "model.b", "observation.b", "theta.intensity"] {
            assert_eq!(s.parse::<FittedConstant>().unwrap().to_string(), s);
        }
    }
}
