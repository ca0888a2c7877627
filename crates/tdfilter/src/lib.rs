#![doc = include_str!("../README.md")]
//!
//! ## Layout
//!
//! The folders are the layers, each using only those above it:
//!
//! * [`model`]: the user's linear delay system, Theorem 2's extended state, the bilinear
//!   system of Theorem 1, the time grid, the prior and the simulated truth;
//! * [`estimators`]: the estimator trait and registry (names, options, memory, the
//!   factory), the Theorem 1 filter and the three estimators of model.md §8;
//! * [`run`]: the one loop from a source of samples through every estimator to a sink,
//!   the record type, the table layout, thinning;
//! * [`studies`] (feature `scenario`): the Monte Carlo comparison and identification;
//! * [`io`]: the TOML scenario (feature `scenario`) and CSV (feature `csv`).
#![deny(missing_docs)]

mod columns;
pub mod error;
pub mod estimators;
pub mod io;
pub mod model;
mod names;
mod ring;
pub mod run;
mod small;
#[cfg(feature = "scenario")]
pub mod studies;
#[doc = include_str!("../docs/model.md")]
pub mod theory {}
mod validate;

pub use error::{Error, Result};
pub use estimators::{Estimator, EstimatorSpec, Filter, FilterState, Stepper, Theorem1Variant};
pub use model::{
    A2Term, Alloc, Bilinear, Coefficients, ConstantCoefficients, DelayModel, ExtendedModel, Grid,
    LinearDelaySystem, Matrix, MatrixOf, Prior, Sample, Simulator, Truth, Vector, VectorOf, extend,
};
pub use nalgebra::{self, Const, Dyn};
