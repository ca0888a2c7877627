//! The point-sample form of the Theorem 1 filters (model.md §4, "Point samples").
//!
//! A record's sample is `y_k = A0 + A z(t_k) + v_k`, `Cov v_k = R / dt`: the state at the
//! sample's time seen through noise, not the derivative of an observation process over an
//! interval. Integrating it as `Δy_k = y_k dt` (the paper's form) gives the gain
//! `P Aᵀ (R/dt)⁻¹`, which overshoots as soon as `P` is large against the sample's noise —
//! the divergence at the first sample of a yearly record. [`PointFilter`] instead runs,
//! per record step `k -> k+1`,
//!
//! ```text
//! update at t_k:   S = A P Aᵀ + R/dt,   G_k = P Aᵀ S⁻¹
//!                  m⁺ = m + G_k (y_k − A0 − A m)
//!                  P⁺ = (I − G_k A) P (I − G_k A)ᵀ + G_k (R/dt) G_kᵀ
//!                  P(t,t-h)⁺ = (I − G_k A) P(t,t-h) (I − G_{k-d} A(t-h))ᵀ          gaussian-closure
//!                  P(t,t-h)⁺ = P(t,t-h) − ½ (G_k C̃ G_{k-d}ᵀ + G_{k-d} C̃ᵀ G_kᵀ),  C̃ = B(t) B(t-h)ᵀ/dt   paper
//! predict:         n sub-steps of the variant's own step with nothing observed, δ = dt / n
//! ```
//!
//! (`P(t,t-h)` is left at `Rtd` while `t < t0 + h`, as in every form.) The sub-steps are
//! the filter's own step on the grid `t0 + j δ` with the delay `d n` sub-steps, so the
//! equations between samples are those of model.md §2, §6, §7 written once; the update is
//! the discrete Bayes update, and the log-likelihood that of the samples' Gaussian
//! predictive law (model.md §9, as the `ekf`'s).

use super::gaussian::{inverse_and_logdet, loglik_term};
use super::{Filter, FilterState, Theorem1Variant};
use crate::error::{Error, Result};
use crate::model::{Alloc, DelayModel, ExtendedModel, Frame, Grid, MatrixOf, Prior, VectorOf};
use crate::ring::Ring;
use crate::validate::{all_finite, nonnegative_diagonal};
use nalgebra::{DefaultAllocator, Dim, Dyn, U1};

/// The accuracy the sub-steps are chosen for: `ρ δ <= SUBSTEP_ACCURACY`, `ρ` the bound on
/// the rate of the moment equations of [`substeps`] (model.md §4, "Point samples").
pub const SUBSTEP_ACCURACY: f64 = 1e-3;

/// The most sub-steps per sample (a larger need is refused, naming it).
pub const MAX_SUBSTEPS: usize = crate::model::MAX_INTEGRATION_STEPS;

/// The sub-steps per sample of the point-sample form: `n = ceil(ρ dt / SUBSTEP_ACCURACY)`
/// (at least 1) with the rate bound `ρ` of [`crate::model::rate_bound`], so that explicit
/// Euler's error over one sub-step, `O((ρ δ)²)`, stays below `1e-6` of the moments.
pub fn substeps(model: &ExtendedModel, prior: &Prior<Dyn>, dt: f64) -> Result<usize> {
    crate::model::steps_for_accuracy(
        crate::model::rate_bound(model, prior),
        dt,
        SUBSTEP_ACCURACY,
        "observation.samples",
    )
}

/// A Theorem 1 filter reading point samples (module docs; model.md §4, "Point samples").
#[derive(Debug, Clone)]
pub struct PointFilter<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The filter on the sub-step grid `t0 + j δ` (delay `d n` sub-steps).
    inner: Filter<D, O>,
    /// The record's grid.
    grid: Grid,
    /// Sub-steps per sample.
    n: usize,
    /// The delay in samples.
    d: usize,
    /// The gains `G_{k-1}, .., G_{k-d}` of the last `d` samples (zero columns where missing).
    gains: Ring<MatrixOf<D, O>>,
    /// The coefficients with nothing observed (the sub-steps' frame).
    blind: Frame<D, O>,
    /// `R / dt`, its inverse and log-determinant (a complete sample's no-signal law).
    r_sample: MatrixOf<O, O>,
    r_sample_inv: MatrixOf<O, O>,
    r_sample_logdet: f64,
    /// `C̃ = B(t) B(t-h)ᵀ / dt` (the paper's `P(t,t-h)` update).
    cross_sample: MatrixOf<O, O>,
    /// The sample of a sub-step: zeros, recorded as all missing.
    zeros: Vec<f64>,
    nans: Vec<f64>,
    /// The record step `k`.
    k: usize,
    /// The known input (model.md §12) on the sub-step grid, held over each record step
    /// (zero-order hold), and the input of the current record step.
    input: Option<crate::model::KnownInput<D, O>>,
    u: Vec<f64>,
}

impl<D: Dim, O: Dim> PointFilter<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The point-sample form of `variant` for `model` on the record's `grid`, with `n`
    /// sub-steps per sample ([`substeps`]), for a run of at most `horizon` samples when one
    /// is given.
    pub fn new(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        variant: Theorem1Variant,
        n: usize,
        horizon: Option<usize>,
    ) -> Result<Self> {
        let d = grid.delay_steps(model.delay())?;
        let fine = Grid::new(grid.t0(), grid.dt() / n as f64)?;
        let (input_model, tau) = (model.input().cloned(), model.delays().input);
        let inner = Filter::with_horizon(
            model.with_input(None, 0.0)?,
            prior,
            fine,
            variant,
            horizon.map(|h| h.saturating_mul(n)),
        )?;
        let frame = inner.stepper().frame();
        let blind = frame.observed(|_| false, |_| false)?;
        let dt = grid.dt();
        let r_sample = frame.r.scale(1.0 / dt);
        let cross_sample = frame.cross.scale(1.0 / dt);
        let (r_sample_inv, r_sample_logdet) = inverse_and_logdet(r_sample.clone(), "R/dt")?;
        // the input is held over each sample interval and its dead time counted on the
        // sub-step grid, so that each sub-step sees the delayed input of its own time
        // (exact zero-order hold in the limit, model.md §12)
        let input = input_model
            .map(|i| {
                crate::model::KnownInput::new(
                    &i,
                    tau,
                    frame,
                    &fine,
                    horizon.map(|h| h.saturating_mul(n)),
                )
            })
            .transpose()?;
        let (nd, no) = inner.stepper().model().dims();
        let gains = Ring::try_new(
            d,
            MatrixOf::<D, O>::zeros_generic(nd, no),
            "the gains of the last d samples",
        )?;
        Ok(Self {
            inner,
            grid,
            n,
            d,
            gains,
            blind,
            r_sample,
            r_sample_inv,
            r_sample_logdet,
            cross_sample,
            zeros: vec![0.0; no.value()],
            nans: vec![f64::NAN; no.value()],
            k: 0,
            input,
            u: Vec::new(),
        })
    }

    /// Sub-steps per sample.
    pub fn substeps(&self) -> usize {
        self.n
    }

    /// The state at the current record step (`k` counts sub-steps).
    pub fn state(&self) -> &FilterState<D> {
        self.inner.state()
    }

    /// Consume the point sample `y_k` (length `M`, NaN = missing): the update at `t_k`,
    /// then the prediction to `t_{k+1}` in sub-steps.
    pub fn step_slice(&mut self, y: &[f64]) -> Result<()> {
        let (k, t) = (self.k, self.grid.time(self.k));
        super::runtime::check_len(k, self.zeros.len(), y)?;
        if let Some(input) = &mut self.input {
            input.take(k.saturating_mul(self.n))?;
        }
        let updated = self.update(y)?;
        self.inner.correct(updated);
        for j in 0..self.n {
            if j > 0 && self.input.is_some() {
                self.apply_input()?;
                if let Some(input) = &mut self.input {
                    input.take(k.saturating_mul(self.n) + j)?;
                }
            }
            self.inner
                .step_with_frame(&self.blind, &self.zeros, &self.nans)?;
        }
        super::runtime::finite_loglik(self.inner.state().loglik, k, t)?;
        self.k += 1;
        Ok(())
    }

    /// The discrete Bayes update of `(m, P, P(t,t-h))` with the sample `y_k` (module docs),
    /// its gain pushed to the history of gains.
    fn update(&mut self, y: &[f64]) -> Result<FilterState<D>> {
        let (k, t, d) = (self.k, self.grid.time(self.k), self.d);
        let frame = self.inner.stepper().frame();
        let (nd, no) = self.inner.stepper().model().dims();
        let state = self.inner.state();
        let (m, p, ptd) = (&state.m, &state.p, &state.ptd);
        let complete = super::is_complete(y);
        // Missing components (model.md §10): their rows of A and A0 and of the sample set
        // to zero, R/dt decoupled, so the update is that of the observed components.
        let observed = |i: usize| !y[i].is_nan();
        let (mut a, mut a0) = (frame.obs_a.clone(), frame.obs_a0.clone());
        let (r_sample, y, r_inv, r_logdet) = if complete {
            (
                self.r_sample.clone(),
                VectorOf::<O>::from_column_slice_generic(no, U1, y),
                self.r_sample_inv.clone(),
                self.r_sample_logdet,
            )
        } else {
            for i in (0..no.value()).filter(|&i| !observed(i)) {
                a.row_mut(i).fill(0.0);
                a0[i] = 0.0;
            }
            let r = super::decoupled(&self.r_sample, observed);
            let (inv, logdet) = inverse_and_logdet(r.clone(), "R/dt")?;
            (r, super::filled(no, y), inv, logdet)
        };
        let diverged = |quantity| Error::Diverged {
            step: k,
            time: t,
            quantity,
        };
        let u = p * a.transpose(); //                          P Aᵀ
        let s = &a * &u + &r_sample; //                        A P Aᵀ + R/dt
        let (s_inv, s_logdet) = inverse_and_logdet(s, "innovation covariance")
            .map_err(|_| diverged("the innovation covariance is not positive definite"))?;
        let nu = &y - &a0 - &a * m;
        let loglik = state.loglik + loglik_term(&y, (&r_inv, r_logdet), &nu, (&s_inv, s_logdet));
        let g = &u * &s_inv; //                                G_k
        let m_next = m + &g * &nu;
        let i_ga = MatrixOf::<D, D>::identity_generic(nd, nd) - &g * &a;
        let joseph = &i_ga * p * i_ga.transpose() + &g * &r_sample * g.transpose();
        let p_next = (&joseph + joseph.transpose()) * 0.5;
        let variant = self.inner.stepper().variant();
        let ptd_next = if k >= d && variant != Theorem1Variant::PaperHeldCrossCovariance {
            let g_delayed = match self.gains.lag(d.saturating_sub(1)) {
                Some(gd) if d > 0 => gd,
                _ => &g,
            };
            match variant {
                Theorem1Variant::GaussianClosure => {
                    let i_ga_delayed = MatrixOf::<D, D>::identity_generic(nd, nd)
                        - g_delayed * &frame.obs_a_delayed;
                    &i_ga * ptd * i_ga_delayed.transpose()
                }
                _ => {
                    let u = &g * &self.cross_sample * g_delayed.transpose();
                    ptd - (&u + u.transpose()) * 0.5
                }
            }
        } else {
            ptd.clone()
        };
        if !(all_finite(m_next.as_slice())
            && all_finite(p_next.as_slice())
            && nonnegative_diagonal(&p_next)
            && all_finite(ptd_next.as_slice()))
        {
            return Err(diverged("the update at a point sample is not finite"));
        }
        self.gains.push(&g);
        Ok(FilterState {
            k: state.k,
            t: state.t,
            m: m_next,
            p: p_next,
            ptd: ptd_next,
            loglik,
        })
    }

    /// Give the known input `u_k` of the next sample interval (model.md §12): the update
    /// at `t_k` reads `A0(t_k)`, every sub-step to `t_{k+1}` the drift's `c0(t_k)`.
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        if self.input.is_none() {
            return Err(super::no_input());
        }
        self.u.clear();
        self.u.extend_from_slice(u);
        self.apply_input()
    }

    /// The record step's input `u_k` at the next sub-step: `c0` with the delayed input of
    /// that sub-step's time, into the frame and the sub-steps' frame.
    fn apply_input(&mut self) -> Result<()> {
        let Some(input) = &mut self.input else {
            return Err(super::no_input());
        };
        let frame = self.inner.frame_mut();
        input.apply(&self.u, frame)?;
        self.blind.c0.copy_from(&frame.c0);
        self.blind.obs_a0.copy_from(&frame.obs_a0);
        Ok(())
    }

    /// Start again from `prior` with a delay of `d` samples, reusing the storage (for `d`
    /// up to the delay the filter was built for).
    pub fn restart_with_delay(&mut self, prior: &Prior<D>, d: usize) -> Result<()> {
        if d > self.gains_capacity() {
            return Err(Error::Invalid {
                what: "restart_with_delay".into(),
                message: format!(
                    "a delay of {d} samples does not fit a filter built for {}",
                    self.gains_capacity()
                ),
            });
        }
        self.inner
            .restart_with_delay(prior, d.saturating_mul(self.n))?;
        if let Some(input) = &mut self.input {
            let frame = self.inner.frame_mut();
            input.restart(frame);
            self.blind.c0.copy_from(&frame.c0);
            self.blind.obs_a0.copy_from(&frame.obs_a0);
        }
        self.d = d;
        let (nd, no) = self.inner.stepper().model().dims();
        self.gains
            .refill(&MatrixOf::<D, O>::zeros_generic(nd, no), 0);
        self.k = 0;
        Ok(())
    }

    fn gains_capacity(&self) -> usize {
        self.gains.capacity()
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes() + self.gains.bytes()
    }
}

impl<D: Dim, O: Dim> super::RuntimeFilter for PointFilter<D, O>
where
    DefaultAllocator: Alloc<D, O>,
    Self: Send,
{
    fn dim(&self) -> usize {
        self.inner.state().m.len()
    }
    fn obs_dim(&self) -> usize {
        self.zeros.len()
    }
    fn step(&mut self, y: &[f64]) -> Result<()> {
        self.step_slice(y)
    }
    fn k(&self) -> usize {
        self.k
    }
    fn t(&self) -> f64 {
        self.grid.time(self.k)
    }
    fn m(&self) -> &[f64] {
        self.inner.state().m.as_slice()
    }
    fn p(&self) -> &[f64] {
        self.inner.state().p.as_slice()
    }
    fn ptd(&self) -> Option<&[f64]> {
        Some(self.inner.state().ptd.as_slice())
    }
    fn p_delayed(&self) -> Option<&[f64]> {
        self.inner
            .history()
            .p(self.d.saturating_mul(self.n))
            .map(|p| p.as_slice())
    }
    fn memory_bytes(&self) -> usize {
        PointFilter::memory_bytes(self)
    }
    fn loglik(&self) -> f64 {
        self.inner.state().loglik
    }
    fn restart(&mut self, prior: &Prior<Dyn>) -> Result<()> {
        let prior = prior.to_dim(self.inner.state().m.shape_generic().0)?;
        PointFilter::restart_with_delay(self, &prior, self.d)
    }
    fn restart_with_delay(&mut self, prior: &Prior<Dyn>, d: usize) -> Result<()> {
        let prior = prior.to_dim(self.inner.state().m.shape_generic().0)?;
        PointFilter::restart_with_delay(self, &prior, d)
    }
    fn set_input(&mut self, u: &[f64]) -> Result<()> {
        PointFilter::set_input(self, u)
    }
}
