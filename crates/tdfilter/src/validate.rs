//! Checks shared by every constructor at the boundary (finite numbers, shapes, covariances).

use crate::error::{Error, Num, Result};
use crate::types::MatrixOf;
use nalgebra::{DMatrix, DefaultAllocator, Dim, Matrix, RawStorage, allocator::Allocator};

/// A matrix written as a list of rows must have `n` rows of `m` entries. Rows of
/// different lengths are [`Error::RaggedRows`], naming each row whose length is not `m`
/// (the first five); rows of one length the wrong shape, [`Error::Shape`].
pub(crate) fn rows<T>(what: &str, rows: &[Vec<T>], n: usize, m: usize) -> Result<()> {
    let first = rows.first().map_or(m, Vec::len);
    if rows.iter().any(|r| r.len() != first) {
        let bad: Vec<String> = rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.len() != m)
            .map(|(i, r)| format!("row {i} has {}", r.len()))
            .collect();
        let more = bad.len().saturating_sub(5);
        let mut rows_found = bad[..bad.len().min(5)].join(", ");
        if more > 0 {
            rows_found.push_str(&format!(" and {more} more"));
        }
        return Err(Error::RaggedRows {
            what: what.into(),
            expected_rows: n,
            expected_cols: m,
            rows: rows_found,
        });
    }
    if rows.len() != n || first != m {
        return Err(Error::Shape {
            what: what.into(),
            expected_rows: n,
            expected_cols: m,
            found_rows: rows.len(),
            found_cols: if rows.is_empty() { 0 } else { first },
        });
    }
    Ok(())
}

/// Every entry of a column-major matrix with `rows` rows must be finite.
pub(crate) fn finite(what: &str, values: &[f64], rows: usize) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(pos) => {
            let index = if rows <= 1 || values.len() == rows {
                format!("[{pos}]")
            } else {
                format!("[{}][{}]", pos % rows, pos / rows)
            };
            Err(Error::NonFinite {
                what: what.into(),
                index,
                value: values[pos],
            })
        }
    }
}

/// The matrix (any storage, fixed or runtime size) must have the given shape.
pub(crate) fn shape<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    what: &str,
    m: &Matrix<f64, R, C, S>,
    rows: usize,
    cols: usize,
) -> Result<()> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(Error::Shape {
            what: what.into(),
            expected_rows: rows,
            expected_cols: cols,
            found_rows: m.nrows(),
            found_cols: m.ncols(),
        })
    }
}

/// The matrix must be square, symmetric (to 1e-9 relative) and positive semi-definite
/// (smallest eigenvalue >= -1e-9 times the largest magnitude).
pub(crate) fn symmetric_psd(what: &str, m: &DMatrix<f64>) -> Result<()> {
    shape(what, m, m.nrows(), m.nrows())?;
    finite(what, m.as_slice(), m.nrows())?;
    let scale = m
        .iter()
        .fold(0.0_f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    for i in 0..m.nrows() {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                return Err(Error::NotPositiveSemiDefinite {
                    what: what.into(),
                    reason: format!(
                        "not symmetric: [{i}][{j}] = {} but [{j}][{i}] = {}",
                        Num(m[(i, j)]),
                        Num(m[(j, i)])
                    ),
                });
            }
        }
    }
    let eig = m.clone().symmetric_eigenvalues();
    let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
    if min < -1e-9 * scale {
        return Err(Error::NotPositiveSemiDefinite {
            what: what.into(),
            reason: format!("it has the negative eigenvalue {}", Num(min)),
        });
    }
    Ok(())
}

/// Whether every diagonal entry (variance) is `>= 0`: branch-free.
#[inline]
pub(crate) fn nonnegative_diagonal<D: Dim>(p: &MatrixOf<D, D>) -> bool
where
    DefaultAllocator: Allocator<D, D>,
{
    (0..p.nrows()).fold(true, |ok, i| ok & (p[(i, i)] >= 0.0))
}

/// Whether every value is finite: branch-free, one pass that the compiler vectorises.
///
/// A value is NaN or infinite exactly when its exponent bits are all ones; adding one to
/// the exponent field then carries into bit 63, and the OR of all those sums keeps it.
#[inline]
pub(crate) fn all_finite(values: &[f64]) -> bool {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    const EXPONENT_ONE: u64 = 0x0010_0000_0000_0000;
    let carries = values.iter().fold(0u64, |acc, v| {
        acc | ((v.to_bits() & EXPONENT) + EXPONENT_ONE)
    });
    carries >> 63 == 0
}
