//! The bilinear time-delay system of Theorem 1 (paper eqs (1)-(2), model.md §1).
//!
//! ```text
//! dz(t) = f(z, t) dt + G(t) dW1(t)
//! f(z, t) = c0(t) + a1(t) z(t) + a1d(t) z(t-h) + a2 ⊗ (z(t), z(t-h))
//! dy(t) = (A0(t) + A(t) z(t)) dt + B(t) dW2(t)
//! ```
//!
//! Coefficients reach the filter and the simulator through the [`Coefficients`]
//! trait; [`ConstantCoefficients`] is the default implementation and the fast path (everything
//! derived from it is computed once). The tensor `a2` is always constant and sparse
//! ([`Bilinear`]): the hot loop costs O(nnz) for it, never O(N³).

use crate::error::{Error, Result};
use crate::small::{build, mul};
use nalgebra::{DefaultAllocator, Dim, U1, allocator::Allocator};

pub use crate::types::{Matrix, MatrixOf, Vector, VectorOf};

/// The storage every type of dimensions `D` (state) and `O` (observation) needs: the
/// bound `DefaultAllocator: Alloc<D, O>` stands for the six `Allocator` bounds.
pub trait Alloc<D: Dim, O: Dim>:
    Allocator<D>
    + Allocator<O>
    + Allocator<D, D>
    + Allocator<O, D>
    + Allocator<D, O>
    + Allocator<O, O>
    + Allocator<U1, D>
    + Allocator<U1, O>
{
}

impl<D: Dim, O: Dim, T> Alloc<D, O> for T where
    T: Allocator<D>
        + Allocator<O>
        + Allocator<D, D>
        + Allocator<O, D>
        + Allocator<D, O>
        + Allocator<O, O>
        + Allocator<U1, D>
        + Allocator<U1, O>
{
}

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

/// The sparse bilinear tensor `a2` (model.md §1).
///
/// All contractions of model.md §1 and §6 are here, each written once, for any dimension.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bilinear {
    terms: Vec<A2Term>,
    n: usize,
}

impl Bilinear {
    /// Build from a list of terms for a state of dimension `n`; every index must be `< n`
    /// and every coefficient finite.
    pub fn new(terms: Vec<A2Term>, n: usize) -> Result<Self> {
        check_terms(&terms, n)?;
        Ok(Self { terms, n })
    }

    /// The non-zero terms.
    pub fn terms(&self) -> &[A2Term] {
        &self.terms
    }

    /// The dimension of the state it was built for.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// `(a2 ⊗ (u, v))_i = Σ_jk a2[i][j][k] u_j v_k` — the bilinear drift term of eq. (1).
    #[inline]
    pub fn apply<D: Dim>(&self, u: &VectorOf<D>, v: &VectorOf<D>) -> VectorOf<D>
    where
        DefaultAllocator: Allocator<D>,
    {
        let mut out = VectorOf::<D>::zeros_generic(u.shape_generic().0, nalgebra::U1);
        for t in &self.terms {
            t.add_apply(out.as_mut_slice(), u.as_slice(), v.as_slice());
        }
        out
    }

    /// `(a2 : X)_i = Σ_jk a2[i][j][k] X[j][k]` — the `a2 P(t,t-h)` term of eq. (3)/(20).
    #[inline]
    pub fn contract<D: Dim>(&self, x: &MatrixOf<D, D>) -> VectorOf<D>
    where
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let d = x.shape_generic().0;
        let mut out = VectorOf::<D>::zeros_generic(d, nalgebra::U1);
        for t in &self.terms {
            t.add_contract(out.as_mut_slice(), x.as_slice(), d.value());
        }
        out
    }

    /// `(a2 · v)_ij = Σ_k a2[i][j][k] v_k` — contracts the delayed index; `a2 m(t-h)` of eq. (4).
    #[inline]
    pub fn dot_delayed<D: Dim>(&self, v: &VectorOf<D>) -> MatrixOf<D, D>
    where
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        self.matrix_of(v, A2Term::add_dot_delayed)
    }

    /// `(a2 ∘ v)_ik = Σ_j a2[i][j][k] v_j` — contracts the current index (model.md §6, `J1`).
    #[inline]
    pub fn dot_current<D: Dim>(&self, v: &VectorOf<D>) -> MatrixOf<D, D>
    where
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        self.matrix_of(v, A2Term::add_dot_current)
    }

    /// The `D x D` matrix every term adds to with `add(term, out, v, n)`.
    #[inline]
    fn matrix_of<D: Dim>(
        &self,
        v: &VectorOf<D>,
        add: impl Fn(&A2Term, &mut [f64], &[f64], usize),
    ) -> MatrixOf<D, D>
    where
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let d = v.shape_generic().0;
        let mut out = MatrixOf::<D, D>::zeros_generic(d, d);
        for t in &self.terms {
            add(t, out.as_mut_slice(), v.as_slice(), d.value());
        }
        out
    }

    /// Every contraction one filter step needs, in a single pass over the terms: the
    /// same sums, in the same order, as the separate methods (one loop instead of five
    /// is most of the cost of `a2` when it has few terms).
    #[inline(always)]
    pub(crate) fn step_contractions<D: Dim>(
        &self,
        m: &VectorOf<D>,
        md: &VectorOf<D>,
        mdd: &VectorOf<D>,
        ptd: &MatrixOf<D, D>,
    ) -> StepContractions<D>
    where
        DefaultAllocator: Allocator<D> + Allocator<D, D>,
    {
        let d = m.shape_generic().0;
        let n = d.value();
        // Five separate accumulators (not one zeroed struct, which the compiler would
        // clear with a `memset` call that the loop then has to wait for).
        let (mut apply, mut contract) = (
            VectorOf::<D>::zeros_generic(d, nalgebra::U1),
            VectorOf::<D>::zeros_generic(d, nalgebra::U1),
        );
        let (mut dot_md, mut dot_mdd, mut dot_m) = (
            MatrixOf::<D, D>::zeros_generic(d, d),
            MatrixOf::<D, D>::zeros_generic(d, d),
            MatrixOf::<D, D>::zeros_generic(d, d),
        );
        let (ms, mds, mdds, ptds) = (m.as_slice(), md.as_slice(), mdd.as_slice(), ptd.as_slice());
        for t in &self.terms {
            t.add_apply(apply.as_mut_slice(), ms, mds);
            t.add_contract(contract.as_mut_slice(), ptds, n);
            t.add_dot_delayed(dot_md.as_mut_slice(), mds, n);
            t.add_dot_delayed(dot_mdd.as_mut_slice(), mdds, n);
            t.add_dot_current(dot_m.as_mut_slice(), ms, n);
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
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StepContractions<D: Dim>
where
    DefaultAllocator: Allocator<D> + Allocator<D, D>,
{
    /// `a2 ⊗ (m, m(t-h))`, [`Bilinear::apply`].
    pub apply: VectorOf<D>,
    /// `a2 : P(t,t-h)`, [`Bilinear::contract`].
    pub contract: VectorOf<D>,
    /// `a2 · m(t-h)`, [`Bilinear::dot_delayed`].
    pub dot_md: MatrixOf<D, D>,
    /// `a2 · m(t-2h)`, [`Bilinear::dot_delayed`].
    pub dot_mdd: MatrixOf<D, D>,
    /// `a2 ∘ m`, [`Bilinear::dot_current`].
    pub dot_m: MatrixOf<D, D>,
}

/// One term's share of each contraction: each formula of model.md §1/§6 is written here
/// once, on column-major slices (`n` rows; the indices were checked at construction).
impl A2Term {
    #[inline(always)]
    fn add_apply(&self, out: &mut [f64], u: &[f64], v: &[f64]) {
        out[self.i] += self.c * u[self.j] * v[self.k];
    }

    #[inline(always)]
    fn add_contract(&self, out: &mut [f64], x: &[f64], n: usize) {
        out[self.i] += self.c * x[self.j + self.k * n];
    }

    #[inline(always)]
    fn add_dot_delayed(&self, out: &mut [f64], v: &[f64], n: usize) {
        out[self.i + self.j * n] += self.c * v[self.k];
    }

    #[inline(always)]
    fn add_dot_current(&self, out: &mut [f64], v: &[f64], n: usize) {
        out[self.i + self.k * n] += self.c * v[self.j];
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

/// The coefficients of the system (model.md §1) as functions of time, for a state of
/// dimension `D` and an observation of dimension `O` (`Const<N>` or `Dyn`).
///
/// The noise factors are square: `G(t)` is `N x N` and `B(t)` is `M x M`. A system
/// whose noise has fewer inputs pads `G` with zero columns; one with more inputs
/// passes a square factor of `G Gᵀ` (exact for constant `G`: the filter and the
/// simulator depend on `G` only through `G(t) G(s)ᵀ` and the law of `G dW`).
/// The extended-state construction does this for you.
pub trait Coefficients<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The dimensions `(N, M)`.
    fn dims(&self) -> (D, O);
    /// `c0(t)`, the free term of the drift.
    fn c0(&self, t: f64) -> VectorOf<D>;
    /// `a1(t)`, the linear term in the current state.
    fn a1(&self, t: f64) -> MatrixOf<D, D>;
    /// `a1d(t)`, the linear term in the delayed state (model.md §1; not in the paper's eq. (1)).
    fn a1d(&self, t: f64) -> MatrixOf<D, D>;
    /// `G(t)`, the state noise factor.
    fn g(&self, t: f64) -> MatrixOf<D, D>;
    /// `A0(t)`, the free term of the observation.
    fn obs_a0(&self, t: f64) -> VectorOf<O>;
    /// `A(t)`, the observation matrix.
    fn obs_a(&self, t: f64) -> MatrixOf<O, D>;
    /// `B(t)`, the observation noise factor; `R = B Bᵀ` must be positive definite.
    fn obs_b(&self, t: f64) -> MatrixOf<O, O>;
    /// Whether the coefficients do not depend on time (then everything derived from
    /// them is computed once, the fast path). Default: `false`.
    fn is_constant(&self) -> bool {
        false
    }
}

/// Constant coefficients: the default implementation of [`Coefficients`].
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantCoefficients<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// `c0`.
    pub c0: VectorOf<D>,
    /// `a1`.
    pub a1: MatrixOf<D, D>,
    /// `a1d`.
    pub a1d: MatrixOf<D, D>,
    /// `G` (square, see [`Coefficients`]).
    pub g: MatrixOf<D, D>,
    /// `A0`.
    pub obs_a0: VectorOf<O>,
    /// `A`.
    pub obs_a: MatrixOf<O, D>,
    /// `B` (square, see [`Coefficients`]).
    pub obs_b: MatrixOf<O, O>,
}

impl<D: Dim, O: Dim> Coefficients<D, O> for ConstantCoefficients<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    fn dims(&self) -> (D, O) {
        (self.c0.shape_generic().0, self.obs_a0.shape_generic().0)
    }
    fn c0(&self, _: f64) -> VectorOf<D> {
        self.c0.clone()
    }
    fn a1(&self, _: f64) -> MatrixOf<D, D> {
        self.a1.clone()
    }
    fn a1d(&self, _: f64) -> MatrixOf<D, D> {
        self.a1d.clone()
    }
    fn g(&self, _: f64) -> MatrixOf<D, D> {
        self.g.clone()
    }
    fn obs_a0(&self, _: f64) -> VectorOf<O> {
        self.obs_a0.clone()
    }
    fn obs_a(&self, _: f64) -> MatrixOf<O, D> {
        self.obs_a.clone()
    }
    fn obs_b(&self, _: f64) -> MatrixOf<O, O> {
        self.obs_b.clone()
    }
    fn is_constant(&self) -> bool {
        true
    }
}

/// The system of Theorem 1 (model.md §1): coefficients, the sparse tensor `a2`, and the delay `h`.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayModel<D: Dim, O: Dim, C = ConstantCoefficients<D, O>>
where
    DefaultAllocator: Alloc<D, O>,
{
    coefficients: C,
    a2: Bilinear,
    /// The bilinear terms in the current state, `c z_j(t) z_k(t)` (model.md §3): empty
    /// unless a name without a value stands in `a`; not a term of Theorem 1.
    a2_now: Bilinear,
    /// The known input's coefficients (model.md §12), if any.
    input: Option<super::InputModel>,
    /// The state delay `h` and the input's dead time `τ`.
    pub(crate) delays: super::Delays,
    /// The further state delays (model.md §3, "Several delays"): empty for the paper's
    /// model of one delay.
    extra: Vec<super::ExtraDelay<D>>,
    dims: (D, O),
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> DelayModel<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// Build the model. Checks that `h > 0` is finite, that `a2` is for this dimension,
    /// that `R(t0) = B Bᵀ` is positive definite and every coefficient finite at `t0`
    /// (for constant coefficients that is every time).
    pub fn new(coefficients: C, a2: Bilinear, delay: f64, t0: f64) -> Result<Self> {
        if !(delay.is_finite() && delay > 0.0) {
            return Err(Error::NotPositive {
                what: "delay".into(),
                value: delay,
            });
        }
        let dims = coefficients.dims();
        check_terms(a2.terms(), dims.0.value())?;
        let model = Self {
            coefficients,
            a2,
            a2_now: Bilinear::default(),
            input: None,
            delays: super::Delays::state(delay),
            extra: Vec::new(),
            dims,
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
    pub fn a2(&self) -> &Bilinear {
        &self.a2
    }

    /// The same model with the bilinear terms `a2_now` in the current state, `c z_j(t)
    /// z_k(t)` (model.md §3; only the `ekf`, the `erlang-chain` and the `pf` take them).
    pub fn with_current_bilinear(mut self, a2_now: Bilinear) -> Result<Self> {
        check_terms(a2_now.terms(), self.dims.0.value())?;
        self.a2_now = a2_now;
        Ok(self)
    }

    /// The same model with the known input `input` and its dead time `tau` (model.md §12).
    pub fn with_input(mut self, input: Option<super::InputModel>, tau: f64) -> Result<Self> {
        if let Some(i) = &input {
            let (n, m) = (self.dims.0.value(), self.dims.1.value());
            let ok = i.bu.shape() == (n, i.inputs)
                && i.bu_delay.shape() == (n, i.inputs)
                && i.du.shape() == (m, i.inputs);
            if !ok {
                return Err(Error::Invalid {
                    what: "input".into(),
                    message: format!("the input's coefficients are not {n} x L and {m} x L"),
                });
            }
        }
        self.input = input;
        self.delays = self.delays.with_input(tau);
        Ok(self)
    }

    /// The same model with the further state delays `extra` (model.md §3, "Several
    /// delays"): each delay finite and `> 0`, its `a2` for this dimension, its `a1d`
    /// finite.
    pub fn with_extra_delays(mut self, extra: Vec<super::ExtraDelay<D>>) -> Result<Self> {
        for (i, term) in extra.iter().enumerate() {
            if !(term.delay.is_finite() && term.delay > 0.0) {
                return Err(Error::NotPositive {
                    what: format!("model.delayed[{i}].delay"),
                    value: term.delay,
                });
            }
            check_terms(term.a2.terms(), self.dims.0.value())?;
            if let Some(j) = term.a1d.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: format!("model.delayed[{i}].a_delay"),
                    index: format!("[{j}]"),
                    value: term.a1d[j],
                });
            }
        }
        self.extra = extra;
        Ok(self)
    }

    /// The further state delays (model.md §3, "Several delays"); empty for one delay.
    pub fn extra_delays(&self) -> &[super::ExtraDelay<D>] {
        &self.extra
    }

    /// An error naming `who` (an estimator that takes one state delay, `why` it does)
    /// unless the model has one (model.md §3, "Several delays").
    pub(crate) fn one_state_delay(&self, who: &str, why: &str) -> Result<()> {
        if self.extra.is_empty() {
            return Ok(());
        }
        Err(Error::Invalid {
            what: "model.delayed".into(),
            message: format!(
                "{who} take one state delay ({why}); the model has {}: choose the ekf (exact), the pf or the erlang-chain (model.md §3, \"Several delays\")",
                self.extra.len() + 1
            ),
        })
    }

    /// The known input's coefficients, if the model has an input.
    pub fn input(&self) -> Option<&super::InputModel> {
        self.input.as_ref()
    }

    /// The known input with its dead time (model.md §12) for an estimator whose
    /// coefficients without the input are `frame`'s, on `grid`, for a run of at most
    /// `horizon` steps ([`super::KnownInput::new`]); `None` without an input.
    pub(crate) fn known_input(
        &self,
        frame: &Frame<D, O>,
        grid: &super::Grid,
        horizon: Option<usize>,
    ) -> Result<Option<super::KnownInput<D, O>>> {
        self.input
            .as_ref()
            .map(|i| super::KnownInput::new(i, self.delays.input, frame, grid, horizon))
            .transpose()
    }

    /// The bilinear terms in the current state.
    pub fn a2_now(&self) -> &Bilinear {
        &self.a2_now
    }

    /// Whether the drift is linear in the state (no bilinear term of either kind).
    pub fn is_linear(&self) -> bool {
        self.a2.terms().is_empty()
            && self.a2_now.terms().is_empty()
            && self.extra.iter().all(|t| t.a2.terms().is_empty())
    }

    /// The Jacobian of the current-state bilinear terms at `z`, `∂(a2_now ⊗ (z, z))/∂z =
    /// (a2_now · z) + (a2_now ∘ z)`, or `None` when there are none.
    pub(crate) fn current_jacobian(&self, z: &VectorOf<D>) -> Option<MatrixOf<D, D>> {
        (!self.a2_now.terms().is_empty())
            .then(|| self.a2_now.dot_delayed(z) + self.a2_now.dot_current(z))
    }

    /// The state delay `h`.
    pub fn delay(&self) -> f64 {
        self.delays.state
    }

    /// The delays: the state delay `h` and the known input's dead time `τ`.
    pub fn delays(&self) -> super::Delays {
        self.delays
    }

    /// The dimensions `(N, M)`.
    pub fn dims(&self) -> (D, O) {
        self.dims
    }

    /// The drift `f(z, zd) = c0 + a1 z + a1d zd + a2 ⊗ (z, zd)` of eq. (1) at the frame's time.
    #[inline]
    pub(crate) fn drift(
        &self,
        frame: &Frame<D, O>,
        z: &VectorOf<D>,
        zd: &VectorOf<D>,
    ) -> VectorOf<D> {
        if self.a2_now.terms().is_empty() {
            frame.drift(z, zd, &self.a2.apply(z, zd))
        } else {
            frame.drift(z, zd, &(self.a2.apply(z, zd) + self.a2_now.apply(z, z)))
        }
    }
}

/// Every coefficient-derived quantity one filter step needs at time `t`
/// (and at `t - h`, for the cross-covariance equation (5)/(22)).
///
/// For [`ConstantCoefficients`] coefficients a frame is computed once per run.
#[derive(Debug, Clone, PartialEq)]
#[repr(align(64))]
#[doc(hidden)]
pub struct Frame<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    pub(crate) c0: VectorOf<D>,
    pub(crate) a1: MatrixOf<D, D>,
    /// `a1(t-h)` (used by the closure variant, model.md §6 `J0d`).
    pub(crate) a1_delayed: MatrixOf<D, D>,
    pub(crate) a1d: MatrixOf<D, D>,
    /// `Q = G(t) G(t)ᵀ`.
    pub(crate) q: MatrixOf<D, D>,
    /// `1/2 (G(t) G(t-h)ᵀ + G(t-h) G(t)ᵀ)`, eq. (5)/(22).
    pub(crate) q_cross: MatrixOf<D, D>,
    pub(crate) obs_a0: VectorOf<O>,
    pub(crate) obs_a: MatrixOf<O, D>,
    pub(crate) obs_a_delayed: MatrixOf<O, D>,
    /// `R(t)^{-1}`, `R = B Bᵀ`.
    pub(crate) r_inv: MatrixOf<O, O>,
    pub(crate) r_inv_delayed: MatrixOf<O, O>,
    /// `R(t)^{-1} C(t) R(t-h)^{-1}`, `C(t) = B(t) B(t-h)ᵀ` (model.md §2 reading of the garbled (5)/(22)).
    pub(crate) r_cross: MatrixOf<O, O>,
    /// `R(t) = B(t) B(t)ᵀ`, `R(t-h)` and `C(t)`: for the samples with missing components.
    pub(crate) r: MatrixOf<O, O>,
    pub(crate) r_delayed: MatrixOf<O, O>,
    pub(crate) cross: MatrixOf<O, O>,
}

impl<D: Dim, O: Dim> Frame<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// Evaluate the coefficients of `model` at `t` (and `t - h`).
    pub fn new<C: Coefficients<D, O>>(model: &DelayModel<D, O, C>, t: f64) -> Result<Self> {
        let c = &model.coefficients;
        let td = t - model.delays.state;
        let (g, gd) = (c.g(t), c.g(td));
        let (b, bd) = (c.obs_b(t), c.obs_b(td));
        let r = &b * b.transpose();
        let r_delayed = &bd * bd.transpose();
        let r_inv = spd_inverse(r.clone(), "observation.b bᵀ (R)")?;
        let rd_inv = if c.is_constant() {
            r_inv.clone()
        } else {
            spd_inverse(r_delayed.clone(), "R(t-h)")?
        };
        let cross = &b * bd.transpose();
        let r_cross = &r_inv * &cross * &rd_inv;
        Ok(Self {
            c0: c.c0(t),
            a1: c.a1(t),
            a1_delayed: c.a1(td),
            a1d: c.a1d(t),
            q: &g * g.transpose(),
            q_cross: (&g * gd.transpose() + &gd * g.transpose()) * 0.5,
            obs_a0: c.obs_a0(t),
            obs_a: c.obs_a(t),
            obs_a_delayed: c.obs_a(td),
            r_inv,
            r_inv_delayed: rd_inv,
            r_cross,
            r,
            r_delayed,
            cross,
        })
    }

    /// This frame with the observation restricted to the components observed at `t`
    /// (`now(i)`) and at `t - h` (`delayed(i)`), model.md §10: `R(t)⁻¹` becomes
    /// `E(t) = R_OO(t)⁻¹` embedded with zeros, `R(t-h)⁻¹` becomes `E(t-h)`, and
    /// `R⁻¹ C R(t-h)⁻¹` becomes `E(t) C E(t-h)`.
    pub(crate) fn observed(
        &self,
        now: impl Fn(usize) -> bool + Copy,
        delayed: impl Fn(usize) -> bool + Copy,
    ) -> Result<Self> {
        let r_inv = crate::model::observed_inverse(&self.r, now, "observation.b bᵀ (R)")?;
        let r_inv_delayed = crate::model::observed_inverse(&self.r_delayed, delayed, "R(t-h)")?;
        let r_cross = &r_inv * &self.cross * &r_inv_delayed;
        Ok(Self {
            r_inv,
            r_inv_delayed,
            r_cross,
            ..self.clone()
        })
    }

    /// The drift `c0 + a1 z + a1d zd + a2 ⊗ (z, zd)` of eq. (1) at this frame's time,
    /// given its bilinear term `a2 ⊗ (z, zd)` (already computed).
    #[inline(always)]
    pub fn drift(&self, z: &VectorOf<D>, zd: &VectorOf<D>, bilinear: &VectorOf<D>) -> VectorOf<D> {
        let (a1z, a1dzd) = (mul(&self.a1, z), mul(&self.a1d, zd));
        build(z.shape_generic().0, nalgebra::U1, |i, _| {
            self.c0[i] + a1z[i] + a1dzd[i] + bilinear[i]
        })
    }

    fn check_finite(&self) -> Result<()> {
        let all = [
            ("model (c0)", self.c0.as_slice()),
            ("model.a (a1)", self.a1.as_slice()),
            ("model.a_delay (a1d)", self.a1d.as_slice()),
            ("model.b (Q = G Gᵀ)", self.q.as_slice()),
            ("observation.a0", self.obs_a0.as_slice()),
            ("observation.a", self.obs_a.as_slice()),
            ("observation.b (R⁻¹)", self.r_inv.as_slice()),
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
pub(crate) fn spd_inverse<O: Dim>(r: MatrixOf<O, O>, what: &str) -> Result<MatrixOf<O, O>>
where
    DefaultAllocator: Allocator<O, O> + Allocator<O>,
{
    r.cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| Error::NotPositiveDefinite { what: what.into() })
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> DelayModel<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The indices of the delayed state that the drift reads (columns of `a1d`, `k` of
    /// `a2`), over every delayed term (model.md §3, "Several delays"), in increasing order.
    pub(crate) fn delayed_components(&self, t: f64) -> Vec<usize> {
        let a1d = self.coefficients().a1d(t);
        let n = self.dims().0.value();
        let first = delayed_components(n, |i, k| a1d[(i, k)], self.a2().terms());
        if self.extra.is_empty() {
            return first;
        }
        let extra = self
            .extra
            .iter()
            .map(|e| delayed_components(n, |i, k| e.a1d[(i, k)], e.a2.terms()));
        union_of_components(std::iter::once(first).chain(extra))
    }

    /// The components each delayed term reads (the first, then the further ones; model.md
    /// §3, "Several delays"): a chain of stages per term and component.
    pub(crate) fn delayed_components_of_terms(&self, t: f64) -> Vec<(f64, Vec<usize>)> {
        let a1d = self.coefficients().a1d(t);
        let n = self.dims().0.value();
        std::iter::once((
            self.delay(),
            delayed_components(n, |i, k| a1d[(i, k)], self.a2().terms()),
        ))
        .chain(self.extra.iter().map(|e| {
            (
                e.delay,
                delayed_components(n, |i, k| e.a1d[(i, k)], e.a2.terms()),
            )
        }))
        .collect()
    }

    /// The further delayed terms' part of the drift, `Σ_i a1d_i zd_i + a2_i ⊗ (z, zd_i)`
    /// (model.md §3, "Several delays"), added to `out`; `zds[i]` is `z(t - h_i)` of the
    /// `i`-th further delay.
    pub(crate) fn add_extra_drift(
        &self,
        out: &mut VectorOf<D>,
        z: &VectorOf<D>,
        zds: &[VectorOf<D>],
    ) {
        for (i, zd) in zds.iter().enumerate().take(self.extra.len()) {
            self.add_extra_term(i, out, z, zd);
        }
    }

    /// The `i`-th further delayed term's part of the drift, `a1d_i zd + a2_i ⊗ (z, zd)`
    /// with `zd = z(t - h_i)`, added to `out` ([`DelayModel::add_extra_drift`] of one term).
    pub(crate) fn add_extra_term(
        &self,
        i: usize,
        out: &mut VectorOf<D>,
        z: &VectorOf<D>,
        zd: &VectorOf<D>,
    ) {
        if let Some(term) = self.extra.get(i) {
            out.gemv(1.0, &term.a1d, zd, 1.0);
            if !term.a2.terms().is_empty() {
                *out += term.a2.apply(z, zd);
            }
        }
    }
}

/// The sorted union of lists of components.
pub(crate) fn union_of_components(lists: impl IntoIterator<Item = Vec<usize>>) -> Vec<usize> {
    let mut all: Vec<usize> = lists.into_iter().flatten().collect();
    all.sort_unstable();
    all.dedup();
    all
}

/// The components `k` of `z(t-h)` that a drift with delayed linear term `a1d` and bilinear
/// terms `a2` reads: a non-zero column of `a1d`, or the delayed index of a term of `a2`.
pub(crate) fn delayed_components(
    n: usize,
    a1d: impl Fn(usize, usize) -> f64,
    a2: &[A2Term],
) -> Vec<usize> {
    (0..n)
        .filter(|&k| (0..n).any(|i| a1d(i, k) != 0.0) || a2.iter().any(|t| t.k == k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fused_contractions_equal_the_separate_ones(
            terms in prop::collection::vec((0usize..4, 0usize..4, 0usize..4, -3.0..3.0f64), 0..12),
            v in prop::collection::vec(-10.0..10.0f64, 4 * 3 + 16),
        ) {
            let a2 = Bilinear::new(terms.iter().map(|&(i, j, k, c)| A2Term { i, j, k, c }).collect(), 4).unwrap();
            let m = Vector::<4>::from_column_slice(&v[0..4]);
            let md = Vector::<4>::from_column_slice(&v[4..8]);
            let mdd = Vector::<4>::from_column_slice(&v[8..12]);
            let ptd = Matrix::<4, 4>::from_column_slice(&v[12..28]);
            let fused = a2.step_contractions(&m, &md, &mdd, &ptd);
            // bit-identity is the point: the filter's one pass must change no rounding
            prop_assert_eq!(fused.apply, a2.apply(&m, &md));
            prop_assert_eq!(fused.contract, a2.contract(&ptd));
            prop_assert_eq!(fused.dot_md, a2.dot_delayed(&md));
            prop_assert_eq!(fused.dot_mdd, a2.dot_delayed(&mdd));
            prop_assert_eq!(fused.dot_m, a2.dot_current(&m));
        }
    }
}
