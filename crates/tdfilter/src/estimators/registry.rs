//! The estimator registry: every estimator by one name ([`Estimator`]), each described once
//! in its own file by a [`Descriptor`] (its options, memory and work estimated before
//! anything is allocated, how its likelihood stands to the exact one, what it supports, its
//! factory), with its options ([`EstimatorSpec`], [`EstimatorOptions`]) and the factory
//! every caller uses ([`runtime_estimator`]).
//!
//! Here too: the trait every estimator is run through ([`RuntimeFilter`]) and the options
//! estimators take ([`EstimatorOption`]). Adding an estimator is its own file (the filter,
//! its [`RuntimeFilter`] impl and its [`Descriptor`]) with its `mod` line, and one entry of
//! the table below (and a line of [`EstimatorOption`]'s table for an option of its own);
//! the command line, Python, the studies and the page take it from the tables.

use super::Theorem1Variant;
use crate::error::{Error, Num, Result};
use crate::model::{Alloc, DelayModel, ExtendedModel, Grid, Prior, Start};
use crate::names::named;
use nalgebra::{DefaultAllocator, Dim, Dyn};

/// What an estimator is and how it is built, said once in the estimator's own file: the
/// registry ([`runtime_estimator`], [`EstimatorSpec::memory_bytes`]), fit, Python, the wasm
/// module and the page ask it instead of matching on the [`Estimator`].
pub trait Descriptor: Sync {
    /// The options it takes ([`EstimatorOption`], each with its range).
    fn options(&self) -> &'static [EstimatorOption] {
        &[]
    }
    /// The variant of the Theorem 1 filter it runs, if it is one.
    fn theorem1(&self) -> Option<Theorem1Variant> {
        None
    }
    /// How its likelihood stands to the exact one of a linear model (model.md §8, §9).
    fn likelihood(&self) -> Likelihood;
    /// Whether a run of it uses worker threads (rayon, feature `parallel`).
    fn uses_threads(&self) -> bool {
        false
    }
    /// Why its likelihood is not the exact one on a model whose exact filter is the `ekf`
    /// (fit's warning, docs/identification.md "Which estimator"); `None` where it is.
    fn approximation(&self, _: &EstimatorSpec) -> Option<String> {
        None
    }
    /// What it supports.
    fn supports(&self) -> Supports;
    /// The bytes it needs for `sizes`, before anything is allocated (saturating).
    fn memory_bytes(&self, spec: &EstimatorSpec, sizes: Sizes) -> u128;
    /// The work of one step in its own unit ([`EstimatorSpec::work_per_step`]).
    fn work_per_step(&self, spec: &EstimatorSpec, sizes: Sizes) -> f64;
    /// Its sub-steps per sample on `model`'s samples (the point form of a Theorem 1
    /// filter, model.md §4), `None` where it steps once per sample.
    fn substeps(&self, _: &ExtendedModel, _: &Prior<Dyn>, _: Grid) -> Result<Option<usize>> {
        Ok(None)
    }
    /// Refuse a model or a prior it does not take, before the memory check.
    fn check(&self, _: &ExtendedModel, _: &Prior<Dyn>, _: Grid) -> Result<()> {
        Ok(())
    }
    /// Build it (the memory already checked).
    fn build(&self, build: &Build<'_>) -> Result<Box<dyn RuntimeFilter>>;
}

/// How an estimator's likelihood stands to the exact one (model.md §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Likelihood {
    /// Exact for a linear model (nothing unknown in the state): the `ekf`.
    Exact,
    /// An approximation of it (the Theorem 1 filters, the chain).
    Approximate,
    /// A Monte Carlo estimate: noisy, so its curvature is not an information (the `pf`).
    MonteCarlo,
}

/// What an estimator supports beyond the paper's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Supports {
    /// Starts other than the constant and the independent one (model.md §2).
    pub every_start: bool,
    /// A name without a value in `a`: a term `θ x(t)` (model.md §3).
    pub names_in_a: bool,
    /// The models it steps exactly between point samples (model.md §4, "Exact between
    /// samples"): it then steps once a sample, not on the integration grid.
    pub exact_transition: ExactBetweenSamples,
    /// Several state delays (`[[model.delayed]]`, model.md §3 "Several delays").
    pub several_delays: bool,
}

/// The models an estimator steps exactly between point samples (model.md §4, "Exact
/// between samples"): the matrix exponential, the held input's integral and Van Loan's
/// noise integral of the linear system it filters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExactBetweenSamples {
    /// None: it steps on the integration grid.
    Never,
    /// A linear model without a delayed state term
    /// ([`ExtendedModel::exact_between_samples`]): the `ekf`, whose delayed term is a lag
    /// of its own grid.
    WithoutDelayedTerm,
    /// Every linear model ([`ExtendedModel::linear_between_samples`]): the chain, whose
    /// stages are an ordinary linear system.
    Linear,
}

impl ExactBetweenSamples {
    /// Whether it applies to `model`.
    pub fn applies(self, model: &ExtendedModel) -> bool {
        match self {
            Self::Never => false,
            Self::WithoutDelayedTerm => model.exact_between_samples(),
            Self::Linear => model.linear_between_samples(),
        }
    }
}

/// The sizes an estimator's memory and work depend on: the state `n = N`, the samples `m =
/// M`, the delay `d` in steps (of the estimator's own step), and the `r` components of the
/// state read delayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// `N`.
    pub n: usize,
    /// `M`.
    pub m: usize,
    /// The delay in steps.
    pub d: usize,
    /// The delayed components.
    pub r: usize,
}

/// What a [`Descriptor::build`] builds from: the validated model, the prior, the grid, the
/// spec and the sub-steps per sample.
#[derive(Debug, Clone, Copy)]
pub struct Build<'a> {
    /// The extended model.
    pub model: &'a ExtendedModel,
    /// The prior.
    pub prior: &'a Prior<Dyn>,
    /// The grid.
    pub grid: Grid,
    /// The estimator with its options.
    pub spec: EstimatorSpec,
    /// [`Descriptor::substeps`].
    pub substeps: Option<usize>,
    /// Whether it steps exactly between samples ([`Supports::exact_transition`] applies to
    /// the model).
    pub exact: bool,
}

impl Build<'_> {
    /// The model and the prior in nalgebra's dimensions `d`, `o` (fixed or `Dyn`).
    pub fn in_dims<D: Dim, O: Dim>(&self, d: D, o: O) -> Result<(DelayModel<D, O>, Prior<D>)>
    where
        DefaultAllocator: Alloc<D, O>,
    {
        let model = self.model.to_model_in(d, o, self.grid.t0())?;
        let prior = self.prior.resolved(self.model.n).to_dim(d)?;
        Ok((model, prior))
    }
}

/// The table of estimators: each line its variant, its name, its help and its
/// [`Descriptor`] (in the estimator's file).
macro_rules! estimators {
    ($(#[$meta:meta])* $vis:vis enum $ty:ident {
        $($(#[$attr:meta])* $variant:ident => $name:literal, $help:literal, $descriptor:expr;)*
    }) => {
        $(#[$meta])*
        $vis enum $ty {
            $($(#[$attr])* $variant,)*
        }

        named!($ty, "estimator" { $($variant => $name, $help;)* });

        impl $ty {
            /// What it is and how it is built, from its own file.
            pub fn descriptor(self) -> &'static dyn Descriptor {
                match self {
                    $($ty::$variant => $descriptor,)*
                }
            }
        }
    };
}

estimators! {
    /// An estimator: a variant of the Theorem 1 filter, the delay-augmented EKF, the
    /// particle filter or the Erlang chain. Its name table (`"paper"`, `"gaussian-closure"`,
    /// …) is the one used by scenario files, the command line, the browser demo and output.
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
        Paper => "paper", "the paper's Theorem 1 filter, eqs (20)-(22) (model.md §2)", &super::variants::PAPER;
        /// The Gaussian moment closure (model.md §6; not the paper's equations).
        GaussianClosure => "gaussian-closure", "Gaussian moment closure of the same system (model.md §6; not the paper's)", &super::variants::GAUSSIAN_CLOSURE;
        /// Hypothesis about the paper's figures: `P(t,t-h)` held at its initial value (model.md §7).
        PaperHeldPtd => "paper-held-ptd", "hypothesis: the paper's filter with P(t,t-h) held at its initial value (model.md §7)", &super::variants::PAPER_HELD_PTD;
        /// The delay-augmented Kalman filter; exact when no parameter is unknown (model.md §8).
        Ekf => "ekf", "delay-augmented Kalman filter, exact without unknowns; memory (N + r d)²/2 doubles, r the delayed components (model.md §8)", &super::ekf::DESCRIPTOR;
        /// The bootstrap particle filter (model.md §8).
        Pf => "pf", "bootstrap particle filter with per-particle delay history (model.md §8)", &super::pf::DESCRIPTOR;
        /// The linear chain trick: the delay as `k` first-order stages, an extended Kalman
        /// filter on the augmented state (model.md §8; an approximation of the delay).
        ErlangChain => "erlang-chain", "the linear chain trick: the delay as --stages first-order stages, an EKF without delay (model.md §8; approximate)", &super::chain::DESCRIPTOR;
    }
}

impl Estimator {
    /// The variant of the Theorem 1 filter this estimator runs, if it is one.
    pub fn variant(self) -> Option<Theorem1Variant> {
        self.descriptor().theorem1()
    }

    /// Whether it carries the cross-covariance `P(t,t-h)` (the Theorem 1 filters do).
    pub fn has_cross_covariance(self) -> bool {
        self.variant().is_some()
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
    /// The estimators that take it ([`Descriptor::options`]).
    pub fn estimators(self) -> impl Iterator<Item = Estimator> {
        Estimator::ALL
            .iter()
            .copied()
            .filter(move |e| e.descriptor().options().contains(&self))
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
            if !option.estimators().any(|e| estimators.contains(&e)) {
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
        self.estimator
            .descriptor()
            .memory_bytes(self, Sizes { n, m, d, r })
    }

    /// The work of one step, in the estimator's own unit, for the same sizes as
    /// [`EstimatorSpec::memory_bytes`]: multiply-adds of the covariance update for the
    /// Kalman filters (`(N + r d)²/2` for the EKF's augmented state, `(N + r k)²/2` for
    /// the chain's), particles for the particle filter, `N²` for a Theorem 1 filter.
    /// What a caller with a budget (the page) checks before running.
    pub fn work_per_step(&self, n: usize, d: usize, r: usize) -> f64 {
        self.estimator
            .descriptor()
            .work_per_step(self, Sizes { n, m: 0, d, r })
    }

    /// A run's histories: at most `horizon` steps of each (all of them without a horizon).
    pub(crate) fn history(&self, steps: u128) -> u128 {
        steps.min(self.horizon.map_or(u128::MAX, |h| h as u128))
    }
}

/// The particle filter's seed for a record simulated with `run_seed`: a fixed mix, so
/// that the filter's random numbers never repeat the simulation's.
pub const fn pf_seed(run_seed: u64) -> u64 {
    run_seed ^ 0x5EED
}

/// Refuse, before allocating, an estimator that needs more than `spec.max_memory` (a
/// point-sample form's history holds `substeps` entries per sample).
fn check_memory(
    model: &ExtendedModel,
    grid: Grid,
    spec: &EstimatorSpec,
    substeps: Option<usize>,
) -> Result<()> {
    let (n, m) = (model.dim(), model.obs_dim());
    // the longest state delay sets the history (model.md §3, "Several delays")
    let delay = model.state_delays().into_iter().fold(0.0, f64::max);
    // an estimator whose lags are grid steps refuses a delay between them itself; the
    // chain's stages take any delay (their rate is k / h): its memory does not depend on d
    let d = match grid.delay_steps(delay) {
        Err(Error::DelayNotWholeSteps { ratio, .. }) => ratio.ceil() as usize,
        d => d?,
    };
    let spec = match (substeps, spec.horizon) {
        (Some(s), Some(h)) => spec.horizon(h.saturating_mul(s)),
        _ => *spec,
    };
    let history = d.saturating_mul(substeps.unwrap_or(1));
    // the point form keeps the input's history on its sub-step grid
    let input_grid = grid.integration(substeps.unwrap_or(1))?;
    let input = input_history_bytes(model, input_grid, spec.horizon)?;
    let bytes = spec
        .memory_bytes(n, m, history, model.delayed_components())
        .saturating_add(input);
    if bytes > spec.max_memory as u128 && input > bytes / 2 {
        return Err(Error::MemoryLimit {
            what: format!(
                "the {} estimator's history of the known input (its dead time of {} at dt = {})",
                spec.estimator.name(),
                Num(model.delays.input),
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
    let (steps, _) = crate::model::dead_time_steps(model.delays.input, grid.dt())?;
    let slots = crate::model::input_history_slots(steps, horizon) as u128;
    Ok(slots.saturating_mul(input.inputs as u128 * 8))
}

/// A boxed estimator for the extended model's `N` and `M` (fixed sizes where they pay),
/// built by its [`Descriptor`] once it has refused what it does not take and the memory is
/// checked.
pub fn runtime_estimator(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    grid: Grid,
    spec: EstimatorSpec,
) -> Result<Box<dyn RuntimeFilter>> {
    prior.initial_law()?;
    let descriptor = spec.estimator.descriptor();
    if !matches!(prior.start(), Start::Constant | Start::Independent)
        && !descriptor.supports().every_start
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
    if !model.extra_delays.is_empty() && !descriptor.supports().several_delays {
        return Err(Error::Invalid {
            what: "model.delayed".into(),
            message: format!(
                "the {} estimator takes one state delay (model.md §3, \"Several delays\"): the model has {}; choose --estimator ekf (exact), pf or erlang-chain",
                spec.estimator,
                model.extra_delays.len() + 1
            ),
        });
    }
    let exact = descriptor.supports().exact_transition.applies(model);
    if model.substeps > 1 && descriptor.theorem1().is_none() && !exact {
        // the integration grid under the record's (model.md §4): built on the fine grid,
        // stepped n times a sample
        let n = model.substeps;
        let spec = match spec.horizon {
            Some(h) => spec.horizon(h.saturating_add(1).saturating_mul(n)),
            None => spec,
        };
        let inner = runtime_estimator(
            &model.on_integration_grid(),
            prior,
            grid.integration(n)?,
            spec,
        )?;
        return Ok(Box::new(super::integration::OnIntegrationGrid::new(
            inner, grid, n,
        )));
    }
    descriptor.check(model, prior, grid)?;
    let substeps = descriptor.substeps(model, prior, grid)?;
    check_memory(model, grid, &spec, substeps)?;
    descriptor.build(&Build {
        model,
        prior,
        grid,
        spec,
        substeps,
        exact,
    })
}
