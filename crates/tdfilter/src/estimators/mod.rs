//! The estimators: every filter tdfilter runs on a record, behind one trait and one
//! name table.
//!
//! * [`Estimator`] (the name table) and [`EstimatorSpec`] (an estimator with its options,
//!   memory limit and run length) — the only way an estimator and its options travel;
//! * [`RuntimeFilter`] (the object-safe trait every estimator is run through) and
//!   [`runtime_estimator`] (the factory: the memory check, the `N`, `M` → nalgebra
//!   dimension dispatch);
//! * the Theorem 1 filter and its variants ([`Filter`], [`Theorem1Variant`]; model.md §2,
//!   §6, §7);
//! * the delay-augmented Kalman filter [`DelayEkf`], the [`ParticleFilter`] and the
//!   [`ErlangChain`] (model.md §8);
//! * what they share: missing samples ([`is_complete`], model.md §10) and the covariance
//!   [`diagnostics`].
//!
//! The estimators of model.md §8 read the filter's [`Prior`](crate::model::Prior) the same
//! way: the initial function is constant, `φ(s) = z(t0) + (m_hist - m0)` for
//! `s ∈ [t0-h, t0)`, with `z(t0) ~ N(m0, P0)`. That is the prior the paper's example
//! states (`m_hist = m0`, `P(s, s-h) = P0`); it ignores `Rtd` where the two differ.
//! Observations are the samples `y_k = A0 + A z_k + B ξ_k / sqrt(dt)`: a linear
//! measurement of `z_k` with noise covariance `R / dt`. The estimate after consuming
//! `y_k` is the one-step prediction of `z_{k+1}` (the same information as the Theorem 1
//! filter's `m_{k+1}`).

mod chain;
pub mod diagnostics;
mod ekf;
mod factor;
mod missing;
mod pf;
mod registry;
mod theorem1;

pub use chain::ErlangChain;
pub use ekf::DelayEkf;
pub(crate) use ekf::delayed_components;
pub(crate) use factor::psd_factor;
pub use missing::is_complete;
pub(crate) use missing::{decoupled, filled, observed_inverse};
pub use pf::ParticleFilter;
pub use registry::*;
pub use theorem1::*;

use crate::error::{Error, Result};

use crate::names::named;

/// An estimator: a variant of the Theorem 1 filter, the delay-augmented EKF or the
/// particle filter. Its name table (`"paper"`, `"gaussian-closure"`, …) is the one used
/// by scenario files, the command line, the browser demo and output.
///
/// ```
/// use tdfilter::Estimator;
/// let e: Estimator = "gaussian-closure".parse()?;
/// assert_eq!(e, Estimator::GaussianClosure);
/// assert_eq!(e.to_string(), "gaussian-closure");
/// assert!("kalman".parse::<Estimator>().is_err());
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Estimator {
    /// The paper's equations (20)-(22) (model.md §2). The default.
    #[default]
    Paper,
    /// The Gaussian moment closure (model.md §6; not the paper's equations).
    GaussianClosure,
    /// Hypothesis about the paper's figures: `P(t,t-h)` held at its initial value (model.md §7).
    PaperHeldPtd,
    /// The delay-augmented Kalman filter; exact when no parameter is unknown (model.md §8).
    Ekf,
    /// The bootstrap particle filter (model.md §8).
    Pf,
    /// The linear chain trick: the delay as `k` first-order stages, an extended Kalman
    /// filter on the augmented state (model.md §8; an approximation of the delay).
    ErlangChain,
}

named!(Estimator, "estimator" {
    Paper => "paper", "the paper's Theorem 1 filter, eqs (20)-(22) (model.md §2)";
    GaussianClosure => "gaussian-closure", "Gaussian moment closure of the same system (model.md §6; not the paper's)";
    PaperHeldPtd => "paper-held-ptd", "hypothesis: the paper's filter with P(t,t-h) held at its initial value (model.md §7)";
    Ekf => "ekf", "delay-augmented Kalman filter, exact without unknowns; memory (N + r d)²/2 doubles, r the delayed components (model.md §8)";
    Pf => "pf", "bootstrap particle filter with per-particle delay history (model.md §8)";
    ErlangChain => "erlang-chain", "the linear chain trick: the delay as --stages first-order stages, an EKF without delay (model.md §8; approximate)";
});

impl Estimator {
    /// The variant of the Theorem 1 filter this estimator runs, if it is one.
    pub const fn variant(self) -> Option<Theorem1Variant> {
        match self {
            Estimator::Paper => Some(Theorem1Variant::Paper),
            Estimator::GaussianClosure => Some(Theorem1Variant::GaussianClosure),
            Estimator::PaperHeldPtd => Some(Theorem1Variant::PaperHeldCrossCovariance),
            Estimator::Ekf | Estimator::Pf | Estimator::ErlangChain => None,
        }
    }

    /// Whether it carries the cross-covariance `P(t,t-h)` (the Theorem 1 filters do).
    pub const fn has_cross_covariance(self) -> bool {
        self.variant().is_some()
    }
}

impl From<Theorem1Variant> for Estimator {
    fn from(v: Theorem1Variant) -> Self {
        match v {
            Theorem1Variant::Paper => Estimator::Paper,
            Theorem1Variant::GaussianClosure => Estimator::GaussianClosure,
            Theorem1Variant::PaperHeldCrossCovariance => Estimator::PaperHeldPtd,
        }
    }
}

/// An estimator with its options: what [`crate::estimators::runtime_estimator`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EstimatorSpec {
    /// Which estimator.
    pub estimator: Estimator,
    /// Particles of the particle filter (ignored by the others).
    pub particles: usize,
    /// Seed of the particle filter's random numbers (ignored by the others).
    pub seed: u64,
    /// The run's length in steps, if known: histories longer than it are not allocated.
    pub horizon: Option<usize>,
    /// The most memory the estimator may take, in bytes (checked before allocating).
    pub max_memory: u64,
    /// Stages of the Erlang chain (ignored by the others).
    pub stages: usize,
}

impl EstimatorSpec {
    /// The default number of particles.
    pub const DEFAULT_PARTICLES: usize = 1000;
    /// The default memory limit, 4 GiB.
    pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;
    /// The default number of stages of the Erlang chain.
    pub const DEFAULT_STAGES: usize = 10;

    /// `estimator` with the default particle count and the particle filter's seed derived
    /// from the simulation seed `run_seed` ([`pf_seed`]).
    pub fn new(estimator: Estimator, run_seed: u64) -> Self {
        Self {
            estimator,
            particles: Self::DEFAULT_PARTICLES,
            seed: pf_seed(run_seed),
            horizon: None,
            max_memory: Self::DEFAULT_MAX_MEMORY,
            stages: Self::DEFAULT_STAGES,
        }
    }

    /// The same with `stages` stages for the Erlang chain.
    pub fn stages(self, stages: usize) -> Self {
        Self { stages, ..self }
    }

    /// The same for a run of `steps` steps.
    pub fn horizon(self, steps: usize) -> Self {
        Self {
            horizon: Some(steps),
            ..self
        }
    }

    /// The same with a memory limit of `bytes`.
    pub fn max_memory(self, bytes: u64) -> Self {
        Self {
            max_memory: bytes,
            ..self
        }
    }

    /// The bytes this estimator needs for a state of dimension `n`, `m` observations, a
    /// delay of `d` steps and `r` components of the state read delayed (the histories and,
    /// for the EKF, the augmented covariance), as computed before anything is allocated.
    /// Saturates instead of overflowing.
    pub fn memory_bytes(&self, n: usize, m: usize, d: usize, r: usize) -> u128 {
        let k = self.horizon.map_or(u128::MAX, |h| h as u128);
        let f = 8u128;
        match self.estimator {
            Estimator::Ekf => {
                crate::estimators::DelayEkf::<nalgebra::Dyn, nalgebra::Dyn>::bytes_needed(
                    n, m, d, r,
                )
            }
            Estimator::ErlangChain => {
                let len = n as u128 + r as u128 * self.stages as u128;
                len.saturating_mul(len).saturating_mul(3 * f)
            }
            Estimator::Pf => {
                let (n, d, r) = (n as u128, (d as u128).min(k), r as u128);
                let p = self.particles as u128;
                p.saturating_mul((d + 1).saturating_mul(r) * 2 + 2 * n)
                    .saturating_mul(f)
                    .saturating_add(p * 256)
            }
            _ => {
                let (n, m, d) = (n as u128, m as u128, d as u128);
                let means = (2 * d).min(k) + 1;
                let variances = d.min(k) + 1;
                (means * n + variances * n * n + (d.min(k) + 1) * (m + 1)).saturating_mul(f)
            }
        }
    }

    /// The same with `particles` particles.
    pub fn particles(self, particles: usize) -> Self {
        Self { particles, ..self }
    }
}

/// Refuse options given for estimators that do not take them: `particles` (given or not)
/// is for the particle filter, `stages` for the Erlang chain; naming one for a run or a
/// study without that estimator is an error rather than silently unused.
pub fn check_options(estimators: &[Estimator], particles: bool, stages: bool) -> Result<()> {
    let names = || {
        estimators
            .iter()
            .map(|e| e.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if particles && !estimators.contains(&Estimator::Pf) {
        return Err(Error::Invalid {
            what: "particles".into(),
            message: format!(
                "only the particle filter (pf) takes it, and the estimators are {}",
                names()
            ),
        });
    }
    if stages && !estimators.contains(&Estimator::ErlangChain) {
        return Err(Error::Invalid {
            what: "stages".into(),
            message: format!(
                "only erlang-chain takes it, and the estimators are {}",
                names()
            ),
        });
    }
    Ok(())
}

/// The particle filter's seed for a record simulated with `run_seed`: a fixed mix, so
/// that the filter's random numbers never repeat the simulation's.
pub const fn pf_seed(run_seed: u64) -> u64 {
    run_seed ^ 0x5EED
}
