//! Missing samples (model.md §10): a component of `y_k` that is NaN was not observed.
//!
//! Every estimator treats an incomplete sample the same way: the observation equation is
//! restricted to the observed components `O_k`, `dy_O = (A0_O + A_O z) dt + B_O dW2`, whose
//! noise covariance is the principal submatrix `R_OO` of `R = B Bᵀ`. The estimators are
//! written for the full `M`-vector, so the restriction is expressed by two `M x M` matrices
//! built here:
//!
//! * `observed_inverse`: `E = R_OO⁻¹` embedded in `M x M` with zeros in the rows and
//!   columns of the missing components. `Aᵀ E A = A_Oᵀ R_OO⁻¹ A_O`, `P Aᵀ E` is the gain of the
//!   observed components and has zero columns for the others.
//! * `decoupled`: `R̃`, equal to `R_OO` on the observed block, the identity on the missing
//!   diagonal and zero between the two. With the missing rows of `A`, `A0` and of the sample
//!   set to zero, `A Σ Aᵀ + R̃ / dt` is block diagonal, `log det` of it is that of the
//!   observed block, and a Kalman update or a Gaussian weight with it is exactly that of
//!   the observed components alone.
//!
//! A sample with nothing observed gives `E = 0`: no innovation, no information, and no
//! change in the log-likelihood.

use crate::error::Result;
use crate::model::{MatrixOf, VectorOf, spd_inverse};
use nalgebra::{DefaultAllocator, Dim, U1, allocator::Allocator};

/// Whether every component of the sample was observed (no NaN).
#[inline(always)]
pub fn is_complete(y: &[f64]) -> bool {
    // A fold keeps the common case branch-free.
    y.iter().fold(true, |ok, v| ok & !v.is_nan())
}

/// The sample with its missing components set to zero (so that products with the zero
/// rows of [`observed_inverse`] stay zero instead of NaN).
#[inline]
pub(crate) fn filled<O: Dim>(o: O, y: &[f64]) -> VectorOf<O>
where
    DefaultAllocator: Allocator<O>,
{
    VectorOf::<O>::from_fn_generic(o, U1, |i, _| if y[i].is_nan() { 0.0 } else { y[i] })
}

/// `R̃`: `R_OO` on the components `observed(i)`, the identity on the others, zero between.
pub(crate) fn decoupled<O: Dim>(
    r: &MatrixOf<O, O>,
    observed: impl Fn(usize) -> bool,
) -> MatrixOf<O, O>
where
    DefaultAllocator: Allocator<O, O>,
{
    let o = r.shape_generic().0;
    MatrixOf::<O, O>::from_fn_generic(o, o, |i, j| match (observed(i), observed(j)) {
        (true, true) => r[(i, j)],
        _ if i == j => 1.0,
        _ => 0.0,
    })
}

/// `E = R_OO⁻¹` embedded in `M x M` (zeros for the missing components); `what` names `R`
/// in the error should `R_OO` not be positive definite (it is whenever `R` is).
pub(crate) fn observed_inverse<O: Dim>(
    r: &MatrixOf<O, O>,
    observed: impl Fn(usize) -> bool + Copy,
    what: &str,
) -> Result<MatrixOf<O, O>>
where
    DefaultAllocator: Allocator<O, O> + Allocator<O>,
{
    let mut e = spd_inverse(decoupled(r, observed), what)?;
    for i in 0..e.nrows() {
        if !observed(i) {
            e[(i, i)] = 0.0;
        }
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Dyn};

    #[test]
    fn the_embedded_inverse_is_that_of_the_observed_block() {
        let r = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let observed = |i: usize| i != 1;
        let e = observed_inverse(&r, observed, "R").unwrap();
        let block = DMatrix::from_row_slice(2, 2, &[4.0, 0.5, 0.5, 2.0]);
        let inv = block.try_inverse().unwrap();
        for (a, i) in [(0, 0), (1, 2)] {
            for (b, j) in [(0, 0), (1, 2)] {
                approx::assert_relative_eq!(e[(i, j)], inv[(a, b)], max_relative = 1e-14);
            }
        }
        assert!(e.row(1).iter().chain(e.column(1).iter()).all(|v| *v == 0.0));
        let none = observed_inverse(&r, |_| false, "R").unwrap();
        assert!(none.iter().all(|v| *v == 0.0));
        assert_eq!(
            filled(Dyn(3), &[1.0, f64::NAN, 2.0]).as_slice(),
            &[1.0, 0.0, 2.0]
        );
        assert!(is_complete(&[1.0, f64::INFINITY]) && !is_complete(&[1.0, f64::NAN]));
    }
}
