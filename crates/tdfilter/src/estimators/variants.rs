//! The variants of the Theorem 1 filter (model.md §2, §6, §7): their equations' names, what
//! they refuse, and their [`Descriptor`]: the filter of `theorem1.rs`, or its point form
//! (`point.rs`) on point samples.

use super::registry::{Build, Descriptor, Likelihood, Sizes, Supports};
use super::runtime::with_dims;
use super::{EstimatorSpec, Filter, PointFilter, RuntimeFilter};
use crate::error::{Error, Num, Result};
use crate::estimators::Estimator;
use crate::model::{Alloc, ExtendedModel, Grid, Prior, Sampling};
use nalgebra::{DefaultAllocator, Dim, Dyn};

/// Which equations drive `P` and `P(t,t-h)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Theorem1Variant {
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

impl Theorem1Variant {
    /// Every variant, the default first.
    pub const ALL: &'static [Theorem1Variant] = &[
        Theorem1Variant::Paper,
        Theorem1Variant::GaussianClosure,
        Theorem1Variant::PaperHeldCrossCovariance,
    ];

    /// The variant's name: that of its [`Estimator`](crate::estimators::Estimator) (one name table).
    pub fn name(self) -> &'static str {
        crate::estimators::Estimator::from(self).name()
    }
}

impl From<Theorem1Variant> for Estimator {
    fn from(v: Theorem1Variant) -> Self {
        match v {
            Theorem1Variant::Paper => Estimator::Paper,
            Theorem1Variant::GaussianClosure => Estimator::GaussianClosure,
            Theorem1Variant::PaperHeldCrossCovariance => Estimator::PaperHeldPtd,
        }
    }
}

/// The refusal of a bilinear term in the current state (a name without a value in `a`,
/// model.md §3), which Theorem 1 does not cover.
pub(crate) fn refuse_current_bilinear(present: bool, variant: Theorem1Variant) -> Result<()> {
    if present {
        return Err(Error::Invalid {
            what: "model.a".into(),
            message: format!(
                "a name without a value in `a` is a parameter θ with a term θ x(t) in the drift, which the Theorem 1 filters ({}) do not cover (model.md §3): give it a value and fit it as a constant (tdfilter fit --fit NAME), or run the ekf, the erlang-chain or the pf",
                variant.name()
            ),
        });
    }
    Ok(())
}

/// A Theorem 1 filter's [`Descriptor`]: its variant.
pub(crate) struct Theorem1Descriptor(Theorem1Variant);

/// The paper's filter.
pub(crate) const PAPER: Theorem1Descriptor = Theorem1Descriptor(Theorem1Variant::Paper);
/// The Gaussian closure.
pub(crate) const GAUSSIAN_CLOSURE: Theorem1Descriptor =
    Theorem1Descriptor(Theorem1Variant::GaussianClosure);
/// The paper's filter with `P(t,t-h)` held.
pub(crate) const PAPER_HELD_PTD: Theorem1Descriptor =
    Theorem1Descriptor(Theorem1Variant::PaperHeldCrossCovariance);

impl Descriptor for Theorem1Descriptor {
    fn theorem1(&self) -> Option<Theorem1Variant> {
        Some(self.0)
    }

    fn likelihood(&self) -> Likelihood {
        Likelihood::Approximate
    }

    fn approximation(&self, _: &EstimatorSpec) -> Option<String> {
        Some(format!(
            "the {} filter's likelihood is approximate and biased for identification (docs/identification.md): the ekf is exact for this model (--estimator ekf)",
            Estimator::from(self.0)
        ))
    }

    fn supports(&self) -> Supports {
        Supports {
            every_start: false,
            names_in_a: false,
            exact_transition: super::ExactBetweenSamples::Never,
            several_delays: false,
        }
    }

    /// `m` over `2d + 1` steps, `P` over `d + 1`, the samples' patterns over `d + 1`.
    fn memory_bytes(&self, spec: &EstimatorSpec, s: Sizes) -> u128 {
        let (n, m, d) = (s.n as u128, s.m as u128, s.d as u128);
        let means = spec.history(2 * d) + 1;
        let variances = spec.history(d) + 1;
        (means * n + variances * n * n + (spec.history(d) + 1) * (m + 1)).saturating_mul(8)
    }

    fn work_per_step(&self, _: &EstimatorSpec, s: Sizes) -> f64 {
        (s.n * s.n) as f64
    }

    fn substeps(
        &self,
        model: &ExtendedModel,
        prior: &Prior<Dyn>,
        grid: Grid,
    ) -> Result<Option<usize>> {
        if model.samples != Sampling::Point {
            return Ok(None);
        }
        super::substeps(model, prior, grid.dt()).map(Some)
    }

    fn check(&self, model: &ExtendedModel, prior: &Prior<Dyn>, grid: Grid) -> Result<()> {
        refuse_current_bilinear(!model.a2_now.is_empty(), self.0)?;
        if model.samples == Sampling::Derivative {
            check_first_step(model, prior, grid.dt())?;
        }
        Ok(())
    }

    fn build(&self, b: &Build<'_>) -> Result<Box<dyn RuntimeFilter>> {
        with_dims!(b.model.dim(), b.model.obs_dim(), build(b, self.0))
    }
}

/// The filter, or its point form, in the dimensions `d`, `o`.
fn build<D: Dim, O: Dim>(
    d: D,
    o: O,
    b: &Build<'_>,
    variant: Theorem1Variant,
) -> Result<Box<dyn RuntimeFilter>>
where
    DefaultAllocator: Alloc<D, O>,
    Filter<D, O>: RuntimeFilter + 'static,
    PointFilter<D, O>: RuntimeFilter + 'static,
{
    let (model, prior) = b.in_dims(d, o)?;
    let horizon = b.spec.horizon;
    Ok(match b.substeps {
        Some(substeps) => Box::new(PointFilter::new(
            model, &prior, b.grid, variant, substeps, horizon,
        )?),
        None => Box::new(Filter::with_horizon(
            model, &prior, b.grid, variant, horizon,
        )?),
    })
}

/// Refuse a prior for which the explicit Euler step of the variance equation (4) must
/// overshoot: `P_1 = P_0 - P_0 S P_0 dt + …` loses positive semi-definiteness when
/// `dt · λmax(P0 S) > 1`, `S = Aᵀ R⁻¹ A` (model.md §4). `λ(P0 S) = λ(C P0 Cᵀ)` with
/// `Cᵀ C = S`, a symmetric `M x M` problem. Only the Theorem 1 filters take that explicit
/// step; the EKF, the chain and the particle filter are not refused by it.
fn check_first_step(model: &ExtendedModel, prior: &Prior<Dyn>, dt: f64) -> Result<()> {
    let r = &model.obs_b * model.obs_b.transpose();
    let Some(r_inv) = r.cholesky().map(|c| c.inverse()) else {
        return Ok(()); // refused by the construction already
    };
    let Some(u) = r_inv.cholesky() else {
        return Ok(());
    };
    let c = u.l().transpose() * &model.obs_a;
    let p0 = prior.p0();
    let lambda = (&c * p0 * c.transpose())
        .symmetric_eigenvalues()
        .iter()
        .fold(0.0_f64, |a, &l| a.max(l));
    if dt * lambda > 1.0 && model.noise_per_sample {
        // R = diag(σ²) dt: dt · λmax(P0 S) = λmax(P0 Aᵀ diag(σ)⁻² A) at every dt
        return Err(Error::Invalid {
            what: "filter.p0".into(),
            message: format!(
                "dt · λmax(P0 S) = {} > 1 (S = Aᵀ R⁻¹ A): the explicit step of the variance equation overshoots below zero at the first step. With the noise per sample (observation.noise_std) R = diag(noise_std²) dt, so dt · λmax(P0 S) is the same at every dt: a record of samples with a noise each is read as point samples, [observation] samples = \"point\" (model.md §4), which the Theorem 1 filters integrate in sub-steps; or take a prior variance below {} times this one",
                Num(dt * lambda),
                Num(1.0 / (dt * lambda))
            ),
        });
    }
    if dt * lambda > 1.0 {
        return Err(Error::Invalid {
            what: "filter.p0".into(),
            message: format!(
                "dt · λmax(P0 S) = {} > 1 (S = Aᵀ R⁻¹ A): the explicit step of the variance equation overshoots below zero at the first step; take run.dt <= {} or a smaller prior variance, or, for a record of point samples, [observation] samples = \"point\" (model.md §4)",
                Num(dt * lambda),
                Num(1.0 / lambda)
            ),
        });
    }
    Ok(())
}
