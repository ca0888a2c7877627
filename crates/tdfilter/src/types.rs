//! The types every layer shares: nalgebra's matrices of `f64` over fixed (`Const<N>`) or
//! runtime (`Dyn`) dimensions, and a sample of the record (a slice, NaN where a component
//! was not observed, model.md §10).

use nalgebra::{OMatrix, OVector, SMatrix, SVector};

/// A fixed-size column vector of `f64` (`VectorOf<Const<N>>`).
pub type Vector<const N: usize> = SVector<f64, N>;
/// A fixed-size `R x C` matrix of `f64` (`MatrixOf<Const<R>, Const<C>>`).
pub type Matrix<const R: usize, const C: usize> = SMatrix<f64, R, C>;
/// A column vector of `f64` of dimension `D`: `Const<N>` (fixed, on the stack) or `Dyn`.
pub type VectorOf<D> = OVector<f64, D>;
/// An `R x C` matrix of `f64` of dimensions `Const<N>` or `Dyn`.
pub type MatrixOf<R, C> = OMatrix<f64, R, C>;

/// Whether every component of the sample was observed (no NaN).
#[inline(always)]
pub fn is_complete(y: &[f64]) -> bool {
    // A fold keeps the common case branch-free.
    y.iter().fold(true, |ok, v| ok & !v.is_nan())
}
