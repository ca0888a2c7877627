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
mod gaussian;
mod integration;
mod pf;
mod point;
mod registry;
mod runtime;
mod steady;
mod theorem1;
mod variants;

pub use crate::model::is_complete;
pub(crate) use crate::model::{decoupled, filled, observed_inverse};
pub use chain::ErlangChain;
pub use ekf::DelayEkf;
pub(crate) use factor::psd_factor;
pub use integration::{OnIntegrationGrid, SimulatorOnIntegrationGrid};
pub use pf::ParticleFilter;
pub use point::{MAX_SUBSTEPS, PointFilter, SUBSTEP_ACCURACY, substeps};
pub use registry::*;
pub use runtime::*;
pub use steady::STEADY_TOLERANCE;
pub use theorem1::*;

pub(crate) use crate::error::no_input;
