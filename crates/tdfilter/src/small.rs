//! The filter's hot-loop kernels, generic over nalgebra's dimensions.
//!
//! Each computes exactly what the corresponding nalgebra expression computes — the same
//! products summed in the same order, so results are bit-identical (tested below) — but
//! is forced inline and works on the plain column-major slices, so that for fixed sizes
//! (`Const<N>`) the loops have constant bounds and unroll like hand-written code, and
//! for runtime sizes (`Dyn`) they are ordinary loops over one allocation per result.

use crate::types::MatrixOf;
use nalgebra::{DefaultAllocator, Dim, allocator::Allocator};

/// The `r x c` matrix whose entry `(i, j)` is `f(i, j)`, as `Matrix::from_fn`.
#[inline(always)]
pub(crate) fn build<R: Dim, C: Dim>(
    r: R,
    c: C,
    mut f: impl FnMut(usize, usize) -> f64,
) -> MatrixOf<R, C>
where
    DefaultAllocator: Allocator<R, C>,
{
    let mut out = MatrixOf::<R, C>::zeros_generic(r, c);
    let rows = r.value();
    for (j, column) in out.as_mut_slice().chunks_exact_mut(rows).enumerate() {
        for (i, x) in column.iter_mut().enumerate() {
            *x = f(i, j);
        }
    }
    out
}

/// `a b`, bit-identical to nalgebra's `a * b`: each column of the result is
/// `a[:,0] b[0,c] + a[:,1] b[1,c] + …`, summed left to right.
#[inline(always)]
pub(crate) fn mul<R: Dim, K: Dim, C: Dim>(a: &MatrixOf<R, K>, b: &MatrixOf<K, C>) -> MatrixOf<R, C>
where
    DefaultAllocator: Allocator<R, K> + Allocator<K, C> + Allocator<R, C>,
{
    combine_columns(a, b.shape_generic().1, |k, c| b[(k, c)])
}

/// `a bᵀ` without forming `bᵀ`, bit-identical to nalgebra's `a * b.transpose()`.
#[inline(always)]
pub(crate) fn mul_tr<R: Dim, K: Dim, C: Dim>(
    a: &MatrixOf<R, K>,
    b: &MatrixOf<C, K>,
) -> MatrixOf<R, C>
where
    DefaultAllocator: Allocator<R, K> + Allocator<C, K> + Allocator<R, C>,
{
    combine_columns(a, b.shape_generic().0, |k, c| b[(c, k)])
}

/// The matrix whose column `c` is `Σ_k a[:,k] x(k, c)`, summed left to right with the
/// first term not added to zero (as nalgebra's `gemv`).
#[inline(always)]
fn combine_columns<R: Dim, K: Dim, C: Dim>(
    a: &MatrixOf<R, K>,
    c: C,
    x: impl Fn(usize, usize) -> f64,
) -> MatrixOf<R, C>
where
    DefaultAllocator: Allocator<R, K> + Allocator<R, C>,
{
    let r = a.shape_generic().0;
    let rows = r.value();
    let mut out = MatrixOf::<R, C>::zeros_generic(r, c);
    let a = a.as_slice();
    for (ci, column) in out.as_mut_slice().chunks_exact_mut(rows).enumerate() {
        for (k, a_column) in a.chunks_exact(rows).enumerate() {
            let scale = x(k, ci);
            for (y, a_rk) in column.iter_mut().zip(a_column) {
                *y = if k == 0 {
                    a_rk * scale
                } else {
                    a_rk * scale + *y
                };
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Matrix;
    use nalgebra::{Const, DMatrix, Dyn};
    use proptest::prelude::*;

    fn matrix<const R: usize, const C: usize>(v: &[f64]) -> Matrix<R, C> {
        Matrix::from_iterator(v.iter().copied().cycle().skip(R + C))
    }

    fn dynamic<const R: usize, const C: usize>(m: &Matrix<R, C>) -> DMatrix<f64> {
        DMatrix::from_column_slice(R, C, m.as_slice())
    }

    proptest! {
        // Bit-identity with nalgebra's operators is the point, so `==` on the results,
        // for fixed and runtime sizes alike.
        #[test]
        fn kernels_equal_nalgebra(v in prop::collection::vec(-1e3..1e3f64, 2..40)) {
            let (a, b) = (matrix::<3, 3>(&v), matrix::<3, 3>(&v[v.len() / 2..]));
            prop_assert_eq!(mul(&a, &b), a * b);
            prop_assert_eq!(mul_tr(&a, &b), a * b.transpose());
            let (c, d) = (matrix::<4, 2>(&v), matrix::<2, 5>(&v));
            prop_assert_eq!(mul(&c, &d), c * d);
            let e = matrix::<5, 2>(&v[1..]);
            prop_assert_eq!(mul_tr(&c, &e), c * e.transpose());
            let x = matrix::<2, 1>(&v);
            prop_assert_eq!(mul(&c, &x), c * x);
            prop_assert_eq!(
                build(Const::<3>, Const::<4>, |r, c| a[(r, c % 3)] - c as f64),
                Matrix::<3, 4>::from_fn(|r, c| a[(r, c % 3)] - c as f64)
            );
            let (cd, dd, ed) = (dynamic(&c), dynamic(&d), dynamic(&e));
            let same = |x: &DMatrix<f64>, y: &[f64]| x.as_slice() == y;
            prop_assert!(same(&mul(&cd, &dd), (c * d).as_slice()));
            prop_assert!(same(&mul_tr(&cd, &ed), (c * e.transpose()).as_slice()));
            let built = build(Dyn(3), Dyn(4), |r, c| a[(r, c % 3)] - c as f64);
            prop_assert!(same(&built, Matrix::<3, 4>::from_fn(|r, c| a[(r, c % 3)] - c as f64).as_slice()));
        }
    }
}
