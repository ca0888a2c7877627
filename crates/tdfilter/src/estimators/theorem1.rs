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
//! The paper's equations are the default [`Theorem1Variant::Paper`]; other variants replace
//! only the right-hand sides of (4) and (5), never the mean equation (3), the history
//! or the innovation.

pub use super::variants::Theorem1Variant;
use crate::error::{Error, Result};
use crate::model::{
    Alloc, Coefficients, ConstantCoefficients, DelayModel, Frame, MatrixOf, StepContractions,
    VectorOf,
};
use crate::model::{Grid, Prior};
use crate::ring::{Patterns, Ring};
use crate::small::{build, mul, mul_tr};
use crate::validate::{all_finite, nonnegative_diagonal};
use nalgebra::{DefaultAllocator, Dim, U1, allocator::Allocator};

/// The filter's state at step `k`: `(m_k, P_k, Ptd_k)` at time `t_k = t0 + k dt`.
#[derive(Debug, Clone, PartialEq)]
#[repr(align(64))]
pub struct FilterState<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Step index `k`.
    pub k: usize,
    /// Time `t_k`.
    pub t: f64,
    /// The estimate `m_k` (uses observations `y_0 .. y_{k-1}`).
    pub m: VectorOf<D>,
    /// The error variance `P_k`.
    pub p: MatrixOf<D, D>,
    /// The error cross-covariance `P(t_k, t_k - h)`.
    pub ptd: MatrixOf<D, D>,
    /// The log-likelihood of `y_0 .. y_{k-1}` against the no-signal model (model.md §9).
    pub loglik: f64,
}

/// Fixed-size states are plain values.
impl<const N: usize> Copy for FilterState<nalgebra::Const<N>> {}

impl<D: Dim> FilterState<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// Step 0 at time `t0`: `(m0, P0, Rtd)` of the prior.
    fn initial(t0: f64, prior: &Prior<D>) -> Self {
        Self {
            k: 0,
            t: t0,
            m: prior.m0.clone(),
            p: prior.p0.clone(),
            ptd: prior.rtd.clone(),
            loglik: 0.0,
        }
    }

    /// Back to step 0, reusing the storage.
    fn reset(&mut self, t0: f64, prior: &Prior<D>) {
        self.k = 0;
        self.t = t0;
        self.m.copy_from(&prior.m0);
        self.p.copy_from(&prior.p0);
        self.ptd.copy_from(&prior.rtd);
        self.loglik = 0.0;
    }
}

/// The delay history: `m` over `2d+1` steps, `P` over `d+1` steps (model.md §4).
#[derive(Debug, Clone, PartialEq)]
pub struct DelayHistory<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    m: Ring<VectorOf<D>>,
    p: Ring<MatrixOf<D, D>>,
    /// The prior mean of the initial function: `m_{k-lag}` for every `k - lag < 0`.
    m_hist: VectorOf<D>,
    /// Which components of the samples `y_{k-d} .. y_{k-1}` were observed (model.md §10).
    patterns: Patterns,
    /// The newest step held, `k`.
    k: usize,
}

impl<D: Dim> DelayHistory<D>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// A history for delay `d` steps and samples of length `obs_dim`, holding `m_0`, `P_0`
    /// (and the prior mean of the initial function for the times before `t0`). It keeps
    /// `m` over `2d + 1` steps, `P` over `d + 1` and the pattern of missing components of
    /// the last `d` samples, or over `horizon + 1` when a run of `horizon` steps is shorter.
    pub fn new(d: usize, obs_dim: usize, prior: &Prior<D>, horizon: Option<usize>) -> Result<Self> {
        let cap = |lags: usize| lags.min(horizon.unwrap_or(usize::MAX)).saturating_add(1);
        let mut history = Self {
            m: Ring::try_new(
                cap(d.saturating_mul(2)),
                prior.m_hist.clone(),
                "the delay history of m",
            )?,
            p: Ring::try_new(cap(d), prior.p0.clone(), "the delay history of P")?,
            m_hist: prior.m_hist.clone(),
            patterns: Patterns::try_new(cap(d), obs_dim, "the delay history of missing samples")?,
            k: 0,
        };
        history.restart(prior);
        Ok(history)
    }

    /// Back to the state of [`DelayHistory::new`]`(d, prior, ..)`, reusing the storage.
    pub fn restart(&mut self, prior: &Prior<D>) {
        self.m.refill(&prior.m_hist, 0);
        self.m.push(&prior.m0);
        self.p.refill(&prior.p0, 0);
        self.p.push(&prior.p0);
        self.m_hist.copy_from(&prior.m_hist);
        self.patterns.clear();
        self.k = 0;
    }

    /// `m_{k-lag}` when the newest value is `m_k` (the prior mean `m(s)` for `k - lag < 0`).
    #[inline]
    pub fn m(&self, lag: usize) -> Option<&VectorOf<D>> {
        if lag > self.k {
            Some(&self.m_hist)
        } else {
            self.m.lag(lag)
        }
    }

    /// `P_{k-lag}` when the newest value is `P_k`.
    #[inline]
    pub fn p(&self, lag: usize) -> Option<&MatrixOf<D, D>> {
        self.p.lag(lag)
    }

    /// Which components of `y_{k-lag}` were observed, when the newest step is `k`: `None`
    /// when it was complete (or is not held; `lag >= 1`).
    #[inline]
    pub fn incomplete_sample(&self, lag: usize) -> Option<&[bool]> {
        lag.checked_sub(1).and_then(|l| self.patterns.incomplete(l))
    }

    /// Append `m_{k+1}`, `P_{k+1}` (copied into the oldest slots) after consuming `y_k`
    /// (NaN = missing; its pattern is recorded).
    #[inline]
    pub fn push(&mut self, m: &VectorOf<D>, p: &MatrixOf<D, D>, y: &[f64]) {
        self.m.push(m);
        self.p.push(p);
        self.patterns.push(y);
        self.k += 1;
    }

    /// Replace the newest `m_k`, `P_k` (the point-sample form's update at a sample,
    /// model.md §4): the delay history holds the estimate after it.
    #[inline]
    pub(crate) fn replace_newest(&mut self, m: &VectorOf<D>, p: &MatrixOf<D, D>) {
        self.m.replace_newest(m);
        self.p.replace_newest(p);
    }

    /// Bytes of storage held.
    pub fn bytes(&self) -> usize {
        self.m.bytes() + self.p.bytes() + self.patterns.bytes()
    }
}

/// The immutable part of a filter: the model, the grid, the given `Rtd`, the variant,
/// and (for constant coefficients) the coefficients precomputed once (the frame).
///
/// [`Stepper::step`] is the filter step as a pure function of the current state,
/// the history and one observation.
#[derive(Debug, Clone)]
pub struct Stepper<D: Dim, O: Dim, C = ConstantCoefficients<D, O>>
where
    DefaultAllocator: Alloc<D, O>,
{
    model: DelayModel<D, O, C>,
    frame: Frame<D, O>,
    constant: bool,
    grid: Grid,
    d: usize,
    rtd: MatrixOf<D, D>,
    variant: Theorem1Variant,
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> Stepper<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// Check the grid against the model's delay and precompute what does not change.
    pub fn new(
        model: DelayModel<D, O, C>,
        rtd: MatrixOf<D, D>,
        grid: Grid,
        variant: Theorem1Variant,
    ) -> Result<Self> {
        super::variants::refuse_current_bilinear(!model.a2_now().terms().is_empty(), variant)?;
        model.one_state_delay(
            "the Theorem 1 filters",
            "their moment equations carry P(t, t - h) of the one delay h",
        )?;
        let d = grid.delay_steps(model.delay())?;
        let frame = Frame::new(&model, grid.t0())?;
        let constant = model.coefficients().is_constant();
        Ok(Self {
            model,
            frame,
            constant,
            grid,
            d,
            rtd,
            variant,
        })
    }

    /// The model.
    pub fn model(&self) -> &DelayModel<D, O, C> {
        &self.model
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The delay in steps, `d`.
    pub fn delay_steps(&self) -> usize {
        self.d
    }

    /// The variant.
    pub fn variant(&self) -> Theorem1Variant {
        self.variant
    }

    /// The coefficients at `t0` (constant coefficients: at every time).
    pub(crate) fn frame(&self) -> &Frame<D, O> {
        &self.frame
    }

    /// One step `k -> k+1` (model.md §4) from `state` (step `k`), the `history` (whose
    /// newest entries are `m_k`, `P_k`) and the observation sample `y_k`.
    ///
    /// Returns the state at `k+1`, or [`Error::Diverged`] naming the step, its time
    /// and the quantity that became non-finite.
    #[inline(always)]
    pub fn step(
        &self,
        state: &FilterState<D>,
        history: &DelayHistory<D>,
        y: &VectorOf<O>,
    ) -> Result<FilterState<D>> {
        self.step_slice(state, history, y.as_slice())
    }

    /// [`Stepper::step`] with the sample as a slice of length `M` (checked by the caller).
    #[inline(always)]
    pub(crate) fn step_slice(
        &self,
        state: &FilterState<D>,
        history: &DelayHistory<D>,
        y: &[f64],
    ) -> Result<FilterState<D>> {
        let (k, t, d) = (state.k, state.t, self.d);
        let no = self.model.dims().1;
        let owned;
        let frame = if self.constant {
            &self.frame
        } else {
            owned = Frame::new(&self.model, t)
                .map_err(|_| Error::ObservationNoiseSingular { step: k, time: t })?;
            &owned
        };
        // Missing components (model.md §10): the observation restricted to the components
        // observed at t_k and, in the terms of P(t,t-h) that involve t-h, at t_{k-d}.
        let reads_delayed = k >= d && self.variant != Theorem1Variant::PaperHeldCrossCovariance;
        let complete = crate::estimators::is_complete(y);
        let delayed_pattern = if reads_delayed {
            history.incomplete_sample(d)
        } else {
            None
        };
        let (restricted, y_filled);
        let (frame, y) = if complete && delayed_pattern.is_none() {
            (frame, y)
        } else {
            let now = |i: usize| !y[i].is_nan();
            restricted = match delayed_pattern {
                Some(pattern) => frame.observed(now, |i| pattern[i]),
                None if d == 0 && reads_delayed => frame.observed(now, now),
                None => frame.observed(now, |_| true),
            }
            .map_err(|_| Error::ObservationNoiseSingular { step: k, time: t })?;
            y_filled = crate::estimators::filled(no, y);
            (&restricted, y_filled.as_slice())
        };
        self.step_in(frame, state, history, y)
    }

    /// The step of [`Stepper::step_slice`] with the coefficients `frame` (the filter's
    /// own, or one restricted to the observed components, model.md §10; a frame with
    /// nothing observed makes it a pure prediction, the sub-steps of the point-sample form,
    /// model.md §4). `y` holds no NaN.
    #[inline(always)]
    pub(crate) fn step_in(
        &self,
        frame: &Frame<D, O>,
        state: &FilterState<D>,
        history: &DelayHistory<D>,
        y: &[f64],
    ) -> Result<FilterState<D>> {
        let (k, t, dt, d) = (state.k, state.t, self.grid.dt(), self.d);
        let (nd, no) = self.model.dims();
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
        let (mdd, pd) = if k >= d && self.variant != Theorem1Variant::PaperHeldCrossCovariance {
            let mdd = history.m(2 * d).ok_or_else(missing)?;
            (mdd, Some(history.p(d).ok_or_else(missing)?))
        } else {
            (md, None) // `a2 · mdd` is then computed but unused
        };
        // Every contraction of a2 this step needs, in one pass.
        let a2 = self.model.a2().step_contractions(m, md, mdd, ptd);

        // Element-wise updates are written entry by entry with `build` (the same operations
        // in the same order as `m + drift * dt + …`, so bit-identical): nalgebra's operator
        // chains materialise every intermediate matrix.
        let a_m = mul(&frame.obs_a, m);
        let innovation: VectorOf<O> = build(no, U1, |i, _| (y[i] - frame.obs_a0[i] - a_m[i]) * dt);
        let drift = frame.drift(m, md, &a2.apply);
        let w_innovation = mul(&w, &innovation);
        // The Girsanov increment hᵀ R⁻¹ (Δy − ½ h dt), h = A0 + A m, Δy = y dt (model.md §9).
        let h: VectorOf<O> = build(no, U1, |i, _| frame.obs_a0[i] + a_m[i]);
        let r_half = mul(&frame.r_inv, &build(no, U1, |i, _| y[i] - 0.5 * h[i]));
        let loglik = state.loglik + dt * (0..no.value()).fold(0.0, |s, i| s + h[i] * r_half[i]);
        let m_next: VectorOf<D> = build(nd, U1, |i, _| {
            m[i] + (drift[i] + a2.contract[i]) * dt + w_innovation[i]
        });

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
            Theorem1Variant::Paper | Theorem1Variant::PaperHeldCrossCovariance => {
                paper_rates(frame, r)
            }
            Theorem1Variant::GaussianClosure => closure_rates(frame, r),
        };
        let p_next: MatrixOf<D, D> = symmetrize(&build(nd, nd, |r, c| p[(r, c)] + dp[(r, c)] * dt));
        let ptd_next = match dptd {
            Some(rate) => build(nd, nd, |r, c| ptd[(r, c)] + rate[(r, c)] * dt),
            None => self.rtd.clone(),
        };

        let diverged = |quantity| Error::Diverged {
            step: k,
            time: t,
            quantity,
        };
        let (m_ok, p_ok, var_ok, ptd_ok) = (
            all_finite(m_next.as_slice()),
            all_finite(p_next.as_slice()),
            nonnegative_diagonal(&p_next),
            all_finite(ptd_next.as_slice()),
        );
        // One branch on the hot path; which quantity failed only when one did.
        if !(m_ok & p_ok & var_ok & ptd_ok) {
            let quantity = if !m_ok {
                "m is not finite"
            } else if !p_ok {
                "P is not finite"
            } else if !var_ok {
                "P has a negative variance (the explicit step overshot; a smaller dt helps)"
            } else {
                "P(t,t-h) is not finite"
            };
            return Err(diverged(quantity));
        }
        Ok(FilterState {
            k: k + 1,
            t: self.grid.time(k + 1),
            m: m_next,
            p: p_next,
            ptd: ptd_next,
            loglik,
        })
    }
}

/// What a variant's right-hand sides read at step `k`.
///
/// `l = P Aᵀ` and `w = P Aᵀ R⁻¹` are shared with the mean equation, so that
/// `P S P = w lᵀ` costs `O(N² M)`. `pd = P_{k-d}` is present when
/// `P(t,t-h)` is integrated (`k >= d`).
#[derive(Clone, Copy)]
struct Rates<'a, D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    p: &'a MatrixOf<D, D>,
    ptd: &'a MatrixOf<D, D>,
    l: &'a MatrixOf<D, O>,
    w: &'a MatrixOf<D, O>,
    a2: &'a StepContractions<D>,
    pd: Option<&'a MatrixOf<D, D>>,
}

/// The paper's right-hand sides of (4)/(21) and, once `k >= d`, (5)/(22) (model.md §2).
///
/// `P K Pd = l R⁻¹ C R(t-h)⁻¹ (Pd A(t-h)ᵀ)ᵀ` with `K = A(t)ᵀ R(t)⁻¹ C(t) R(t-h)⁻¹ A(t-h)`.
/// Transposed operands are read in place ([`mul_tr`], index swaps), never formed.
#[inline]
fn paper_rates<D: Dim, O: Dim>(
    frame: &Frame<D, O>,
    r: Rates<'_, D, O>,
) -> (MatrixOf<D, D>, Option<MatrixOf<D, D>>)
where
    DefaultAllocator: Alloc<D, O>,
{
    let Rates {
        p,
        ptd,
        l,
        w,
        a2,
        pd,
    } = r;
    let nd = p.shape_generic().0;
    // J = a1 + 2 (a2 · md): the paper's factor 2 (model.md §2: do not "fix" it here).
    let j: MatrixOf<D, D> = build(nd, nd, |r, c| frame.a1[(r, c)] + a2.dot_md[(r, c)] * 2.0);
    let jp = mul(&j, p);
    let wl = mul_tr(w, l); // P S P
    let dp = build(nd, nd, |r, c| {
        jp[(r, c)] + jp[(c, r)] + frame.q[(r, c)] - wl[(r, c)]
    });
    let dptd = pd.map(|pd| {
        let jdd: MatrixOf<D, D> = build(nd, nd, |r, c| frame.a1[(r, c)] + a2.dot_mdd[(r, c)] * 2.0);
        let ld = mul_tr(pd, &frame.obs_a_delayed); // Pd A(t-h)ᵀ
        let u = mul_tr(&mul(l, &frame.r_cross), &ld); //  P K Pd
        let jx = mul(&j, ptd);
        let xj = mul_tr(ptd, &jdd);
        build(nd, nd, |r, c| {
            jx[(r, c)] + xj[(r, c)] + frame.q_cross[(r, c)] - (u[(r, c)] + u[(c, r)]) * 0.5
        })
    });
    (dp, dptd)
}

/// The right-hand sides of [`Theorem1Variant::GaussianClosure`] (its rustdoc has the derivation).
#[inline]
fn closure_rates<D: Dim, O: Dim>(
    frame: &Frame<D, O>,
    r: Rates<'_, D, O>,
) -> (MatrixOf<D, D>, Option<MatrixOf<D, D>>)
where
    DefaultAllocator: Alloc<D, O>,
{
    let Rates {
        p,
        ptd,
        l,
        w,
        a2,
        pd,
    } = r;
    let nd = p.shape_generic().0;
    let j0 = &frame.a1 + &a2.dot_md;
    let j1 = &frame.a1d + &a2.dot_m;
    let j0p = mul(&j0, p);
    let j1x = mul_tr(&j1, ptd); // J1 Ptdᵀ
    let wl = mul_tr(w, l); //      P S P
    let dp = build(nd, nd, |r, c| {
        j0p[(r, c)] + j0p[(c, r)] + j1x[(r, c)] + j1x[(c, r)] + frame.q[(r, c)] - wl[(r, c)]
    });
    let dptd = pd.map(|pd| {
        let j0d = &frame.a1_delayed + &a2.dot_mdd;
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
fn symmetrize<D: Dim>(x: &MatrixOf<D, D>) -> MatrixOf<D, D>
where
    DefaultAllocator: Allocator<D, D>,
{
    let nd = x.shape_generic().0;
    build(nd, nd, |r, c| (x[(r, c)] + x[(c, r)]) * 0.5)
}

/// The filter: a [`Stepper`] plus its current state and delay history, for a state of
/// dimension `D` and observations of dimension `O` (`Const<N>` or `Dyn`).
///
/// All storage is allocated in [`Filter::new`]; for fixed sizes [`Filter::step`]
/// allocates nothing (for `Dyn` its intermediate matrices live on the heap).
#[derive(Debug, Clone)]
#[repr(align(64))]
pub struct Filter<D: Dim, O: Dim, C = ConstantCoefficients<D, O>>
where
    DefaultAllocator: Alloc<D, O>,
{
    stepper: Stepper<D, O, C>,
    state: FilterState<D>,
    history: DelayHistory<D>,
    /// The delay (in steps) the history was sized for.
    capacity_d: usize,
    /// The known input (model.md §12): `c0` and `A0` of the frame, step by step.
    input: Option<crate::model::KnownInput<D, O>>,
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> Filter<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// A filter for `model` on `grid` with the paper's equations.
    pub fn new(model: DelayModel<D, O, C>, prior: &Prior<D>, grid: Grid) -> Result<Self> {
        Self::with_variant(model, prior, grid, Theorem1Variant::Paper)
    }

    /// As [`Filter::new`] with the given variant.
    pub fn with_variant(
        model: DelayModel<D, O, C>,
        prior: &Prior<D>,
        grid: Grid,
        variant: Theorem1Variant,
    ) -> Result<Self> {
        Self::with_horizon(model, prior, grid, variant, None)
    }

    /// As [`Filter::with_variant`], for a run of at most `horizon` steps when one is given:
    /// the delay history then holds `min(2d, horizon) + 1` means and `min(d, horizon) + 1`
    /// variances (a run shorter than the delay needs no more). Stepping beyond the horizon
    /// is an error, not a wrong result.
    pub fn with_horizon(
        model: DelayModel<D, O, C>,
        prior: &Prior<D>,
        grid: Grid,
        variant: Theorem1Variant,
        horizon: Option<usize>,
    ) -> Result<Self> {
        prior.check_dim(model.dims().0.value())?;
        let stepper = Stepper::new(model, prior.rtd.clone(), grid, variant)?;
        let obs_dim = stepper.model.dims().1.value();
        let history = DelayHistory::new(stepper.d, obs_dim, prior, horizon)?;
        let state = FilterState::initial(stepper.grid.t0(), prior);
        let input = match stepper.model.input() {
            Some(_) if !stepper.constant => {
                return Err(Error::Invalid {
                    what: "input".into(),
                    message: "a known input needs constant coefficients (it is their c0(t), A0(t))"
                        .into(),
                });
            }
            _ => stepper
                .model
                .known_input(&stepper.frame, &stepper.grid, horizon)?,
        };
        Ok(Self {
            capacity_d: stepper.d,
            stepper,
            state,
            history,
            input,
        })
    }

    /// Start again from `prior` at step 0 with the delay `d` steps (the next candidate of
    /// a delay profile), reusing all storage (no allocation): an error unless `d` is at
    /// most the delay the filter was built for (its history is that long). Only for
    /// constant coefficients (whose frame does not depend on the delay).
    pub fn restart_with_delay(&mut self, prior: &Prior<D>, d: usize) -> Result<()> {
        if d == 0 || d > self.capacity_d || !self.stepper.constant {
            return Err(Error::Invalid {
                what: "restart_with_delay".into(),
                message: format!(
                    "a delay of {d} steps does not fit a filter built for {} (constant coefficients: {})",
                    self.capacity_d, self.stepper.constant
                ),
            });
        }
        self.stepper.d = d;
        self.stepper.model.delays.state = d as f64 * self.stepper.grid.dt();
        self.restart(prior)
    }

    /// Start again from `prior` at step 0, reusing all storage (no allocation): for
    /// Monte Carlo loops that run many filters of the same model one after another.
    /// Afterwards the filter is exactly as [`Filter::with_variant`] would build it.
    pub fn restart(&mut self, prior: &Prior<D>) -> Result<()> {
        prior.check_dim(self.state.m.len())?;
        if let Some(input) = &mut self.input {
            input.restart(&mut self.stepper.frame);
        }
        self.stepper.rtd.copy_from(&prior.rtd);
        self.history.restart(prior);
        self.state.reset(self.stepper.grid.t0(), prior);
        Ok(())
    }

    /// Consume the observation sample `y_k` and advance to step `k+1`.
    ///
    /// On error the filter is left at step `k`.
    ///
    /// Kept out of line on purpose: compiled once per `(N, M)` as a function of its own,
    /// its speed does not depend on the caller it would be inlined into (inlined, the same
    /// code measured 45–63 ns a step depending on the caller).
    #[inline(never)]
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<&FilterState<D>> {
        self.advance(y.as_slice())
    }

    /// [`Filter::step`] with the sample as a slice; an error unless its length is `M`.
    #[inline(never)]
    pub fn step_slice(&mut self, y: &[f64]) -> Result<&FilterState<D>> {
        let expected = self.stepper.model.dims().1.value();
        if y.len() != expected {
            return Err(Error::ObservationLength {
                step: self.state.k,
                expected,
                found: y.len(),
            });
        }
        self.advance(y)
    }

    /// Give the known input `u_k` of the next step (model.md §12).
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        match &mut self.input {
            Some(input) => input.apply(u, &mut self.stepper.frame),
            None => Err(crate::estimators::no_input()),
        }
    }

    /// The coefficients of the next step (with the input given for it), for the
    /// point-sample form.
    pub(crate) fn frame_mut(&mut self) -> &mut Frame<D, O> {
        &mut self.stepper.frame
    }

    #[inline(always)]
    fn advance(&mut self, y: &[f64]) -> Result<&FilterState<D>> {
        if let Some(input) = &mut self.input {
            input.take(self.state.k)?;
        }
        let next = self.stepper.step_slice(&self.state, &self.history, y)?;
        self.history.push(&next.m, &next.p, y);
        self.state = next;
        Ok(&self.state)
    }

    /// The current state `(m_k, P_k, Ptd_k)`.
    pub fn state(&self) -> &FilterState<D> {
        &self.state
    }

    /// Replace the current state (and the newest `m`, `P` of the history) with `state`,
    /// at the same step: the point-sample form's update at a sample (model.md §4).
    pub(crate) fn correct(&mut self, state: FilterState<D>) {
        self.history.replace_newest(&state.m, &state.p);
        self.state = state;
    }

    /// One step with the coefficients `frame` and the sample `y` (recorded in the history
    /// as `pattern`): with a frame that observes nothing, the pure prediction of a
    /// point-sample form's sub-step (model.md §4).
    pub(crate) fn step_with_frame(
        &mut self,
        frame: &Frame<D, O>,
        y: &[f64],
        pattern: &[f64],
    ) -> Result<()> {
        let next = self.stepper.step_in(frame, &self.state, &self.history, y)?;
        self.history.push(&next.m, &next.p, pattern);
        self.state = next;
        Ok(())
    }

    /// The delay history.
    pub fn history(&self) -> &DelayHistory<D> {
        &self.history
    }

    /// The immutable configuration.
    pub fn stepper(&self) -> &Stepper<D, O, C> {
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
