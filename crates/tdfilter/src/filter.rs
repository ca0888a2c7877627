//! The filter of Theorem 1, eqs (3)-(5) = (20)-(22), discretised as model.md §4 states.
//!
//! State: the estimate `m`, the error variance `P` and the error cross-covariance
//! `Ptd = P(t, t-h)`. One step `k -> k+1` is explicit Euler–Maruyama and reads only
//! values at step `k` and the delay history:
//!
//! ```text
//! m_{k+1}   = m_k + [c0 + a1 m + a1d md + a2 : (Ptd + m mdᵀ)] dt + P Aᵀ R⁻¹ (Δy_k - (A0 + A m) dt)   (3)
//! P_{k+1}   = P_k + [J P + P Jᵀ + Q - P S P] dt,   J = a1 + 2 (a2 · md)                            (4)
//! Ptd_{k+1} = Ptd_k + [J Ptd + Ptd Jddᵀ + Qx - ½ (P K Pd + Pd Kᵀ P)] dt   for k >= d                (5)
//! Ptd_{k+1} = Rtd                                                          for k <  d
//! ```
//!
//! with `md = m_{k-d}`, `mdd = m_{k-2d}`, `Pd = P_{k-d}`, `Jdd = a1 + 2 (a2 · mdd)`,
//! `Qx = ½ (G(t) G(t-h)ᵀ + G(t-h) G(t)ᵀ)`, `K = A(t)ᵀ R(t)⁻¹ C(t) R(t-h)⁻¹ A(t-h)`,
//! `C = B(t) B(t-h)ᵀ`, `S = Aᵀ R⁻¹ A` and `Δy_k = y_k dt` (the sampled-derivative
//! observation form of the paper's example (25)).
//!
//! The paper's equations are the default [`Variant::Paper`]; other variants replace
//! only the right-hand sides of (4) and (5), never the mean equation (3), the history
//! or the innovation.

use crate::error::{Error, Result};
use crate::history::Ring;
use crate::model::{
    Coefficients, Constant, DelayModel, Frame, Matrix, StepContractions, Vector, delay_steps,
};
use crate::small::{build, mul, mul_tr};

/// Which equations drive `P` and `P(t,t-h)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Variant {
    /// The paper's eqs (4)-(5) = (21)-(22), read as model.md §2 fixes them. The default.
    #[default]
    Paper,
    /// The Gaussian moment closure of model.md §6 (**not** the paper's equations),
    /// `"gaussian-closure"`.
    ///
    /// # Derivation
    ///
    /// Write the error `e = z - m`, `ed = z(t-h) - m(t-h)`. Expanding the drift of eq. (1)
    /// about the estimates, `f(z, zd) - E[f | F_t] = J0 e + J1 ed + (a2 ⊗ (e, ed) - a2 : Ptd)`,
    /// with the Jacobians at the estimate
    ///
    /// ```text
    /// J0  = a1 + (a2 · md)         ∂f/∂z(t)        (a2 · v)_ij = Σ_k a2[i][j][k] v_k
    /// J1  = a1d + (a2 ∘ m)         ∂f/∂z(t-h)      (a2 ∘ v)_ik = Σ_j a2[i][j][k] v_j
    /// J0d = a1(t-h) + (a2 · mdd)   ∂f/∂z at time t-h
    /// ```
    ///
    /// Under the paper's own assumptions — the errors are conditionally Gaussian, so third
    /// central moments vanish and the quadratic remainder contributes nothing to second
    /// moments; `m(t-h)` is the filtered estimate at `t-h`; `E[ed edᵀ | F_t] ≈ P(t-h)` —
    /// Itô's formula for `E[e eᵀ]` and `E[e(t) e(t-h)ᵀ]` with the Kalman gain `P Aᵀ R⁻¹`
    /// acting on `e(t)` (and `P(t-h) A(t-h)ᵀ R(t-h)⁻¹` on `e(t-h)`) gives
    ///
    /// ```text
    /// dP   = [ J0 P + P J0ᵀ + J1 Ptdᵀ + Ptd J1ᵀ + Q - P S P ] dt
    /// dPtd = [ J0 Ptd + J1 Pd + Ptd J0dᵀ - P S Ptd - Ptd S(t-h) Pd ] dt      (t >= t0 + h)
    /// ```
    ///
    /// The mean equation is the paper's (3)/(20), shared. Compared with the paper: no factor
    /// 2 in front of `a2 · md`, and `P(t,t-h)` feeds `dP` through `J1`, with `P(t,t-h)`
    /// driven by the cross terms the closure produces.
    ///
    /// # What it drops
    ///
    /// * `P(t, t-2h) J1(t-h)ᵀ` in `dPtd` (the covariance two delays apart);
    /// * the correlation of `e(t)` with the noise increments at `t-h`.
    ///
    /// # What it reduces to
    ///
    /// With `a1d = 0` and `a2 = 0`: `J0 = a1`, `J1 = 0`, and `dP` is the Kalman–Bucy Riccati
    /// equation (tested in `tests/kalman_bucy.rs`).
    GaussianClosure,
    /// A *hypothesis* about the paper's own simulation, not a recommended filter: the
    /// paper's (3)-(4) with `P(t,t-h)` held at its initial function `Rtd` for all `t`
    /// (eq. (5) never integrated).
    PaperHeldCrossCovariance,
}

impl Variant {
    /// Every variant, the default first.
    pub const ALL: &'static [Variant] = &[
        Variant::Paper,
        Variant::GaussianClosure,
        Variant::PaperHeldCrossCovariance,
    ];

    /// The variant's name: that of its [`Estimator`](crate::Estimator) (one name table).
    pub fn name(self) -> &'static str {
        crate::Estimator::from(self).name()
    }
}

/// The prior: initial data of the filter (paper, after (3)-(5); model.md §2).
#[derive(Debug, Clone, PartialEq)]
pub struct Prior<const N: usize> {
    /// `m(t0)`.
    pub m0: Vector<N>,
    /// The prior mean `m(s)` of the initial function on `[t0-h, t0)` (constant).
    pub m_hist: Vector<N>,
    /// `P(t0)`.
    pub p0: Matrix<N, N>,
    /// The given cross-covariance `P(s, s-h) = Rtd` for `s ∈ [t0, t0+h]` (constant).
    pub rtd: Matrix<N, N>,
}

impl<const N: usize> Prior<N> {
    /// Validate the prior: every number finite, `P0` symmetric positive semi-definite.
    pub fn new(
        m0: Vector<N>,
        m_hist: Vector<N>,
        p0: Matrix<N, N>,
        rtd: Matrix<N, N>,
    ) -> Result<Self> {
        crate::validate::finite("m0", m0.as_slice(), N)?;
        crate::validate::finite("history", m_hist.as_slice(), N)?;
        crate::validate::finite("p0", p0.as_slice(), N)?;
        crate::validate::finite("cross_covariance0", rtd.as_slice(), N)?;
        crate::validate::symmetric_psd(
            "p0",
            &nalgebra::DMatrix::from_column_slice(N, N, p0.as_slice()),
        )?;
        Ok(Self {
            m0,
            m_hist,
            p0,
            rtd,
        })
    }
}

/// The filter's state at step `k`: `(m_k, P_k, Ptd_k)` at time `t_k = t0 + k dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(64))]
pub struct FilterState<const N: usize> {
    /// Step index `k`.
    pub k: usize,
    /// Time `t_k`.
    pub t: f64,
    /// The estimate `m_k` (uses observations `y_0 .. y_{k-1}`).
    pub m: Vector<N>,
    /// The error variance `P_k`.
    pub p: Matrix<N, N>,
    /// The error cross-covariance `P(t_k, t_k - h)`.
    pub ptd: Matrix<N, N>,
}

impl<const N: usize> FilterState<N> {
    /// Step 0 at time `t0`: `(m0, P0, Rtd)` of the prior.
    fn initial(t0: f64, prior: &Prior<N>) -> Self {
        Self {
            k: 0,
            t: t0,
            m: prior.m0,
            p: prior.p0,
            ptd: prior.rtd,
        }
    }
}

/// The delay history: `m` over `2d+1` steps, `P` over `d+1` steps (model.md §4).
#[derive(Debug, Clone, PartialEq)]
pub struct DelayHistory<const N: usize> {
    m: Ring<Vector<N>>,
    p: Ring<Matrix<N, N>>,
}

impl<const N: usize> DelayHistory<N> {
    /// A history for delay `d` steps, holding the prior mean history `m_{-d} .. m_{-1}`
    /// and the initial `m_0`, `P_0`.
    pub fn new(d: usize, prior: &Prior<N>) -> Self {
        let mut history = Self {
            m: Ring::new(2 * d + 1, prior.m_hist),
            p: Ring::new(d + 1, prior.p0),
        };
        history.restart(d, prior);
        history
    }

    /// Back to the state of [`DelayHistory::new`]`(d, prior)`, reusing the storage.
    pub fn restart(&mut self, d: usize, prior: &Prior<N>) {
        self.m.refill(prior.m_hist, d);
        self.m.push(prior.m0);
        self.p.refill(prior.p0, 0);
        self.p.push(prior.p0);
    }

    /// `m_{k-lag}` when the newest value is `m_k`.
    #[inline]
    pub fn m(&self, lag: usize) -> Option<&Vector<N>> {
        self.m.lag(lag)
    }

    /// `P_{k-lag}` when the newest value is `P_k`.
    #[inline]
    pub fn p(&self, lag: usize) -> Option<&Matrix<N, N>> {
        self.p.lag(lag)
    }

    /// Append `m_{k+1}`, `P_{k+1}`.
    #[inline]
    pub fn push(&mut self, m: Vector<N>, p: Matrix<N, N>) {
        self.m.push(m);
        self.p.push(p);
    }

    /// Bytes of storage held.
    pub fn bytes(&self) -> usize {
        self.m.bytes() + self.p.bytes()
    }
}

/// The time grid `t_k = t0 + k dt` with the delay `d = h / dt` steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Initial time.
    pub t0: f64,
    /// Step.
    pub dt: f64,
    /// Delay in steps.
    pub d: usize,
}

impl Grid {
    /// Check `dt > 0` and that `delay` is a whole number of steps.
    pub fn new(t0: f64, dt: f64, delay: f64) -> Result<Self> {
        if !t0.is_finite() {
            return Err(Error::NonFinite {
                what: "t0".into(),
                index: String::new(),
                value: t0,
            });
        }
        let d = delay_steps(delay, dt)?;
        Ok(Self { t0, dt, d })
    }

    /// `t_k`.
    #[inline]
    pub fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.dt
    }
}

/// The immutable part of a filter: the model, the grid, the given `Rtd`, the variant,
/// and (for constant coefficients) the precomputed [`Frame`].
///
/// [`Stepper::step`] is the filter step as a pure function of the current state,
/// the history and one observation.
#[derive(Debug, Clone)]
pub struct Stepper<const N: usize, const M: usize, C = Constant<N, M>> {
    model: DelayModel<N, M, C>,
    frame: Frame<N, M>,
    constant: bool,
    grid: Grid,
    rtd: Matrix<N, N>,
    variant: Variant,
}

impl<const N: usize, const M: usize, C: Coefficients<N, M>> Stepper<N, M, C> {
    /// Check the grid against the model's delay and precompute what does not change.
    pub fn new(
        model: DelayModel<N, M, C>,
        rtd: Matrix<N, N>,
        t0: f64,
        dt: f64,
        variant: Variant,
    ) -> Result<Self> {
        let grid = Grid::new(t0, dt, model.delay())?;
        let frame = Frame::new(&model, t0)?;
        let constant = model.coefficients().is_constant();
        Ok(Self {
            model,
            frame,
            constant,
            grid,
            rtd,
            variant,
        })
    }

    /// The model.
    pub fn model(&self) -> &DelayModel<N, M, C> {
        &self.model
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// One step `k -> k+1` (model.md §4) from `state` (step `k`), the `history` (whose
    /// newest entries are `m_k`, `P_k`) and the observation sample `y_k`.
    ///
    /// Returns the state at `k+1`, or [`Error::Diverged`] naming the step, its time
    /// and the quantity that became non-finite.
    #[inline(always)]
    pub fn step(
        &self,
        state: &FilterState<N>,
        history: &DelayHistory<N>,
        y: &Vector<M>,
    ) -> Result<FilterState<N>> {
        let (k, t, dt, d) = (state.k, state.t, self.grid.dt, self.grid.d);
        let owned;
        let frame = if self.constant {
            &self.frame
        } else {
            owned = Frame::new(&self.model, t)
                .map_err(|_| Error::ObservationNoiseSingular { step: k, time: t })?;
            &owned
        };
        let missing = || Error::Invalid {
            what: "history".into(),
            message: format!("too short at step {k}"),
        };
        let md = history.m(d).ok_or_else(missing)?;
        let (m, p, ptd) = (&state.m, &state.p, &state.ptd);

        // Shared by every variant: the mean equation (3)/(20) and the innovation.
        let l = mul_tr(p, &frame.obs_a); //    P Aᵀ           (N x M)
        let w = mul(&l, &frame.r_inv); //      P Aᵀ R⁻¹       (N x M)
        // (m_{k-2d}, P_{k-d}), needed once P(t,t-h) is integrated (k >= d).
        let (mdd, pd) = if k >= d && self.variant != Variant::PaperHeldCrossCovariance {
            let mdd = history.m(2 * d).ok_or_else(missing)?;
            (mdd, Some(history.p(d).ok_or_else(missing)?))
        } else {
            (md, None) // `a2 · mdd` is then computed but unused
        };
        // Every contraction of a2 this step needs, in one pass.
        let a2 = self.model.a2().step_contractions(m, md, mdd, ptd);

        // Element-wise updates are written entry by entry with `build` (the same operations
        // in the same order as `m + drift * dt + …`, so bit-identical): nalgebra's operator
        // chains materialise every intermediate matrix (docs/benchmarks.md).
        let a_m = mul(&frame.obs_a, m);
        let innovation: Vector<M> = build(|i, _| (y[i] - frame.obs_a0[i] - a_m[i]) * dt);
        let drift = frame.drift(m, md, &a2.apply);
        let w_innovation = mul(&w, &innovation);
        let m_next: Vector<N> =
            build(|i, _| m[i] + (drift[i] + a2.contract[i]) * dt + w_innovation[i]);

        let r = Rates {
            p,
            ptd,
            l: &l,
            w: &w,
            a2: &a2,
            pd,
        };
        // A direct call per variant (a function pointer here would block inlining).
        let (dp, dptd) = match self.variant {
            Variant::Paper | Variant::PaperHeldCrossCovariance => paper_rates(frame, r),
            Variant::GaussianClosure => closure_rates(frame, r),
        };
        let p_next: Matrix<N, N> = symmetrize(build(|r, c| p[(r, c)] + dp[(r, c)] * dt));
        let ptd_next = match dptd {
            Some(rate) => build(|r, c| ptd[(r, c)] + rate[(r, c)] * dt),
            None => self.rtd,
        };

        let diverged = |quantity| Error::Diverged {
            step: k,
            time: t,
            quantity,
        };
        let (m_ok, p_ok, ptd_ok) = (
            all_finite(m_next.as_slice()),
            all_finite(p_next.as_slice()),
            all_finite(ptd_next.as_slice()),
        );
        // One branch on the hot path; which quantity failed only when one did.
        if !(m_ok & p_ok & ptd_ok) {
            let quantity = if !m_ok {
                "m"
            } else if !p_ok {
                "P"
            } else {
                "P(t,t-h)"
            };
            return Err(diverged(quantity));
        }
        Ok(FilterState {
            k: k + 1,
            t: self.grid.time(k + 1),
            m: m_next,
            p: p_next,
            ptd: ptd_next,
        })
    }
}

/// What a variant's right-hand sides read at step `k`.
///
/// `l = P Aᵀ` and `w = P Aᵀ R⁻¹` are shared with the mean equation, so that
/// `P S P = w lᵀ` costs `O(N² M)`. `pd = P_{k-d}` is present when
/// `P(t,t-h)` is integrated (`k >= d`).
#[derive(Clone, Copy)]
struct Rates<'a, const N: usize, const M: usize> {
    p: &'a Matrix<N, N>,
    ptd: &'a Matrix<N, N>,
    l: &'a Matrix<N, M>,
    w: &'a Matrix<N, M>,
    a2: &'a StepContractions<N>,
    pd: Option<&'a Matrix<N, N>>,
}

/// The paper's right-hand sides of (4)/(21) and, once `k >= d`, (5)/(22) (model.md §2).
///
/// `P K Pd = l R⁻¹ C R(t-h)⁻¹ (Pd A(t-h)ᵀ)ᵀ` with `K = A(t)ᵀ R(t)⁻¹ C(t) R(t-h)⁻¹ A(t-h)`.
/// Transposed operands are read in place ([`mul_tr`], index swaps), never formed.
#[inline]
fn paper_rates<const N: usize, const M: usize>(
    frame: &Frame<N, M>,
    r: Rates<'_, N, M>,
) -> (Matrix<N, N>, Option<Matrix<N, N>>) {
    let Rates {
        p,
        ptd,
        l,
        w,
        a2,
        pd,
    } = r;
    // J = a1 + 2 (a2 · md): the paper's factor 2 (model.md §2: do not "fix" it here).
    let j: Matrix<N, N> = build(|r, c| frame.a1[(r, c)] + a2.dot_md[(r, c)] * 2.0);
    let jp = mul(&j, p);
    let wl = mul_tr(w, l); // P S P
    let dp = build(|r, c| jp[(r, c)] + jp[(c, r)] + frame.q[(r, c)] - wl[(r, c)]);
    let dptd = pd.map(|pd| {
        let jdd: Matrix<N, N> = build(|r, c| frame.a1[(r, c)] + a2.dot_mdd[(r, c)] * 2.0);
        let ld = mul_tr(pd, &frame.obs_a_delayed); // Pd A(t-h)ᵀ
        let u = mul_tr(&mul(l, &frame.r_cross), &ld); //  P K Pd
        let jx = mul(&j, ptd);
        let xj = mul_tr(ptd, &jdd);
        build(|r, c| {
            jx[(r, c)] + xj[(r, c)] + frame.q_cross[(r, c)] - (u[(r, c)] + u[(c, r)]) * 0.5
        })
    });
    (dp, dptd)
}

/// The right-hand sides of [`Variant::GaussianClosure`] (its rustdoc has the derivation).
#[inline]
fn closure_rates<const N: usize, const M: usize>(
    frame: &Frame<N, M>,
    r: Rates<'_, N, M>,
) -> (Matrix<N, N>, Option<Matrix<N, N>>) {
    let Rates {
        p,
        ptd,
        l,
        w,
        a2,
        pd,
    } = r;
    let j0 = frame.a1 + a2.dot_md;
    let j1 = frame.a1d + a2.dot_m;
    let j0p = mul(&j0, p);
    let j1x = mul_tr(&j1, ptd); // J1 Ptdᵀ
    let wl = mul_tr(w, l); //      P S P
    let dp = build(|r, c| {
        j0p[(r, c)] + j0p[(c, r)] + j1x[(r, c)] + j1x[(c, r)] + frame.q[(r, c)] - wl[(r, c)]
    });
    let dptd = pd.map(|pd| {
        let j0d = frame.a1_delayed + a2.dot_mdd;
        let psx = mul(w, &mul(&frame.obs_a, ptd)); //                        P S Ptd
        let ld = mul_tr(pd, &frame.obs_a_delayed); //                Pd A(t-h)ᵀ
        let xsd = mul_tr(
            &mul(&mul_tr(ptd, &frame.obs_a_delayed), &frame.r_inv_delayed),
            &ld,
        ); // Ptd S(t-h) Pd
        mul(&j0, ptd) + mul(&j1, pd) + mul_tr(ptd, &j0d) - psx - xsd
    });
    (dp, dptd)
}

#[inline]
fn symmetrize<const N: usize>(x: Matrix<N, N>) -> Matrix<N, N> {
    build(|r, c| (x[(r, c)] + x[(c, r)]) * 0.5)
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

/// The filter: a [`Stepper`] plus its current state and delay history.
///
/// All storage is allocated in [`Filter::new`]; [`Filter::step`] allocates nothing.
#[derive(Debug, Clone)]
#[repr(align(64))]
pub struct Filter<const N: usize, const M: usize, C = Constant<N, M>> {
    stepper: Stepper<N, M, C>,
    state: FilterState<N>,
    history: DelayHistory<N>,
}

impl<const N: usize, const M: usize, C: Coefficients<N, M>> Filter<N, M, C> {
    /// A filter for `model` on the grid `t_k = t0 + k dt` with the paper's equations.
    pub fn new(model: DelayModel<N, M, C>, prior: &Prior<N>, t0: f64, dt: f64) -> Result<Self> {
        Self::with_variant(model, prior, t0, dt, Variant::Paper)
    }

    /// As [`Filter::new`] with the given variant.
    pub fn with_variant(
        model: DelayModel<N, M, C>,
        prior: &Prior<N>,
        t0: f64,
        dt: f64,
        variant: Variant,
    ) -> Result<Self> {
        let stepper = Stepper::new(model, prior.rtd, t0, dt, variant)?;
        let history = DelayHistory::new(stepper.grid.d, prior);
        let state = FilterState::initial(t0, prior);
        Ok(Self {
            stepper,
            state,
            history,
        })
    }

    /// Start again from `prior` at step 0, reusing all storage (no allocation): for
    /// Monte Carlo loops that run many filters of the same model one after another.
    /// Afterwards the filter is exactly as [`Filter::with_variant`] would build it.
    pub fn restart(&mut self, prior: &Prior<N>) {
        self.stepper.rtd = prior.rtd;
        self.history.restart(self.stepper.grid.d, prior);
        self.state = FilterState::initial(self.stepper.grid.t0, prior);
    }

    /// Consume the observation sample `y_k` and advance to step `k+1`.
    ///
    /// On error the filter is left at step `k`.
    ///
    /// Kept out of line on purpose: compiled once per `(N, M)` as a function of its own,
    /// its speed no longer depends on the caller it would be inlined into (45–63 ns for
    /// the same code before; docs/benchmarks.md).
    #[inline(never)]
    pub fn step(&mut self, y: &Vector<M>) -> Result<&FilterState<N>> {
        let next = self.stepper.step(&self.state, &self.history, y)?;
        self.history.push(next.m, next.p);
        self.state = next;
        Ok(&self.state)
    }

    /// The current state `(m_k, P_k, Ptd_k)`.
    pub fn state(&self) -> &FilterState<N> {
        &self.state
    }

    /// The delay history.
    pub fn history(&self) -> &DelayHistory<N> {
        &self.history
    }

    /// The immutable configuration.
    pub fn stepper(&self) -> &Stepper<N, M, C> {
        &self.stepper
    }

    /// Bytes held by the filter (state, history and configuration).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.history.bytes()
            + std::mem::size_of_val(self.stepper.model.a2().terms())
    }
}

#[cfg(test)]
mod tests {
    use super::all_finite;
    use proptest::prelude::*;

    #[test]
    fn finiteness_bit_test_on_the_edge_cases() {
        for v in [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            1.0,
            -1.0,
        ] {
            assert!(all_finite(&[v]), "{v:e} is finite");
        }
        let quiet_nan_with_payload = f64::from_bits(0x7ff8_0000_0000_0001);
        let signalling_nan = f64::from_bits(0x7ff0_0000_0000_0001);
        let negative_nan = f64::from_bits(0xfff8_0000_0000_0000);
        for v in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            quiet_nan_with_payload,
            signalling_nan,
            negative_nan,
        ] {
            assert!(!all_finite(&[1.0, v, 2.0]), "{v} is not finite");
        }
        assert!(all_finite(&[]));
    }

    proptest! {
        #[test]
        fn finiteness_bit_test_agrees_with_is_finite(bits in prop::collection::vec(any::<u64>(), 0..24)) {
            let values: Vec<f64> = bits.iter().map(|b| f64::from_bits(*b)).collect();
            prop_assert_eq!(all_finite(&values), values.iter().all(|v| v.is_finite()));
        }
    }
}
