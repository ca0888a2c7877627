//! Runtime dimensions: where a model's `N` and `M` become nalgebra dimensions.
//!
//! The filter, the simulator and the references are written once, generic over
//! nalgebra's [`Dim`]: `Const<N>` puts every matrix on the stack with loops of constant
//! length, `Dyn` serves any size. [`runtime_estimator`] and [`runtime_simulator`] pick
//! `Const` for the small sizes where it measurably pays (`N <= MAX_FIXED`, any
//! `M <= N`; docs/benchmarks.md) and `Dyn` for everything else, and box the result
//! behind object-safe traits working on slices.

use crate::error::{Error, Num, Result};
use crate::estimators::Filter;
use crate::estimators::{DelayEkf, ErlangChain, ParticleFilter};
use crate::estimators::{Estimator, EstimatorSpec};
use crate::model::ExtendedModel;
use crate::model::{Alloc, DelayModel, VectorOf};
use crate::model::{Grid, Prior};
use crate::model::{Simulator, Truth};
use nalgebra::{Const, DefaultAllocator, Dim, Dyn, U1};

/// The largest `N` compiled with fixed sizes; larger systems (and `M > N`) use `Dyn`.
pub const MAX_FIXED: usize = 6;

/// Call `$f(d, o, args..)` with `d`, `o` the nalgebra dimensions for `(n, m)`.
macro_rules! with_dims {
    ($n:expr, $m:expr, $f:ident ( $($arg:expr),* $(,)? )) => {
        match ($n, $m) {
            (1, 1) => $f(Const::<1>, Const::<1>, $($arg),*),
            (2, 1) => $f(Const::<2>, Const::<1>, $($arg),*),
            (2, 2) => $f(Const::<2>, Const::<2>, $($arg),*),
            (3, 1) => $f(Const::<3>, Const::<1>, $($arg),*),
            (3, 2) => $f(Const::<3>, Const::<2>, $($arg),*),
            (3, 3) => $f(Const::<3>, Const::<3>, $($arg),*),
            (4, 1) => $f(Const::<4>, Const::<1>, $($arg),*),
            (4, 2) => $f(Const::<4>, Const::<2>, $($arg),*),
            (4, 3) => $f(Const::<4>, Const::<3>, $($arg),*),
            (4, 4) => $f(Const::<4>, Const::<4>, $($arg),*),
            (5, 1) => $f(Const::<5>, Const::<1>, $($arg),*),
            (5, 2) => $f(Const::<5>, Const::<2>, $($arg),*),
            (5, 3) => $f(Const::<5>, Const::<3>, $($arg),*),
            (5, 4) => $f(Const::<5>, Const::<4>, $($arg),*),
            (5, 5) => $f(Const::<5>, Const::<5>, $($arg),*),
            (6, 1) => $f(Const::<6>, Const::<1>, $($arg),*),
            (6, 2) => $f(Const::<6>, Const::<2>, $($arg),*),
            (6, 3) => $f(Const::<6>, Const::<3>, $($arg),*),
            (6, 4) => $f(Const::<6>, Const::<4>, $($arg),*),
            (6, 5) => $f(Const::<6>, Const::<5>, $($arg),*),
            (6, 6) => $f(Const::<6>, Const::<6>, $($arg),*),
            (n, m) => $f(Dyn(n), Dyn(m), $($arg),*),
        }
    };
}

/// Whether `(n, m)` runs on fixed sizes (`Const`) rather than `Dyn`.
pub fn is_fixed(n: usize, m: usize) -> bool {
    (1..=MAX_FIXED).contains(&n) && (1..=n).contains(&m)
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

/// [`Error::Diverged`] at step `k` (time `t`) unless the log-likelihood after it is finite.
#[inline]
fn finite_loglik(loglik: f64, k: usize, t: f64) -> Result<()> {
    if loglik.is_finite() {
        Ok(())
    } else {
        Err(Error::Diverged {
            step: k,
            time: t,
            quantity: "the log-likelihood",
        })
    }
}

fn check_len(step: usize, expected: usize, y: &[f64]) -> Result<()> {
    if y.len() == expected {
        Ok(())
    } else {
        Err(Error::ObservationLength {
            step,
            expected,
            found: y.len(),
        })
    }
}

impl<D: Dim, O: Dim> RuntimeFilter for Filter<D, O>
where
    DefaultAllocator: Alloc<D, O>,
    Self: Send,
{
    fn dim(&self) -> usize {
        self.state().m.len()
    }
    fn obs_dim(&self) -> usize {
        self.stepper().model().dims().1.value()
    }
    #[inline]
    fn step(&mut self, y: &[f64]) -> Result<()> {
        let (k, t) = (self.state().k, self.state().t);
        self.step_slice(y)?;
        finite_loglik(self.state().loglik, k, t)
    }
    fn k(&self) -> usize {
        self.state().k
    }
    fn t(&self) -> f64 {
        self.state().t
    }
    fn m(&self) -> &[f64] {
        self.state().m.as_slice()
    }
    fn p(&self) -> &[f64] {
        self.state().p.as_slice()
    }
    fn ptd(&self) -> Option<&[f64]> {
        Some(self.state().ptd.as_slice())
    }
    fn p_delayed(&self) -> Option<&[f64]> {
        self.history()
            .p(self.stepper().delay_steps())
            .map(|p| p.as_slice())
    }
    fn memory_bytes(&self) -> usize {
        Filter::memory_bytes(self)
    }
    fn loglik(&self) -> f64 {
        self.state().loglik
    }
    fn restart_with_delay(&mut self, prior: &Prior<Dyn>, d: usize) -> Result<()> {
        let prior = prior.to_dim(self.state().m.shape_generic().0)?;
        Filter::restart_with_delay(self, &prior, d)
    }
}

macro_rules! reference_runtime_filter {
    ($ty:ident $(, $bound:ty)*) => {
        impl<D: Dim, O: Dim> RuntimeFilter for $ty<D, O>
        where
            DefaultAllocator: Alloc<D, O>,
            Self: Send,
            $($bound: Send + Sync,)*
        {
            fn dim(&self) -> usize {
                self.mean().len()
            }
            fn obs_dim(&self) -> usize {
                self.model_dims().1.value()
            }
            fn step(&mut self, y: &[f64]) -> Result<()> {
                let (o, k) = (self.model_dims().1, $ty::k(self));
                check_len(k, o.value(), y)?;
                $ty::step(self, &VectorOf::<O>::from_column_slice_generic(o, U1, y))?;
                finite_loglik($ty::loglik(self), k, self.grid().time(k))
            }
            fn k(&self) -> usize {
                $ty::k(self)
            }
            fn t(&self) -> f64 {
                self.grid().time($ty::k(self))
            }
            fn m(&self) -> &[f64] {
                self.mean().as_slice()
            }
            fn p(&self) -> &[f64] {
                self.cov().as_slice()
            }
            fn ptd(&self) -> Option<&[f64]> {
                None
            }
            fn p_delayed(&self) -> Option<&[f64]> {
                None
            }
            fn memory_bytes(&self) -> usize {
                $ty::memory_bytes(self)
            }
            fn loglik(&self) -> f64 {
                $ty::loglik(self)
            }
        }
    };
}
reference_runtime_filter!(DelayEkf);
reference_runtime_filter!(ErlangChain);
reference_runtime_filter!(
    ParticleFilter,
    VectorOf<D>,
    crate::model::MatrixOf<D, D>,
    DelayModel<D, O>,
    crate::model::Frame<D, O>
);

/// Refuse, before allocating, an estimator that needs more than `spec.max_memory`.
fn check_memory(model: &ExtendedModel, grid: Grid, spec: &EstimatorSpec) -> Result<()> {
    let (n, m, delay) = (model.dim(), model.obs_dim(), model.delay);
    let d = grid.delay_steps(delay)?;
    let bytes = spec.memory_bytes(n, m, d, model.delayed_components());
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
    DelayEkf<D, O>: RuntimeFilter + 'static,
    ErlangChain<D, O>: RuntimeFilter + 'static,
    ParticleFilter<D, O>: RuntimeFilter + 'static,
    VectorOf<D>: Send + Sync,
    crate::model::MatrixOf<D, D>: Sync,
    DelayModel<D, O>: Sync,
    crate::model::Frame<D, O>: Sync,
{
    check_memory(model, grid, &spec)?;
    let model = model.to_model_in(d, o, grid.t0())?;
    let prior = prior.to_dim(d)?;
    let EstimatorSpec {
        estimator,
        particles,
        seed,
        horizon,
        stages,
        ..
    } = spec;
    Ok(match (estimator.variant(), estimator) {
        (Some(v), _) => Box::new(Filter::with_horizon(model, &prior, grid, v, horizon)?),
        (None, Estimator::Ekf) => Box::new(DelayEkf::new(model, &prior, grid)?),
        (None, Estimator::ErlangChain) => Box::new(ErlangChain::new(model, &prior, grid, stages)?),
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
    if spec.estimator.variant().is_some() {
        check_first_step(model, prior, grid.dt())?;
    }
    with_dims!(
        model.dim(),
        model.obs_dim(),
        make_estimator(model, prior, grid, spec)
    )
}

/// A simulator of any size, on slices.
pub trait RuntimeSimulator: Send {
    /// Write `z_k` and `y_k` into the buffers (lengths `N`, `M`), advance, return `(k, t_k)`.
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)>;
}

impl<D: Dim, O: Dim> RuntimeSimulator for Simulator<D, O>
where
    DefaultAllocator: Alloc<D, O>,
    Self: Send,
{
    #[inline]
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)> {
        let (nd, no) = self.model_dims();
        if z.len() != nd.value() {
            return Err(Error::Length {
                what: "simulated state buffer".into(),
                expected: nd.value(),
                found: z.len(),
            });
        }
        check_len(self.k(), no.value(), y)?;
        let s = Simulator::step(self)?;
        z.copy_from_slice(s.z.as_slice());
        y.copy_from_slice(s.y.as_slice());
        Ok((s.k, s.t))
    }
}

fn make_simulator<D: Dim, O: Dim>(
    d: D,
    o: O,
    model: &ExtendedModel,
    truth: &Truth<Dyn>,
    grid: Grid,
    seed: u64,
    horizon: Option<usize>,
) -> Result<Box<dyn RuntimeSimulator>>
where
    DefaultAllocator: Alloc<D, O>,
    Simulator<D, O>: RuntimeSimulator + 'static,
{
    let model = model.to_model_in(d, o, grid.t0())?;
    Ok(Box::new(Simulator::with_horizon(
        model, truth, grid, seed, horizon,
    )?))
}

/// A boxed simulator for the extended model's `N` and `M` (fixed sizes where they pay),
/// for a run of at most `horizon` steps when one is given (its history is no longer).
pub fn runtime_simulator(
    model: &ExtendedModel,
    truth: &Truth<Dyn>,
    grid: Grid,
    seed: u64,
    horizon: Option<usize>,
) -> Result<Box<dyn RuntimeSimulator>> {
    with_dims!(
        model.dim(),
        model.obs_dim(),
        make_simulator(model, truth, grid, seed, horizon)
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
    if dt * lambda > 1.0 {
        return Err(Error::Invalid {
            what: "filter.p0".into(),
            message: format!(
                "dt · λmax(P0 S) = {} > 1 (S = Aᵀ R⁻¹ A): the explicit step of the variance equation overshoots below zero at the first step; take run.dt <= {} or a smaller prior variance",
                Num(dt * lambda),
                Num(1.0 / lambda)
            ),
        });
    }
    Ok(())
}
