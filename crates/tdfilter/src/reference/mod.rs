//! Reference estimators on the same discretised model (model.md §4): yardsticks for the
//! paper's filter, not replacements for it.
//!
//! * [`DelayEkf`]: the Kalman filter of the delay-augmented state
//!   `[z_k, z_{k-1}, .., z_{k-d}]`, with the bilinear term linearised at the estimate
//!   (EKF). Without unknown parameters (no `a2`) it is the exact optimal filter of the
//!   discretised linear delay system.
//! * [`ParticleFilter`]: a bootstrap particle filter with a per-particle delay
//!   history; with enough particles it approximates the conditional mean `E[z | Y]`.
//!
//! Both read the filter's [`Prior`](crate::Prior) the same way: the initial function
//! is constant, `φ(s) = z(t0) + (m_hist - m0)` for `s ∈ [t0-h, t0)`, with
//! `z(t0) ~ N(m0, P0)`. That is the prior the paper's example states (`m_hist = m0`,
//! `P(s, s-h) = P0`); it ignores `Rtd` where the two differ.
//!
//! Observations are the samples `y_k = A0 + A z_k + B ξ_k / sqrt(dt)`: a linear
//! measurement of `z_k` with noise covariance `R / dt`. The estimate after consuming
//! `y_k` is the one-step prediction of `z_{k+1}` (the same information as the paper
//! filter's `m_{k+1}`).

mod chain;
mod ekf;
mod pf;

pub use chain::ErlangChain;
pub use ekf::DelayEkf;
pub(crate) use ekf::delayed_components;
pub use pf::ParticleFilter;

use crate::error::{Error, Result};
use crate::model::MatrixOf;
use nalgebra::{DefaultAllocator, Dim, allocator::Allocator};

/// The lower Cholesky factor of a symmetric positive semi-definite `P` (jittered if singular).
pub(crate) fn psd_factor<D: Dim>(p: &MatrixOf<D, D>, what: &str) -> Result<MatrixOf<D, D>>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    if let Some(c) = p.clone().cholesky() {
        return Ok(c.l());
    }
    let nd = p.shape_generic().0;
    let f = singular_factor(nd.value(), p.as_slice(), what)?;
    Ok(MatrixOf::<D, D>::from_column_slice_generic(nd, nd, &f))
}

/// `V Λ^{1/2}` from the (runtime-size) symmetric eigendecomposition of a singular `P`.
fn singular_factor(n: usize, p: &[f64], what: &str) -> Result<Vec<f64>> {
    let p = nalgebra::DMatrix::from_column_slice(n, n, p);
    let eig = p.clone().symmetric_eigen();
    if eig
        .eigenvalues
        .iter()
        .any(|l| *l < -1e-9 * p.amax().max(1.0))
    {
        return Err(Error::NotPositiveSemiDefinite {
            what: what.into(),
            reason: "negative eigenvalue".into(),
        });
    }
    let sqrt = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    let f = &eig.eigenvectors * nalgebra::DMatrix::from_diagonal(&sqrt);
    Ok(f.as_slice().to_vec())
}
