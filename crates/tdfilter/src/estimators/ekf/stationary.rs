//! The stationary law of a linear model's augmented state (model.md §8): the start of the
//! Chandrasekhar recursion where the prior is stationary.

use super::*;

/// The stationary law of the augmented state `[z; w_{k-d}, .., w_{k-1}]` (dense, `len x len`).
pub(super) struct StationaryLaw {
    pub(super) mean: nalgebra::DVector<f64>,
    pub(super) covariance: nalgebra::DMatrix<f64>,
}

/// The largest augmented state whose stationary law is solved (dense `O(len³)` per
/// doubling step, four `len x len` matrices).
pub(super) const MAX_STATIONARY_LEN: usize = 2000;

/// The stationary law of the discretised linear delay system (model.md §2, "The start"):
/// the mean `μ` with `(a1 + Σ_i a1d_i) μ = −c0` in every lag, and the covariance `Σ = F Σ Fᵀ +
/// Q̃` (`Q̃` the step's noise on `z`: `Q dt`, or `Q_δ` of the exact transition), solved by doubling (`Σ ← Σ + A Σ Aᵀ`, `A ← A²`, from `A = F`,
/// `Σ = Q̃`, until the increment is below `1e-16` of `Σ` and `F^(2^j)` below `1e-8`);
/// refused when the powers of `F` do not vanish (an eigenvalue of modulus `>= 1`).
pub(super) fn stationary_law<D: Dim, O: Dim>(
    frame: &Frame<D, O>,
    f0: &MatrixOf<D, D>,
    reads: &[LagRead<D>],
    a1d_sum: &MatrixOf<D, D>,
    delayed: &[usize],
    len: usize,
    q_step: &MatrixOf<D, D>,
) -> Result<StationaryLaw>
where
    DefaultAllocator: Alloc<D, O>,
{
    use nalgebra::{DMatrix, DVector};
    let n = f0.nrows();
    let refuse = |message: String| Error::Invalid {
        what: "filter.start = \"stationary\"".into(),
        message,
    };
    if len > MAX_STATIONARY_LEN {
        return Err(refuse(format!(
            "the augmented state has {len} entries, above {MAX_STATIONARY_LEN}: its stationary law (a dense Lyapunov equation) is not solved; take a coarser dt or another start"
        )));
    }
    let mut f = DMatrix::zeros(len, len);
    let mut e = vec![0.0; len];
    for j in 0..len {
        e.fill(0.0);
        e[j] = 1.0;
        transition(&mut e, n, delayed, f0, reads);
        f.column_mut(j).copy_from_slice(&e);
    }
    let unstable = |modulus: String| {
        refuse(format!(
            "the model is not stable (the discretised transition has an eigenvalue of modulus {modulus}): it has no stationary law; take start = \"diffuse\" or \"constant\""
        ))
    };
    let a_sum = DMatrix::from_fn(n, n, |i, j| frame.a1[(i, j)] + a1d_sum[(i, j)]);
    let c0 = DVector::from_fn(n, |i, _| -frame.c0[i]);
    let mu = a_sum
        .lu()
        .solve(&c0)
        .ok_or_else(|| refuse("a1 + a1d is singular: the stationary mean is not defined".into()))?;
    let mut mean = DVector::zeros(len);
    for i in 0..len {
        mean[i] = if i < n {
            mu[i]
        } else {
            mu[delayed[(i - n) % delayed.len()]]
        };
    }
    let mut sigma = DMatrix::zeros(len, len);
    for i in 0..n {
        for j in 0..n {
            sigma[(i, j)] = q_step[(i, j)];
        }
    }
    // A = F^(2^j): the doubling converges when A Σ Aᵀ vanishes and A → 0 (every eigenvalue
    // inside the unit circle); a power of F that grows, or stays, is an eigenvalue of
    // modulus >= 1 (|λ|^(2^j) = ‖A‖ to leading order gives its modulus).
    let mut a = f;
    for j in 0..64 {
        let increment = &a * &sigma * a.transpose();
        let scale = sigma.amax();
        sigma += &increment;
        let norm = a.amax();
        if !norm.is_finite() || norm > 1e12 || (j >= 40 && norm > 1e-3) {
            let modulus = norm.powf(0.5_f64.powi(j)).max(1.0);
            return Err(unstable(format!("{}", Num(modulus))));
        }
        if increment.amax() <= 1e-16 * scale && norm < 1e-8 {
            let covariance = (&sigma + sigma.transpose()) * 0.5;
            return Ok(StationaryLaw { mean, covariance });
        }
        a = &a * &a;
    }
    Err(unstable("about 1".into()))
}
