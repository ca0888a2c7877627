//! The bilinear time-delay system of Theorem 1 (paper eqs (1)-(2), model.md §1).
//!
//! ```text
//! dz(t) = f(z, t) dt + G(t) dW1(t)
//! f(z, t) = c0(t) + a1(t) z(t) + a1d(t) z(t-h) + a2 ⊗ (z(t), z(t-h))
//! dy(t) = (A0(t) + A(t) z(t)) dt + B(t) dW2(t)
//! ```
//!
//! Coefficients reach the filter and the simulator through the [`Coefficients`]
//! trait; [`Constant`] is the default implementation and the fast path (everything
//! derived from it is computed once). The tensor `a2` is always constant and sparse
//! ([`Bilinear`]): the hot loop costs O(nnz) for it, never O(N³).

use crate::error::{Error, Result};
use nalgebra::{SMatrix, SVector};

/// A fixed-size column vector of `f64`.
pub type Vector<const N: usize> = SVector<f64, N>;
/// A fixed-size `R x C` matrix of `f64`.
pub type Matrix<const R: usize, const C: usize> = SMatrix<f64, R, C>;

/// One non-zero entry `a2[i][j][k] = c` of the bilinear tensor (0-based).
///
/// `j` indexes the *current* state, `k` the *delayed* state (model.md §1):
/// the drift gets `c · z_j(t) · z_k(t-h)` in row `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "scenario", derive(serde::Serialize))]
pub struct A2Term {
    /// Output row.
    pub i: usize,
    /// Index into the current state `z(t)`.
    pub j: usize,
    /// Index into the delayed state `z(t-h)`.
    pub k: usize,
    /// The coefficient.
    pub c: f64,
}

/// The sparse bilinear tensor `a2` of a system of dimension `N`.
///
/// All contractions of model.md §1 and §6 are here, each written once.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bilinear<const N: usize> {
    terms: Vec<A2Term>,
}

impl<const N: usize> Bilinear<N> {
    /// Build from a list of terms; every index must be `< N` and every coefficient finite.
    pub fn new(terms: Vec<A2Term>) -> Result<Self> {
        check_terms(&terms, N)?;
        Ok(Self { terms })
    }

    /// The non-zero terms.
    pub fn terms(&self) -> &[A2Term] {
        &self.terms
    }

    /// `(a2 ⊗ (u, v))_i = Σ_jk a2[i][j][k] u_j v_k` — the bilinear drift term of eq. (1).
    #[inline]
    pub fn apply(&self, u: &Vector<N>, v: &Vector<N>) -> Vector<N> {
        let mut out = Vector::<N>::zeros();
        for t in &self.terms {
            t.add_apply(&mut out, u, v);
        }
        out
    }

    /// `(a2 : X)_i = Σ_jk a2[i][j][k] X[j][k]` — the `a2 P(t,t-h)` term of eq. (3)/(20).
    #[inline]
    pub fn contract(&self, x: &Matrix<N, N>) -> Vector<N> {
        let mut out = Vector::<N>::zeros();
        for t in &self.terms {
            t.add_contract(&mut out, x);
        }
        out
    }

    /// `(a2 · v)_ij = Σ_k a2[i][j][k] v_k` — contracts the delayed index; `a2 m(t-h)` of eq. (4).
    #[inline]
    pub fn dot_delayed(&self, v: &Vector<N>) -> Matrix<N, N> {
        let mut out = Matrix::<N, N>::zeros();
        for t in &self.terms {
            t.add_dot_delayed(&mut out, v);
        }
        out
    }

    /// `(a2 ∘ v)_ik = Σ_j a2[i][j][k] v_j` — contracts the current index (model.md §6, `J1`).
    #[inline]
    pub fn dot_current(&self, v: &Vector<N>) -> Matrix<N, N> {
        let mut out = Matrix::<N, N>::zeros();
        for t in &self.terms {
            t.add_dot_current(&mut out, v);
        }
        out
    }

    /// Every contraction one filter step needs, in a single pass over the terms: the
    /// same sums, in the same order, as the separate methods (one loop instead of five
    /// is most of the cost of `a2` when it has few terms).
    #[inline(always)]
    pub fn step_contractions(
        &self,
        m: &Vector<N>,
        md: &Vector<N>,
        mdd: &Vector<N>,
        ptd: &Matrix<N, N>,
    ) -> StepContractions<N> {
        // Five separate accumulators (not one zeroed struct, which the compiler would
        // clear with a `memset` call that the loop then has to wait for).
        let (mut apply, mut contract) = (Vector::zeros(), Vector::zeros());
        let (mut dot_md, mut dot_mdd, mut dot_m) =
            (Matrix::zeros(), Matrix::zeros(), Matrix::zeros());
        for t in &self.terms {
            t.add_apply(&mut apply, m, md);
            t.add_contract(&mut contract, ptd);
            t.add_dot_delayed(&mut dot_md, md);
            t.add_dot_delayed(&mut dot_mdd, mdd);
            t.add_dot_current(&mut dot_m, m);
        }
        StepContractions {
            apply,
            contract,
            dot_md,
            dot_mdd,
            dot_m,
        }
    }
}

/// The contractions of `a2` at one filter step (see [`Bilinear::step_contractions`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepContractions<const N: usize> {
    /// `a2 ⊗ (m, m(t-h))`, [`Bilinear::apply`].
    pub apply: Vector<N>,
    /// `a2 : P(t,t-h)`, [`Bilinear::contract`].
    pub contract: Vector<N>,
    /// `a2 · m(t-h)`, [`Bilinear::dot_delayed`].
    pub dot_md: Matrix<N, N>,
    /// `a2 · m(t-2h)`, [`Bilinear::dot_delayed`].
    pub dot_mdd: Matrix<N, N>,
    /// `a2 ∘ m`, [`Bilinear::dot_current`].
    pub dot_m: Matrix<N, N>,
}

/// One term's share of each contraction: each formula of model.md §1/§6 is written here once.
impl A2Term {
    #[inline]
    fn add_apply<const N: usize>(&self, out: &mut Vector<N>, u: &Vector<N>, v: &Vector<N>) {
        out[self.i] += self.c * u[self.j] * v[self.k];
    }

    #[inline]
    fn add_contract<const N: usize>(&self, out: &mut Vector<N>, x: &Matrix<N, N>) {
        out[self.i] += self.c * x[(self.j, self.k)];
    }

    #[inline]
    fn add_dot_delayed<const N: usize>(&self, out: &mut Matrix<N, N>, v: &Vector<N>) {
        out[(self.i, self.j)] += self.c * v[self.k];
    }

    #[inline]
    fn add_dot_current<const N: usize>(&self, out: &mut Matrix<N, N>, v: &Vector<N>) {
        out[(self.i, self.k)] += self.c * v[self.j];
    }
}

pub(crate) fn check_terms(terms: &[A2Term], n: usize) -> Result<()> {
    for (index, t) in terms.iter().enumerate() {
        if t.i >= n || t.j >= n || t.k >= n {
            return Err(Error::TermOutOfRange {
                index,
                i: t.i,
                j: t.j,
                k: t.k,
                n,
            });
        }
        if !t.c.is_finite() {
            return Err(Error::NonFinite {
                what: "a2".into(),
                index: format!("[{index}]"),
                value: t.c,
            });
        }
    }
    Ok(())
}

/// The coefficients of the system (model.md §1) as functions of time.
///
/// The noise factors are square: `G(t)` is `N x N` and `B(t)` is `M x M`. A system
/// whose noise has fewer inputs pads `G` with zero columns; one with more inputs
/// passes a square factor of `G Gᵀ` (exact for constant `G`: the filter and the
/// simulator depend on `G` only through `G(t) G(s)ᵀ` and the law of `G dW`).
/// The extended-state construction does this for you.
pub trait Coefficients<const N: usize, const M: usize> {
    /// `c0(t)`, the free term of the drift.
    fn c0(&self, t: f64) -> Vector<N>;
    /// `a1(t)`, the linear term in the current state.
    fn a1(&self, t: f64) -> Matrix<N, N>;
    /// `a1d(t)`, the linear term in the delayed state (model.md §1; not in the paper's eq. (1)).
    fn a1d(&self, t: f64) -> Matrix<N, N>;
    /// `G(t)`, the state noise factor.
    fn g(&self, t: f64) -> Matrix<N, N>;
    /// `A0(t)`, the free term of the observation.
    fn obs_a0(&self, t: f64) -> Vector<M>;
    /// `A(t)`, the observation matrix.
    fn obs_a(&self, t: f64) -> Matrix<M, N>;
    /// `B(t)`, the observation noise factor; `R = B Bᵀ` must be positive definite.
    fn obs_b(&self, t: f64) -> Matrix<M, M>;
    /// Whether the coefficients do not depend on time (then everything derived from
    /// them is computed once, the fast path). Default: `false`.
    fn is_constant(&self) -> bool {
        false
    }
}

/// Constant coefficients: the default implementation of [`Coefficients`].
#[derive(Debug, Clone, PartialEq)]
pub struct Constant<const N: usize, const M: usize> {
    /// `c0`.
    pub c0: Vector<N>,
    /// `a1`.
    pub a1: Matrix<N, N>,
    /// `a1d`.
    pub a1d: Matrix<N, N>,
    /// `G` (square, see [`Coefficients`]).
    pub g: Matrix<N, N>,
    /// `A0`.
    pub obs_a0: Vector<M>,
    /// `A`.
    pub obs_a: Matrix<M, N>,
    /// `B` (square, see [`Coefficients`]).
    pub obs_b: Matrix<M, M>,
}

impl<const N: usize, const M: usize> Coefficients<N, M> for Constant<N, M> {
    fn c0(&self, _: f64) -> Vector<N> {
        self.c0
    }
    fn a1(&self, _: f64) -> Matrix<N, N> {
        self.a1
    }
    fn a1d(&self, _: f64) -> Matrix<N, N> {
        self.a1d
    }
    fn g(&self, _: f64) -> Matrix<N, N> {
        self.g
    }
    fn obs_a0(&self, _: f64) -> Vector<M> {
        self.obs_a0
    }
    fn obs_a(&self, _: f64) -> Matrix<M, N> {
        self.obs_a
    }
    fn obs_b(&self, _: f64) -> Matrix<M, M> {
        self.obs_b
    }
    fn is_constant(&self) -> bool {
        true
    }
}

/// The system of Theorem 1: coefficients, the sparse tensor `a2`, and the delay `h`.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayModel<const N: usize, const M: usize, C = Constant<N, M>> {
    coefficients: C,
    a2: Bilinear<N>,
    delay: f64,
}

impl<const N: usize, const M: usize, C: Coefficients<N, M>> DelayModel<N, M, C> {
    /// Build the model. Checks that `h > 0` is finite and that `R(t0) = B Bᵀ` is
    /// positive definite and every coefficient finite at `t0` (for constant
    /// coefficients that is every time).
    pub fn new(coefficients: C, a2: Bilinear<N>, delay: f64, t0: f64) -> Result<Self> {
        if !(delay.is_finite() && delay > 0.0) {
            return Err(Error::NotPositive {
                what: "delay".into(),
                value: delay,
            });
        }
        let model = Self {
            coefficients,
            a2,
            delay,
        };
        let frame = Frame::new(&model, t0)?;
        frame.check_finite()?;
        Ok(model)
    }

    /// The coefficients.
    pub fn coefficients(&self) -> &C {
        &self.coefficients
    }

    /// The bilinear tensor `a2`.
    pub fn a2(&self) -> &Bilinear<N> {
        &self.a2
    }

    /// The delay `h`.
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// The drift `f(z, zd) = c0 + a1 z + a1d zd + a2 ⊗ (z, zd)` of eq. (1) at the frame's time.
    #[inline]
    pub fn drift(&self, frame: &Frame<N, M>, z: &Vector<N>, zd: &Vector<N>) -> Vector<N> {
        frame.drift(z, zd, &self.a2.apply(z, zd))
    }
}

/// Number of whole steps in the delay: `d = h / dt`, within 1e-9 relative (model.md §4).
pub fn delay_steps(delay: f64, dt: f64) -> Result<usize> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::NotPositive {
            what: "dt".into(),
            value: dt,
        });
    }
    if !(delay.is_finite() && delay > 0.0) {
        return Err(Error::NotPositive {
            what: "delay".into(),
            value: delay,
        });
    }
    let ratio = delay / dt;
    let d = ratio.round();
    if (ratio - d).abs() > 1e-9 * ratio || d < 1.0 || d > (usize::MAX / 4) as f64 {
        return Err(Error::DelayNotWholeSteps { delay, dt, ratio });
    }
    Ok(d as usize)
}

/// Every coefficient-derived quantity one filter step needs at time `t`
/// (and at `t - h`, for the cross-covariance equation (5)/(22)).
///
/// For [`Constant`] coefficients a frame is computed once per run.
#[derive(Debug, Clone, PartialEq)]
#[repr(align(64))]
pub struct Frame<const N: usize, const M: usize> {
    /// `c0(t)`.
    pub c0: Vector<N>,
    /// `a1(t)`.
    pub a1: Matrix<N, N>,
    /// `a1(t-h)` (used by the closure variant, model.md §6 `J0d`).
    pub a1_delayed: Matrix<N, N>,
    /// `a1d(t)`.
    pub a1d: Matrix<N, N>,
    /// `Q = G(t) G(t)ᵀ`.
    pub q: Matrix<N, N>,
    /// `1/2 (G(t) G(t-h)ᵀ + G(t-h) G(t)ᵀ)`, eq. (5)/(22).
    pub q_cross: Matrix<N, N>,
    /// `A0(t)`.
    pub obs_a0: Vector<M>,
    /// `A(t)`.
    pub obs_a: Matrix<M, N>,
    /// `A(t-h)`.
    pub obs_a_delayed: Matrix<M, N>,
    /// `R(t)^{-1}`, `R = B Bᵀ`.
    pub r_inv: Matrix<M, M>,
    /// `R(t-h)^{-1}`.
    pub r_inv_delayed: Matrix<M, M>,
    /// `R(t)^{-1} C(t) R(t-h)^{-1}`, `C(t) = B(t) B(t-h)ᵀ` (model.md §2 reading of the garbled (5)/(22)).
    pub r_cross: Matrix<M, M>,
}

impl<const N: usize, const M: usize> Frame<N, M> {
    /// Evaluate the coefficients of `model` at `t` (and `t - h`).
    pub fn new<C: Coefficients<N, M>>(model: &DelayModel<N, M, C>, t: f64) -> Result<Self> {
        let c = &model.coefficients;
        let td = t - model.delay;
        let (g, gd) = (c.g(t), c.g(td));
        let (b, bd) = (c.obs_b(t), c.obs_b(td));
        let r_inv = spd_inverse(b * b.transpose(), "observation.b bᵀ (R)")?;
        let rd_inv = if c.is_constant() {
            r_inv
        } else {
            spd_inverse(bd * bd.transpose(), "R(t-h)")?
        };
        let cross = b * bd.transpose();
        Ok(Self {
            c0: c.c0(t),
            a1: c.a1(t),
            a1_delayed: c.a1(td),
            a1d: c.a1d(t),
            q: g * g.transpose(),
            q_cross: (g * gd.transpose() + gd * g.transpose()) * 0.5,
            obs_a0: c.obs_a0(t),
            obs_a: c.obs_a(t),
            obs_a_delayed: c.obs_a(td),
            r_inv,
            r_inv_delayed: rd_inv,
            r_cross: r_inv * cross * rd_inv,
        })
    }

    /// The drift `c0 + a1 z + a1d zd + a2 ⊗ (z, zd)` of eq. (1) at this frame's time,
    /// given its bilinear term `a2 ⊗ (z, zd)` (already computed).
    #[inline(always)]
    pub fn drift(&self, z: &Vector<N>, zd: &Vector<N>, bilinear: &Vector<N>) -> Vector<N> {
        let (a1z, a1dzd) = (
            crate::small::mul(&self.a1, z),
            crate::small::mul(&self.a1d, zd),
        );
        crate::small::build(|i, _| self.c0[i] + a1z[i] + a1dzd[i] + bilinear[i])
    }

    fn check_finite(&self) -> Result<()> {
        let all = [
            ("c0", self.c0.as_slice()),
            ("a1", self.a1.as_slice()),
            ("a1d", self.a1d.as_slice()),
            ("G", self.q.as_slice()),
            ("A0", self.obs_a0.as_slice()),
            ("A", self.obs_a.as_slice()),
            ("B", self.r_inv.as_slice()),
        ];
        for (what, values) in all {
            if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: what.into(),
                    index: format!("[{index}]"),
                    value,
                });
            }
        }
        Ok(())
    }
}

/// Inverse of a symmetric positive definite matrix by Cholesky; an error naming `what` otherwise.
pub(crate) fn spd_inverse<const M: usize>(r: Matrix<M, M>, what: &str) -> Result<Matrix<M, M>> {
    r.cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| Error::NotPositiveDefinite { what: what.into() })
}
