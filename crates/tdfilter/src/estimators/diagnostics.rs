//! Covariance diagnostics, available for every estimator.
//!
//! A cross-covariance must satisfy the Cauchy–Schwarz bound
//! `|Ptd_ij| <= sqrt(P_ii(t) P_jj(t-h))`, and a variance must be positive
//! semi-definite. [`covariance_diagnostics`] measures how far a filter state is from
//! both; [`Worst`] keeps the worst values over a run.

use nalgebra::DMatrix;

/// Diagnostics of one filter state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CovarianceDiagnostics {
    /// `max_ij |Ptd_ij| / sqrt(P_ii(t) P_jj(t-h))`: above 1 violates the bound
    /// (`NaN` when the estimator carries no `P(t,t-h)`; `inf` when a bound is 0 but `Ptd_ij` is not).
    pub ptd_bound_ratio: f64,
    /// The smallest eigenvalue of `P(t)`: negative means `P` is not a covariance.
    pub min_eig_p: f64,
}

/// Diagnostics of `P` (column-major `n x n`) and, when given, of `Ptd` against `P` and `P(t-h)`.
pub fn covariance_diagnostics(
    n: usize,
    p: &[f64],
    ptd: Option<&[f64]>,
    p_delayed: Option<&[f64]>,
) -> CovarianceDiagnostics {
    let pm = DMatrix::from_column_slice(n, n, p);
    let min_eig_p = pm
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let ptd_bound_ratio = match (ptd, p_delayed) {
        (Some(x), Some(pd)) => {
            let mut worst: f64 = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let v = x[j * n + i].abs();
                    let bound = (p[i * n + i].max(0.0) * pd[j * n + j].max(0.0)).sqrt();
                    let r = if bound > 0.0 {
                        v / bound
                    } else if v > 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    };
                    worst = worst.max(r);
                }
            }
            worst
        }
        _ => f64::NAN,
    };
    CovarianceDiagnostics {
        ptd_bound_ratio,
        min_eig_p,
    }
}

/// The worst diagnostics seen over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Worst {
    /// The largest `ptd_bound_ratio`, and the time it occurred.
    pub ptd_bound_ratio: (f64, f64),
    /// The smallest `min_eig_p`, and the time it occurred.
    pub min_eig_p: (f64, f64),
}

impl Default for Worst {
    fn default() -> Self {
        Self {
            ptd_bound_ratio: (f64::NAN, f64::NAN),
            min_eig_p: (f64::INFINITY, f64::NAN),
        }
    }
}

impl Worst {
    /// Take the diagnostics at time `t` into account.
    pub fn add(&mut self, t: f64, d: &CovarianceDiagnostics) {
        if !d.ptd_bound_ratio.is_nan()
            && (self.ptd_bound_ratio.0.is_nan() || d.ptd_bound_ratio > self.ptd_bound_ratio.0)
        {
            self.ptd_bound_ratio = (d.ptd_bound_ratio, t);
        }
        if d.min_eig_p < self.min_eig_p.0 {
            self.min_eig_p = (d.min_eig_p, t);
        }
    }
}

/// Whether the column-major `n x n` symmetric `p` is positive semi-definite, to a
/// tolerance of `1e-12` times its largest variance: a Cholesky factorisation of
/// `P + tol I` (`O(n³/6)`, into `scratch`, so nothing is allocated once it has grown).
pub fn is_positive_semidefinite(n: usize, p: &[f64], scratch: &mut Vec<f64>) -> bool {
    let scale = (0..n).fold(0.0_f64, |a, i| a.max(p[i * n + i].abs()));
    let tol = 1e-12 * scale.max(f64::MIN_POSITIVE);
    scratch.clear();
    scratch.extend_from_slice(&p[..n * n]);
    let l = scratch.as_mut_slice();
    for j in 0..n {
        let mut d = l[j * n + j] + tol;
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = l[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s / d;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positive_semidefinite_test_agrees_with_the_eigenvalues() {
        let mut scratch = Vec::new();
        let cases: [(&[f64], bool); 5] = [
            (&[2.0, 1.0, 1.0, 2.0], true),
            (&[1.0, 1.0, 1.0, 1.0], true), // singular, PSD
            (&[1.0, 2.0, 2.0, 1.0], false),
            (&[0.0, 0.0, 0.0, 0.0], true),
            (&[-1e-3, 0.0, 0.0, 1.0], false),
        ];
        for (p, psd) in cases {
            assert_eq!(is_positive_semidefinite(2, p, &mut scratch), psd, "{p:?}");
            let min = covariance_diagnostics(2, p, None, None).min_eig_p;
            assert_eq!(min >= -1e-12, psd, "{p:?}: {min}");
        }
    }
}
