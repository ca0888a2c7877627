//! Square-root factors of covariances, for the particle filter's draws.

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
