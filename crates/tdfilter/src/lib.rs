#![doc = include_str!("../README.md")]
//!
//! ## Layout
//!
//! * [`model`]: the Theorem 1 system, the sparse `a2`, the [`Coefficients`] trait;
//! * [`mod@extend`]: Theorem 2, `LinearDelaySystem -> ExtendedModel -> DelayModel`;
//! * [`history`]: the ring buffer; [`mod@filter`]: the step; [`simulate`]: the truth;
//! * [`diagnostics`]: the `|Ptd_ij| <= sqrt(P_ii P_jj(t-h))` bound and the smallest eigenvalue of `P`;
//! * [`mod@reference`]: the delay-augmented EKF and the particle filter (yardsticks);
//! * [`dims`]: the single runtime-size → const-generic dispatch point;
//! * `scenario` (feature `scenario`): the TOML schema of the CLI and its validation.
#![deny(missing_docs)]

#[cfg(feature = "scenario")]
pub mod compare;
#[cfg(feature = "csv")]
pub mod csv;
pub mod diagnostics;
pub mod dims;
pub mod error;
pub mod estimator;
pub mod exact;
pub mod extend;
pub mod filter;
#[cfg(feature = "scenario")]
pub mod fit;
#[doc(hidden)]
pub mod history;
pub mod missing;
pub mod model;
mod names;
pub mod reference;
pub mod run;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod simulate;
mod small;
#[doc = include_str!("../docs/model.md")]
pub mod theory {}
mod validate;

pub use error::{Error, Result};
pub use estimator::{Estimator, EstimatorSpec};
pub use extend::{ExtendedModel, LinearDelaySystem, extend};
pub use filter::{Filter, FilterState, Grid, Prior, Stepper, Variant};
pub use model::{
    A2Term, Alloc, Bilinear, Coefficients, Constant, DelayModel, Frame, Matrix, MatrixOf, Vector,
    VectorOf,
};
pub use nalgebra::{self, Const, Dyn};
pub use simulate::{Sample, Simulator, Truth};
