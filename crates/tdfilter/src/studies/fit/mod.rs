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

#[cfg(feature = "optimise")]
mod blocks;
mod candidates;
mod constants;
mod forecast;
mod influence;
mod information;
mod interval;
mod joint;
mod likelihood;
mod marginal;
mod optimise;
mod problem;
mod profile;
mod report;
#[cfg(feature = "optimise")]
mod request;
mod schema;
#[cfg(test)]
mod tests;
mod warnings;

#[cfg(feature = "optimise")]
pub use blocks::*;
pub use candidates::*;
pub use constants::*;
pub use influence::*;
pub use interval::*;
pub use joint::*;
pub use likelihood::*;
pub use optimise::*;
use problem::{check_has_delay, set_delay};
pub use profile::*;
pub use report::*;
#[cfg(feature = "optimise")]
pub use request::*;
pub use schema::*;
pub use warnings::*;

use crate::case::Validated;
use crate::error::{Error, Num, Result, Time};
use crate::estimators::{Estimator, EstimatorSpec, Likelihood};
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
    /// [`Problem::no_signal`]'s totals so far, by the observation noise and the burn-in
    /// they were taken at: the record is the same for the problems made from this one,
    /// which share it, and most fits leave the noise alone, so the sum over the record is
    /// taken once rather than at every evaluation.
    no_signal_memo: std::sync::Arc<std::sync::Mutex<Vec<NoSignalKey>>>,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Which delay "the delay" of the profile is: the state delay `h` (the default), the
    /// input's dead time `τ` (model.md §12) or a further state delay (model.md §3).
    profiled: DelayKind,
}
