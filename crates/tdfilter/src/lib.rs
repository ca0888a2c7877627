#![doc = include_str!("../README.md")]
//!
//! ## Layout
//!
//! The folders are the layers, from the ground up; each uses only itself and those
//! before it (`tests/layers.rs` fails on any import that runs back up):
//!
//! * the ground: [`error`], the matrix aliases and the sample's completeness, the column
//!   kinds, then the name checks, the hot-loop kernels, validation and the lag ring;
//! * [`model`]: the user's linear delay system, Theorem 2's extended state, the bilinear
//!   system of Theorem 1, the time grid, the prior, the known input, missing samples'
//!   observation algebra and the simulated truth;
//! * [`estimators`]: the estimator trait and registry (names, options, memory, the
//!   factory), the Gaussian likelihood, the Theorem 1 filter and the estimators of
//!   model.md §8;
//! * [`run`]: the one loop from a source of samples through every estimator to a sink,
//!   the record type, the table layout, thinning;
//! * [`case`]: a validated scenario (system, prior, estimator, truth, grid, input) and the
//!   simulation and record it makes;
//! * [`studies`] (feature `scenario`): the Monte Carlo comparison, identification and
//!   forecasts;
//! * [`io`]: the formats at the boundary, the TOML scenario (feature `scenario`, validated
//!   into a [`case::Validated`]) and CSV (feature `csv`).
#![deny(missing_docs)]

pub mod case;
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
mod types;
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
