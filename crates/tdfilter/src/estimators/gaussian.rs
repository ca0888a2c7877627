//! The Gaussian likelihood every estimator computes (model.md §9): the predictive density of a
//! sample against the no-signal model, and the inverse and log-determinant of a covariance.

use crate::error::{Error, Result};
use crate::model::{Grid, MatrixOf, VectorOf};
use nalgebra::{DefaultAllocator, Dim};

/// `log N(y; A0 + A m, S) − log N(y; 0, R/dt)` of a sample `y` with innovation `ν`: the
/// exact predictive density against the no-signal model (the 2π terms and the Jacobian of
/// `Δy = y dt` cancel; model.md §9), from `((R/dt)⁻¹, log det(R/dt))` and `(S⁻¹, log det S)`.
pub(crate) fn loglik_term<O: Dim>(
    y: &VectorOf<O>,
    (r_inv, r_logdet): (&MatrixOf<O, O>, f64),
    nu: &VectorOf<O>,
    (s_inv, s_logdet): (&MatrixOf<O, O>, f64),
) -> f64
where
    DefaultAllocator: nalgebra::allocator::Allocator<O, O>
        + nalgebra::allocator::Allocator<O>
        + nalgebra::allocator::Allocator<nalgebra::U1, O>,
{
    0.5 * ((y.transpose() * r_inv * y)[(0, 0)] + r_logdet
        - (nu.transpose() * s_inv * nu)[(0, 0)]
        - s_logdet)
}

/// `S⁻¹` and `log det S` of the innovation covariance at step `k`, or the divergence there.
pub(crate) fn innovation_inverse<O: Dim>(
    s: MatrixOf<O, O>,
    k: usize,
    grid: &Grid,
) -> Result<(MatrixOf<O, O>, f64)>
where
    DefaultAllocator: nalgebra::allocator::Allocator<O, O> + nalgebra::allocator::Allocator<O>,
{
    inverse_and_logdet(s, "innovation covariance").map_err(|_| Error::Diverged {
        step: k,
        time: grid.time(k),
        quantity: "the innovation covariance is not positive definite",
    })
}

/// `S⁻¹` and `log det S` of a symmetric positive definite `S`, by one Cholesky factorisation.
pub(crate) fn inverse_and_logdet<O: Dim>(
    s: MatrixOf<O, O>,
    what: &str,
) -> Result<(MatrixOf<O, O>, f64)>
where
    DefaultAllocator: nalgebra::allocator::Allocator<O, O> + nalgebra::allocator::Allocator<O>,
{
    let chol = s
        .cholesky()
        .ok_or_else(|| Error::NotPositiveDefinite { what: what.into() })?;
    let logdet = cholesky_logdet(&chol);
    Ok((chol.inverse(), logdet))
}

/// `log det S = 2 Σ ln L_ii` from the Cholesky factor `L` of `S`.
pub(crate) fn cholesky_logdet<O: Dim>(chol: &nalgebra::Cholesky<f64, O>) -> f64
where
    DefaultAllocator: nalgebra::allocator::Allocator<O, O> + nalgebra::allocator::Allocator<O>,
{
    2.0 * chol
        .l_dirty()
        .diagonal()
        .iter()
        .map(|v| v.ln())
        .sum::<f64>()
}
