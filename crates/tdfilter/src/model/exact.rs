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
    // Van Loan: exp([[−a, Q], [0, aᵀ]] dt) = [[·, E12], [0, E22]], F = E22ᵀ, Q_δ = E22ᵀ E12
    let mut block = DMatrix::zeros(2 * n, 2 * n);
    block.view_mut((0, 0), (n, n)).copy_from(&(-a * dt));
    block.view_mut((0, n), (n, n)).copy_from(&(q * dt));
    block
        .view_mut((n, n), (n, n))
        .copy_from(&(a.transpose() * dt));
    let e = block.exp();
    let qd = e.view((n, n), (n, n)).transpose() * e.view((0, n), (n, n));
    let qd = (&qd + qd.transpose()) * 0.5;
    (f, gamma, jump, qd)
}
