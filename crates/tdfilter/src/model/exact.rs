//! The exact transition between samples of a linear model without a delayed state term
//! (model.md §4, "Exact between samples"): the matrix exponential, the input's integral
//! under a zero-order hold (its dead time between steps included), and Van Loan's noise
//! integral.
//!
//! ```text
//! z(t+δ) = e^{a1 δ} z(t) + ∫_0^δ e^{a1 (δ−s)} c(t+s) ds + w,     Cov w = ∫_0^δ e^{a1 s} Q e^{a1ᵀ s} ds
//! ```
//!
//! with `c` the drift's constant, piecewise constant over the step: `c_old` over the first
//! fraction `f` of it (the delayed input of the step before, model.md §12) and `c_new` over
//! the rest. With `Γ(x) = ∫_0^x e^{a1 s} ds`, the integral is `(Γ(δ) − Γ((1−f)δ)) c_old +
//! Γ((1−f)δ) c_new`; written with the step's mean `c̄ = f c_old + (1−f) c_new` that every
//! Euler step uses (the frame's `c0`),
//!
//! ```text
//! ∫ = Γ(δ) c̄ + ((1−f) Γ(δ) − Γ((1−f)δ)) (c_old − c_new),     c_old − c_new = bu_delay (u_old − u_new)
//! ```

use super::MatrixOf;
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DefaultAllocator, Dim, allocator::Allocator};

/// The exact transition over a step `δ` (module docs), in the model's dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactTransition<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// `F = e^{a1 δ}`.
    pub f: MatrixOf<D, D>,
    /// `Γ(δ) = ∫_0^δ e^{a1 s} ds`, on the step's mean constant.
    pub gamma: MatrixOf<D, D>,
    /// `(1−f) Γ(δ) − Γ((1−f)δ)`, on the delayed input's jump `bu_delay (u_old − u_new)`
    /// (zero when the dead time is a whole number of steps).
    pub jump: MatrixOf<D, D>,
    /// `Q_δ = ∫_0^δ e^{a1 s} Q e^{a1ᵀ s} ds` (Van Loan 1978), symmetrised.
    pub q: MatrixOf<D, D>,
}

impl<D: Dim> ExactTransition<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// The transition of `dz = (a1 z + c) dt + G dW`, `Q = G Gᵀ`, over `dt`, with the
    /// delayed input's switch at the fraction `frac` of the step (model.md §12).
    pub fn new(a1: &MatrixOf<D, D>, q: &MatrixOf<D, D>, dt: f64, frac: f64) -> Result<Self> {
        let n = a1.nrows();
        let dense = |m: &MatrixOf<D, D>| DMatrix::from_fn(n, n, |i, j| m[(i, j)]);
        let (a, q) = (dense(a1), dense(q));
        if !(a.iter().chain(q.iter()).all(|v| v.is_finite()) && dt.is_finite()) {
            return Err(Error::Invalid {
                what: "the exact transition".into(),
                message: "a1 and Q must be finite".into(),
            });
        }
        let (f, gamma, jump, qd) = dense_transition(&a, &q, dt, frac);
        if !(f
            .iter()
            .chain(gamma.iter())
            .chain(jump.iter())
            .chain(qd.iter()))
        .all(|v| v.is_finite())
        {
            return Err(Error::Invalid {
                what: "the exact transition".into(),
                message: "e^{a1 dt} is not finite: the model's rates are too fast for the record's spacing".into(),
            });
        }
        let d = a1.shape_generic().0;
        let back = |m: &DMatrix<f64>| MatrixOf::<D, D>::from_fn_generic(d, d, |i, j| m[(i, j)]);
        Ok(Self {
            f: back(&f),
            gamma: back(&gamma),
            jump: back(&jump),
            q: back(&qd),
        })
    }
}

/// [`ExactTransition::new`] in runtime sizes: `(F, Γ(δ), (1−f) Γ(δ) − Γ((1−f)δ), Q_δ)`
/// (outside the generic impl, where nalgebra's `exp` is found for `DMatrix`).
fn dense_transition(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    dt: f64,
    frac: f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    // exp([[a, I], [0, 0]] x) = [[e^{a x}, Γ(x)], [0, I]]
    let integral = |x: f64| {
        let mut block = DMatrix::zeros(2 * n, 2 * n);
        block.view_mut((0, 0), (n, n)).copy_from(&(a * x));
        block
            .view_mut((0, n), (n, n))
            .copy_from(&(DMatrix::identity(n, n) * x));
        let e = block.exp();
        (
            e.view((0, 0), (n, n)).into_owned(),
            e.view((0, n), (n, n)).into_owned(),
        )
    };
    let (f, gamma) = integral(dt);
    let (_, gamma_late) = integral((1.0 - frac) * dt);
    let jump = &gamma * (1.0 - frac) - gamma_late;
    (f, gamma, jump, noise_integral(a, q, dt))
}

/// `Q_δ = ∫_0^δ e^{a s} Q e^{aᵀ s} ds` by Van Loan's block exponential
/// (`exp([[−a, Q], [0, aᵀ]] x) = [[·, E12], [0, E22]]`, `F = E22ᵀ`, `Q_x = E22ᵀ E12`) over a
/// step `x = δ / 2^s` short enough that `‖a‖₁ x <= 1/2`, then doubled `s` times, `Q_{2x} =
/// Q_x + F_x Q_x F_xᵀ`, `F_{2x} = F_x²`: the block holds `e^{−a x}`, which for a fast stable
/// rate over a whole step would be `e^{|λ| δ}` and cancel the slow components' digits away.
fn noise_integral(a: &DMatrix<f64>, q: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = a.nrows();
    let norm = a.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max) * dt;
    // at most 2^60 halvings: beyond that the step is below any rate a model can hold
    let halvings = if norm > 0.5 {
        (norm / 0.5).log2().ceil().min(60.0) as i32
    } else {
        0
    };
    let x = dt / 2f64.powi(halvings);
    let mut block = DMatrix::zeros(2 * n, 2 * n);
    block.view_mut((0, 0), (n, n)).copy_from(&(-a * x));
    block.view_mut((0, n), (n, n)).copy_from(&(q * x));
    block
        .view_mut((n, n), (n, n))
        .copy_from(&(a.transpose() * x));
    let e = block.exp();
    let mut f = e.view((n, n), (n, n)).transpose();
    let mut qd = &f * e.view((0, n), (n, n));
    for _ in 0..halvings {
        qd = &qd + &f * &qd * f.transpose();
        f = &f * &f;
    }
    (&qd + qd.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fast stable rate beside a slow one (an Erlang chain's stages beside its state):
    /// `Q_δ` against the Lyapunov form `P∞ − F P∞ Fᵀ` (`a P∞ + P∞ aᵀ + Q = 0`), solved by
    /// Kronecker's linear system — the direct block exponential over the whole step loses
    /// the slow block to cancellation at `λ δ = −40`.
    #[test]
    fn the_noise_integral_keeps_its_digits_beside_a_fast_rate() {
        let a = DMatrix::from_row_slice(2, 2, &[-40.0, 1.0, 0.3, -0.5]);
        let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 0.5]);
        let dt = 1.0;
        let i = DMatrix::<f64>::identity(2, 2);
        let kron = i.kronecker(&a) + a.kronecker(&i);
        let vec_q = DMatrix::from_column_slice(4, 1, q.as_slice());
        let p = kron.lu().solve(&(-vec_q)).unwrap();
        let p = DMatrix::from_column_slice(2, 2, p.as_slice());
        let f = (&a * dt).exp();
        let want = &p - &f * &p * f.transpose();
        let got = noise_integral(&a, &q, dt);
        for (g, w) in got.iter().zip(want.iter()) {
            assert!(
                (g - w).abs() <= 1e-12 * w.abs().max(1e-3),
                "{got} against {want}"
            );
        }
    }
}
