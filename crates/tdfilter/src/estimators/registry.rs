//! The estimator registry: every estimator by one name ([`Estimator`]), with its options
//! ([`EstimatorSpec`], [`EstimatorOptions`]), its memory and work estimated before
//! anything is allocated, and the factory that builds it ([`runtime_estimator`]).
//!
//! Here too: the trait every estimator is run through ([`RuntimeFilter`]) and the options
//! estimators take ([`EstimatorOption`]). Adding an estimator is three files: its own
//! (the filter and its [`RuntimeFilter`] impl), a variant here with its name, memory, work
//! and factory arm (and a line of [`EstimatorOption`]'s table for an option of its own),
//! and its `mod` line in `estimators/mod.rs`; the command line, Python, the studies and
//! the page take it from the tables.

use super::runtime::with_dims;
use super::{DelayEkf, ErlangChain, Filter, ParticleFilter, PointFilter, Theorem1Variant};
use crate::error::{Error, Num, Result};
use crate::model::{Alloc, DelayModel, ExtendedModel, Grid, Prior, Sampling, Start, VectorOf};
use crate::names::named;
use nalgebra::{Const, DefaultAllocator, Dim, Dyn};

/// An estimator: a variant of the Theorem 1 filter, the delay-augmented EKF or the
/// particle filter. Its name table (`"paper"`, `"gaussian-closure"`, …) is the one used
/// by scenario files, the command line, the browser demo and output.
///
/// ```
/// use tdfilter::Estimator;
/// let e: Estimator = "gaussian-closure".parse()?;
/// assert_eq!(e, Estimator::GaussianClosure);
/// assert_eq!(e.to_string(), "gaussian-closure");
/// assert!("kalman".parse::<Estimator>().is_err());
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Estimator {
    /// The paper's equations (20)-(22) (model.md §2). The default.
    #[default]
    Paper,
    /// The Gaussian moment closure (model.md §6; not the paper's equations).
    GaussianClosure,
    /// Hypothesis about the paper's figures: `P(t,t-h)` held at its initial value (model.md §7).
    PaperHeldPtd,
    /// The delay-augmented Kalman filter; exact when no parameter is unknown (model.md §8).
    Ekf,
    /// The bootstrap particle filter (model.md §8).
    Pf,
    /// The linear chain trick: the delay as `k` first-order stages, an extended Kalman
    /// filter on the augmented state (model.md §8; an approximation of the delay).
    ErlangChain,
}

named!(Estimator, "estimator" {
    Paper => "paper", "the paper's Theorem 1 filter, eqs (20)-(22) (model.md §2)";
    GaussianClosure => "gaussian-closure", "Gaussian moment closure of the same system (model.md §6; not the paper's)";
    PaperHeldPtd => "paper-held-ptd", "hypothesis: the paper's filter with P(t,t-h) held at its initial value (model.md §7)";
    Ekf => "ekf", "delay-augmented Kalman filter, exact without unknowns; memory (N + r d)²/2 doubles, r the delayed components (model.md §8)";
    Pf => "pf", "bootstrap particle filter with per-particle delay history (model.md §8)";
    ErlangChain => "erlang-chain", "the linear chain trick: the delay as --stages first-order stages, an EKF without delay (model.md §8; approximate)";
});

impl Estimator {
    /// The variant of the Theorem 1 filter this estimator runs, if it is one.
    pub const fn variant(self) -> Option<Theorem1Variant> {
        match self {
            Estimator::Paper => Some(Theorem1Variant::Paper),
            Estimator::GaussianClosure => Some(Theorem1Variant::GaussianClosure),
            Estimator::PaperHeldPtd => Some(Theorem1Variant::PaperHeldCrossCovariance),
            Estimator::Ekf | Estimator::Pf | Estimator::ErlangChain => None,
        }
    }

    /// Whether it carries the cross-covariance `P(t,t-h)` (the Theorem 1 filters do).
    pub const fn has_cross_covariance(self) -> bool {
        self.variant().is_some()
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

/// An option of one estimator (`--particles`, `particles=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum EstimatorOption {
    /// Particles of the particle filter.
    Particles,
    /// Stages of the Erlang chain.
    Stages,
}

named!(EstimatorOption, "estimator option" {
    Particles => "particles", "Particles of the particle filter (pf only), 2 to 10,000,000 [default: 1000]";
    Stages => "stages", "Stages of the Erlang chain (erlang-chain only), 1 to 1000 [default: 10]";
});

impl EstimatorOption {
    /// The estimator that takes it.
    pub const fn estimator(self) -> Estimator {
        match self {
            EstimatorOption::Particles => Estimator::Pf,
            EstimatorOption::Stages => Estimator::ErlangChain,
        }
    }

    /// The estimator that takes it, as the refusal of a misplaced option names it.
    const fn taker(self) -> &'static str {
        match self {
            EstimatorOption::Particles => "the particle filter (pf)",
            EstimatorOption::Stages => "erlang-chain",
        }
    }

    /// Its value when not given.
    pub const fn default_value(self) -> usize {
        match self {
            EstimatorOption::Particles => 1000,
            EstimatorOption::Stages => 10,
        }
    }

    /// The values it may take, `(lo, hi)` inclusive.
    pub const fn range(self) -> (usize, usize) {
        match self {
            EstimatorOption::Particles => (2, 10_000_000),
            EstimatorOption::Stages => (1, 1000),
        }
    }

    /// `value` if it lies in [`EstimatorOption::range`], else an error naming the range.
    pub fn check(self, value: usize) -> Result<usize> {
        let (lo, hi) = self.range();
        if (lo..=hi).contains(&value) {
            Ok(value)
        } else {
            Err(Error::Invalid {
                what: self.name().into(),
                message: format!("{value} is outside {lo}..={hi}"),
            })
        }
    }
}

/// The options given for a run or a study, by name; each checked against its range when
/// set, and against the estimators by [`EstimatorOptions::check_for`]. What is not given
/// takes its default.
///
/// ```
/// use tdfilter::estimators::{EstimatorOption, EstimatorOptions};
/// use tdfilter::Estimator;
/// let mut o = EstimatorOptions::default();
/// o.set("particles".parse()?, 500)?;
/// assert_eq!(o.get(EstimatorOption::Particles), 500);
/// assert_eq!(o.get(EstimatorOption::Stages), 10);
/// assert!(o.set(EstimatorOption::Particles, 1).is_err());
/// assert!(o.check_for(&[Estimator::Ekf]).is_err()); // the EKF takes no particles
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct EstimatorOptions {
    given: [Option<usize>; EstimatorOption::ALL.len()],
}

impl EstimatorOptions {
    /// Give `option` the value `value` (checked against its range).
    pub fn set(&mut self, option: EstimatorOption, value: usize) -> Result<()> {
        self.given[option as usize] = Some(option.check(value)?);
        Ok(())
    }

    /// The same, by value.
    pub fn with(mut self, option: EstimatorOption, value: usize) -> Result<Self> {
        self.set(option, value)?;
        Ok(self)
    }

    /// The value of `option`: the given one, else its default.
    pub fn get(&self, option: EstimatorOption) -> usize {
        self.given[option as usize].unwrap_or(option.default_value())
    }

    /// The options given, in the table's order.
    pub fn given(&self) -> impl Iterator<Item = (EstimatorOption, usize)> + '_ {
        EstimatorOption::ALL
            .iter()
            .filter_map(|&o| self.given[o as usize].map(|v| (o, v)))
    }

    /// Refuse an option given for estimators that do not take it (rather than leaving it
    /// silently unused).
    pub fn check_for(&self, estimators: &[Estimator]) -> Result<()> {
        for (option, _) in self.given() {
            if !estimators.contains(&option.estimator()) {
                return Err(Error::Invalid {
                    what: option.name().into(),
                    message: format!(
                        "only {} takes it, and the estimators are {}",
                        option.taker(),
                        estimators
                            .iter()
                            .map(|e| e.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
        }
        Ok(())
    }
}

/// A filter of any size, on slices (column-major matrices).
pub trait RuntimeFilter: Send {
    /// `N`.
    fn dim(&self) -> usize;
    /// `M`.
    fn obs_dim(&self) -> usize;
    /// Consume `y_k` (length `M`) and advance to `k+1`. A log-likelihood that is no
    /// longer finite after it (a truth that explodes, say) is [`Error::Diverged`], as a
    /// non-finite `m` or `P` is; the estimator is not to be stepped again then.
    fn step(&mut self, y: &[f64]) -> Result<()>;
    /// Current step `k`.
    fn k(&self) -> usize;
    /// Current time `t_k`.
    fn t(&self) -> f64;
    /// `m_k` (length `N`).
    fn m(&self) -> &[f64];
    /// `P_k`, column-major `N x N`.
    fn p(&self) -> &[f64];
    /// `P(t_k, t_k-h)`, column-major `N x N`, for filters that carry it.
    fn ptd(&self) -> Option<&[f64]>;
    /// `P(t_{k-d})` from the history, column-major (for diagnostics).
    fn p_delayed(&self) -> Option<&[f64]>;
    /// Bytes held.
    fn memory_bytes(&self) -> usize;
    /// The log-likelihood of the samples consumed so far, against the no-signal model
    /// (model.md §9).
    fn loglik(&self) -> f64;
    /// The samples, from the first, whose log-density `loglik` leaves out (the diffuse
    /// start's burn-in, model.md §2): 0 unless the estimator was started diffuse.
    fn loglik_burn_rows(&self) -> usize {
        0
    }
    /// Give the known input `u_k` (length `L`) of the next step (model.md §12): needed
    /// before every step of a model with an input, an error for a model without one.
    fn set_input(&mut self, u: &[f64]) -> Result<()>;
    /// Start again from `prior` at step 0, reusing the storage, where the estimator can
    /// (the Theorem 1 filters and their point form): afterwards it is, bit for bit, the
    /// estimator [`runtime_estimator`] builds from the same model, `prior`, grid and spec.
    /// An error for the others (they are built anew).
    fn restart(&mut self, prior: &Prior<Dyn>) -> Result<()> {
        let _ = prior;
        Err(Error::Invalid {
            what: "restart".into(),
            message: "this estimator is built anew for each run".into(),
        })
    }
    /// A copy of this estimator in its present state, where it can be copied (the EKF, the
    /// Erlang chain and the particle filter, which cannot [`RuntimeFilter::restart`]): a
    /// copy kept from just after it was built starts again bit for bit as a new one, at
    /// the price of copying its storage instead of building it from the prior. `None` for
    /// the others.
    fn boxed_clone(&self) -> Option<Box<dyn RuntimeFilter>> {
        None
    }
    /// Start again from `prior` with a delay of `d` steps, reusing the storage, where the
    /// estimator can (the Theorem 1 filters, for `d` up to the delay they were built for);
    /// an error otherwise.
    fn restart_with_delay(&mut self, prior: &Prior<Dyn>, d: usize) -> Result<()> {
        let _ = (prior, d);
        Err(Error::Invalid {
            what: "restart_with_delay".into(),
            message: "this estimator is rebuilt for each delay".into(),
        })
    }
}

/// An estimator with its options: what [`runtime_estimator`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EstimatorSpec {
    /// Which estimator.
    pub estimator: Estimator,
    /// Its options (particles, stages; the others' are ignored).
    pub options: EstimatorOptions,
    /// Seed of the particle filter's random numbers (ignored by the others).
    pub seed: u64,
    /// The run's length in steps, if known: histories longer than it are not allocated.
    pub horizon: Option<usize>,
    /// The most memory the estimator may take, in bytes (checked before allocating).
    pub max_memory: u64,
}

impl EstimatorSpec {
    /// The default memory limit, 4 GiB.
    pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;

    /// `estimator` with the default options and the particle filter's seed derived from
    /// the simulation seed `run_seed` ([`pf_seed`]).
    pub fn new(estimator: Estimator, run_seed: u64) -> Self {
        Self {
            estimator,
            options: EstimatorOptions::default(),
            seed: pf_seed(run_seed),
            horizon: None,
            max_memory: Self::DEFAULT_MAX_MEMORY,
        }
    }

    /// The same with `options`.
    pub fn options(self, options: EstimatorOptions) -> Self {
        Self { options, ..self }
    }

    /// The same for a run of `steps` steps.
    pub fn horizon(self, steps: usize) -> Self {
        Self {
            horizon: Some(steps),
            ..self
        }
    }

    /// The same with a memory limit of `bytes`.
    pub fn max_memory(self, bytes: u64) -> Self {
        Self {
            max_memory: bytes,
            ..self
        }
    }

    /// The particles of the particle filter.
    pub fn particles(&self) -> usize {
        self.options.get(EstimatorOption::Particles)
    }

    /// The stages of the Erlang chain.
    pub fn stages(&self) -> usize {
        self.options.get(EstimatorOption::Stages)
    }

    /// The bytes this estimator needs for a state of dimension `n`, `m` observations, a
    /// delay of `d` steps and `r` components of the state read delayed (the histories and,
    /// for the EKF, the augmented covariance), as computed before anything is allocated.
    /// Saturates instead of overflowing.
    pub fn memory_bytes(&self, n: usize, m: usize, d: usize, r: usize) -> u128 {
        let k = self.horizon.map_or(u128::MAX, |h| h as u128);
        let f = 8u128;
        match self.estimator {
            Estimator::Ekf => DelayEkf::<Dyn, Dyn>::bytes_needed(n, m, d, r),
            Estimator::ErlangChain => {
                let len = n as u128 + r as u128 * self.stages() as u128;
                len.saturating_mul(len).saturating_mul(3 * f)
            }
            Estimator::Pf => {
                let (n, d, r) = (n as u128, (d as u128).min(k), r as u128);
                let p = self.particles() as u128;
                p.saturating_mul((d + 1).saturating_mul(r) * 2 + 2 * n)
                    .saturating_mul(f)
                    .saturating_add(p * 256)
            }
            _ => {
                let (n, m, d) = (n as u128, m as u128, d as u128);
                let means = (2 * d).min(k) + 1;
                let variances = d.min(k) + 1;
                (means * n + variances * n * n + (d.min(k) + 1) * (m + 1)).saturating_mul(f)
            }
        }
    }

    /// The work of one step, in the estimator's own unit, for the same sizes as
    /// [`EstimatorSpec::memory_bytes`]: multiply-adds of the covariance update for the
    /// Kalman filters (`(N + r d)²/2` for the EKF's augmented state, `(N + r k)²/2` for
    /// the chain's), particles for the particle filter, `N²` for a Theorem 1 filter.
    /// What a caller with a budget (the page) checks before running.
    pub fn work_per_step(&self, n: usize, d: usize, r: usize) -> f64 {
        let square = |len: usize| (len as f64) * (len as f64) / 2.0;
        match self.estimator {
            Estimator::Ekf => square(n + r * d),
            Estimator::ErlangChain => square(n + r * self.stages()),
            Estimator::Pf => self.particles() as f64,
            _ => (n * n) as f64,
        }
    }
}

/// The particle filter's seed for a record simulated with `run_seed`: a fixed mix, so
/// that the filter's random numbers never repeat the simulation's.
pub const fn pf_seed(run_seed: u64) -> u64 {
    run_seed ^ 0x5EED
}

/// The sub-steps per sample of a Theorem 1 filter reading point samples (model.md §4,
/// "Point samples"), `None` for every other estimator or form.
fn point_substeps(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    grid: Grid,
    spec: &EstimatorSpec,
) -> Result<Option<usize>> {
    if spec.estimator.variant().is_none() || model.samples != Sampling::Point {
        return Ok(None);
    }
    super::substeps(model, prior, grid.dt()).map(Some)
}

/// Refuse, before allocating, an estimator that needs more than `spec.max_memory` (a
/// point-sample form's history holds `substeps` entries per sample).
fn check_memory(
    model: &ExtendedModel,
    grid: Grid,
    spec: &EstimatorSpec,
    substeps: Option<usize>,
) -> Result<()> {
    let (n, m, delay) = (model.dim(), model.obs_dim(), model.delay);
    let d = grid.delay_steps(delay)?;
    let spec = match (substeps, spec.horizon) {
        (Some(s), Some(h)) => spec.horizon(h.saturating_mul(s)),
        _ => *spec,
    };
    let history = d.saturating_mul(substeps.unwrap_or(1));
    let input = input_history_bytes(model, grid, spec.horizon)?;
    let bytes = spec
        .memory_bytes(n, m, history, model.delayed_components())
        .saturating_add(input);
    if bytes > spec.max_memory as u128 && input > bytes / 2 {
        return Err(Error::MemoryLimit {
            what: format!(
                "the {} estimator's history of the known input (its dead time of {} at dt = {})",
                spec.estimator.name(),
                Num(model.input.as_ref().map_or(0.0, |i| i.delay)),
                Num(grid.dt())
            ),
            needed: bytes,
            limit: spec.max_memory,
        });
    }
    if bytes > spec.max_memory as u128 {
        return Err(Error::TooMuchMemory {
            what: spec.estimator.name(),
            bytes,
            limit: spec.max_memory,
            delay,
            dt: grid.dt(),
            d,
        });
    }
    Ok(())
}

/// The bytes of the known input's dead-time history for a run of at most `horizon` steps
/// ([`crate::model::input_history_slots`] inputs of `L`), 0 without an input: counted in
/// the memory limit with the estimator's own.
pub fn input_history_bytes(
    model: &ExtendedModel,
    grid: Grid,
    horizon: Option<usize>,
) -> Result<u128> {
    let Some(input) = &model.input else {
        return Ok(0);
    };
    let (steps, _) = crate::model::dead_time_steps(input.delay, grid.dt())?;
    let slots = crate::model::input_history_slots(steps, horizon) as u128;
    Ok(slots.saturating_mul(input.inputs as u128 * 8))
}

fn make_estimator<D: Dim, O: Dim>(
    d: D,
    o: O,
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    grid: Grid,
    spec: EstimatorSpec,
) -> Result<Box<dyn RuntimeFilter>>
where
    DefaultAllocator: Alloc<D, O>,
    Filter<D, O>: RuntimeFilter + 'static,
    PointFilter<D, O>: RuntimeFilter + 'static,
    DelayEkf<D, O>: RuntimeFilter + 'static,
    ErlangChain<D, O>: RuntimeFilter + 'static,
    ParticleFilter<D, O>: RuntimeFilter + 'static,
    VectorOf<D>: Send + Sync,
    crate::model::MatrixOf<D, D>: Sync,
    DelayModel<D, O>: Sync,
    crate::model::Frame<D, O>: Sync,
{
    let substeps = point_substeps(model, prior, grid, &spec)?;
    check_memory(model, grid, &spec, substeps)?;
    let n = model.n;
    let model = model.to_model_in(d, o, grid.t0())?;
    let prior = prior.resolved(n).to_dim(d)?;
    let (particles, stages) = (spec.particles(), spec.stages());
    let EstimatorSpec {
        estimator,
        seed,
        horizon,
        ..
    } = spec;
    Ok(match (estimator.variant(), estimator) {
        (Some(v), _) => match substeps {
            Some(substeps) => {
                Box::new(PointFilter::new(model, &prior, grid, v, substeps, horizon)?)
            }
            None => Box::new(Filter::with_horizon(model, &prior, grid, v, horizon)?),
        },
        (None, Estimator::Ekf) => {
            let burn = if prior.start() == Start::Diffuse {
                n
            } else {
                0
            };
            Box::new(DelayEkf::with_horizon(model, &prior, grid, horizon)?.with_loglik_burn(burn))
        }
        (None, Estimator::ErlangChain) => Box::new(ErlangChain::with_horizon(
            model, &prior, grid, stages, horizon,
        )?),
        (None, _) => Box::new(ParticleFilter::with_horizon(
            model, &prior, grid, particles, seed, horizon,
        )?),
    })
}

/// A boxed estimator for the extended model's `N` and `M` (fixed sizes where they pay).
/// A Theorem 1 filter is refused where its first explicit step must overshoot
/// (`dt · λmax(P0 S) <= 1`, model.md §4).
pub fn runtime_estimator(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    grid: Grid,
    spec: EstimatorSpec,
) -> Result<Box<dyn RuntimeFilter>> {
    prior.initial_law()?;
    if !matches!(prior.start(), Start::Constant | Start::Independent)
        && spec.estimator != Estimator::Ekf
    {
        return Err(Error::Invalid {
            what: "filter.start".into(),
            message: format!(
                "the start `{}` is taken by the ekf only (the {} estimator takes the constant or the independent start, model.md §2): choose --estimator ekf or start = \"constant\"",
                prior.start(),
                spec.estimator
            ),
        });
    }
    if let Some(variant) = spec.estimator.variant() {
        super::theorem1::refuse_current_bilinear(!model.a2_now.is_empty(), variant)?;
    }
    if spec.estimator.variant().is_some() && model.samples == Sampling::Derivative {
        check_first_step(model, prior, grid.dt())?;
    }
    with_dims!(
        model.dim(),
        model.obs_dim(),
        make_estimator(model, prior, grid, spec)
    )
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
