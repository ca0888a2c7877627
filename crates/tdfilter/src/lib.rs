//! # tdfilter
//!
//! Optimal state filtering and parameter identification for linear stochastic
//! time-delay systems, after M. Basin, P. Shi and D. Calderon-Alvarez, *Optimal State
//! Filtering and Parameter Identification for Linear Stochastic Time-Delay Systems*.
//!
//! The [`mod@filter`] module implements the filter of the paper's Theorem 1 (estimate `m`,
//! variance `P`, cross-covariance `P(t,t-h)`, eqs (3)-(5) = (20)-(22)) on fixed-size
//! nalgebra matrices with a circular delay history; [`mod@extend`] is the extended-state
//! construction of Theorem 2 (unknown parameters appended to the state as Wiener
//! processes); [`simulate`] is an Euler–Maruyama simulator of the delay system, the
//! ground truth. The mathematical contract (one consistent reading of the OCR'd
//! paper, and the discretisation every part shares) is the project's `SPEC.md`.
//!
//! ## Example: the paper's Section 5
//!
//! Build the paper's example through the Theorem 2 construction, simulate it, filter
//! it, and print the parameter estimate:
//!
//! ```
//! use tdfilter::extend::{extend, Entry::{Known as K, Unknown as U}, LinearDelaySystem, ParameterModel};
//! use tdfilter::{Filter, Prior, Simulator, Truth, Matrix, Vector};
//!
//! # fn main() -> Result<(), tdfilter::Error> {
//! // dx1 = x2 dt, dx2 = θ x2(t-h) dt + dW1, dy = x1 dt + dW2, dθ = dW3   (paper (24)-(26))
//! let sys = LinearDelaySystem {
//!     delay: 5.0,
//!     a0: vec![K(0.0), K(0.0)],
//!     a: vec![vec![K(0.0), K(1.0)], vec![K(0.0), K(0.0)]],
//!     a_delay: vec![vec![K(0.0), K(0.0)], vec![K(0.0), U("theta".into())]],
//!     b: vec![vec![0.0], vec![1.0]],
//!     obs_a0: vec![0.0],
//!     obs_a: vec![vec![1.0, 0.0]],
//!     obs_b: vec![vec![1.0]],
//!     intensities: Default::default(),
//! };
//! let extended = extend(&sys)?;
//! println!("{extended}"); // c0, a1, a1d, the a2 terms, G, [A, 0]
//!
//! let (t0, dt) = (0.0, 0.001);
//! let model = extended.to_model::<3, 1>(t0)?;
//! let rows = extended.noise_rows(ParameterModel::Constant);
//! let truth = Truth {
//!     z0: Vector::<3>::new(1000.0, 1000.0, 0.1), // x10 = x20 = 1000, θ = 0.1
//!     z_hist: Vector::<3>::new(1000.0, 1000.0, 0.1),
//!     noise_rows: Vector::<3>::from_column_slice(rows.as_slice()),
//! };
//! let p0 = Matrix::<3, 3>::new(100.0, 10.0, 0.0, 10.0, 100.0, 0.0, 0.0, 0.0, 100.0);
//! let prior = Prior::new(Vector::<3>::new(0.1, 0.1, 0.0), Vector::<3>::new(0.1, 0.1, 0.0), p0, p0)?;
//!
//! let mut sim = Simulator::new(model.clone(), &truth, t0, dt, 1)?;
//! let mut filter = Filter::new(model, &prior, t0, dt)?;
//! for _ in 0..1000 {
//!     let sample = sim.step()?;
//!     filter.step(&sample.y)?;
//! }
//! let s = filter.state();
//! println!("t = {:.3}: θ̂ = {:.4}, var = {:.4}", s.t, s.m[2], s.p[(2, 2)]);
//! # Ok(())
//! # }
//! ```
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

pub mod diagnostics;
pub mod dims;
pub mod error;
pub mod extend;
pub mod filter;
pub mod history;
pub mod model;
pub mod reference;
#[cfg(feature = "scenario")]
pub mod scenario;
pub mod simulate;
mod small;
mod validate;

pub use error::{Error, Result};
pub use extend::{ExtendedModel, LinearDelaySystem, extend};
pub use filter::{Filter, FilterState, Prior, Stepper, Variant};
pub use model::{A2Term, Bilinear, Coefficients, Constant, DelayModel, Frame, Matrix, Vector};
pub use simulate::{Sample, Simulator, Truth};
