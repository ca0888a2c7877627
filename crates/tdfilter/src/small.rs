//! Small fixed-size kernels for the filter's hot loop.
//!
//! Each computes exactly what the corresponding nalgebra expression computes — the same
//! products summed in the same order, so results are bit-identical — but is forced inline
//! and works on the plain column arrays. Inside a crate that instantiates the filter for
//! every size up to 12 (the runtime-dimension dispatch), the compiler otherwise leaves
//! nalgebra's generic product and constructor out of line, which costs the runtime path
//! about a third of its speed. The tests below check the bit-identity.

use crate::model::Matrix;
use nalgebra::ArrayStorage;

/// The matrix whose entry `(r, c)` is `f(r, c)`, as `Matrix::from_fn`.
#[inline(always)]
pub(crate) fn build<const R: usize, const C: usize>(
    mut f: impl FnMut(usize, usize) -> f64,
) -> Matrix<R, C> {
    let mut data = [[0.0; R]; C];
    for (c, column) in data.iter_mut().enumerate() {
        for (r, x) in column.iter_mut().enumerate() {
            *x = f(r, c);
        }
    }
    Matrix::from_array_storage(ArrayStorage(data))
}

/// `a b`, bit-identical to nalgebra's `a * b`: each column of the result is
/// `a[:,0] b[0,c] + a[:,1] b[1,c] + …`, summed left to right.
#[inline(always)]
pub(crate) fn mul<const R: usize, const C: usize, const K: usize>(
    a: &Matrix<R, K>,
    b: &Matrix<K, C>,
) -> Matrix<R, C> {
    combine_columns(a, |k, c| b[(k, c)])
}

/// `a bᵀ` without forming `bᵀ`, bit-identical to nalgebra's `a * b.transpose()`.
#[inline(always)]
pub(crate) fn mul_tr<const R: usize, const C: usize, const K: usize>(
    a: &Matrix<R, K>,
    b: &Matrix<C, K>,
) -> Matrix<R, C> {
    combine_columns(a, |k, c| b[(c, k)])
}

/// The matrix whose column `c` is `Σ_k a[:,k] x(k, c)`, summed left to right with the
/// first term not added to zero (as nalgebra's `gemv`).
#[inline(always)]
fn combine_columns<const R: usize, const C: usize, const K: usize>(
    a: &Matrix<R, K>,
    x: impl Fn(usize, usize) -> f64,
) -> Matrix<R, C> {
    let mut out = [[0.0; R]; C];
    for (c, column) in out.iter_mut().enumerate() {
        for (k, a_column) in a.data.0.iter().enumerate() {
            let scale = x(k, c);
            for (y, a_rk) in column.iter_mut().zip(a_column) {
                *y = if k == 0 {
                    a_rk * scale
                } else {
                    a_rk * scale + *y
                };
            }
        }
    }
    Matrix::from_array_storage(ArrayStorage(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn matrix<const R: usize, const C: usize>(v: &[f64]) -> Matrix<R, C> {
        Matrix::from_iterator(v.iter().copied().cycle().skip(R + C))
    }

    proptest! {
        // Bit-identity with nalgebra's operators is the point, so `==` on the results.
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
            prop_assert_eq!(build::<3, 4>(|r, c| a[(r, c % 3)] - c as f64), Matrix::<3, 4>::from_fn(|r, c| a[(r, c % 3)] - c as f64));
        }
    }
}
