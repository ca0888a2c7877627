//! Runtime dimensions: where a model's `N` and `M` become nalgebra dimensions.
//!
//! The filter, the simulator and the references are written once, generic over
//! nalgebra's [`Dim`]: `Const<N>` puts every matrix on the stack with loops of constant
//! length, `Dyn` serves any size. [`runtime_estimator`] and [`runtime_simulator`] pick
//! `Const` for the small sizes where it measurably pays (`N <= MAX_FIXED`, any
//! `M <= N`; docs/benchmarks.md) and `Dyn` for everything else, and box the result
//! behind object-safe traits working on slices. The WebAssembly build (the browser
//! demo) compiles fewer fixed sizes, those of the page's presets ([`FIXED_ON_WASM`]):
//! each fixed size instantiates every estimator again, and at 21 of them the module was
//! 5.4 MB (docs/benchmarks.md, "The module's size"); the others run on `Dyn`, with the
//! same results (the kernels are bit-identical across dimensions, `small.rs`).

use crate::error::{Error, Result};
use crate::estimators::{Filter, RuntimeFilter};
use crate::model::{Alloc, ExtendedModel, Grid, Prior, Simulator, Truth};
use nalgebra::{DefaultAllocator, Dim, Dyn};

/// The largest `N` compiled with fixed sizes; larger systems (and `M > N`) use `Dyn`.
pub const MAX_FIXED: usize = 6;

/// The `(N, M)` compiled with fixed sizes in the WebAssembly build: the page's presets
/// (the paper's two states and θ, one observation; the dead-time example's one state),
/// and two states observed once. Everything else runs on `Dyn` there.
pub const FIXED_ON_WASM: [(usize, usize); 3] = [(1, 1), (2, 1), (3, 1)];

/// Call `$f(d, o, args..)` with `d`, `o` the nalgebra dimensions for `(n, m)`
/// (the WebAssembly build's: [`FIXED_ON_WASM`]).
#[cfg(target_arch = "wasm32")]
macro_rules! with_dims {
    ($n:expr, $m:expr, $f:ident ( $($arg:expr),* $(,)? )) => {
        match ($n, $m) {
            (1, 1) => $f(::nalgebra::Const::<1>, ::nalgebra::Const::<1>, $($arg),*),
            (2, 1) => $f(::nalgebra::Const::<2>, ::nalgebra::Const::<1>, $($arg),*),
            (3, 1) => $f(::nalgebra::Const::<3>, ::nalgebra::Const::<1>, $($arg),*),
            (n, m) => $f(::nalgebra::Dyn(n), ::nalgebra::Dyn(m), $($arg),*),
        }
    };
}

/// Call `$f(d, o, args..)` with `d`, `o` the nalgebra dimensions for `(n, m)`.
#[cfg(not(target_arch = "wasm32"))]
macro_rules! with_dims {
    ($n:expr, $m:expr, $f:ident ( $($arg:expr),* $(,)? )) => {
        match ($n, $m) {
            (1, 1) => $f(::nalgebra::Const::<1>, ::nalgebra::Const::<1>, $($arg),*),
            (2, 1) => $f(::nalgebra::Const::<2>, ::nalgebra::Const::<1>, $($arg),*),
            (2, 2) => $f(::nalgebra::Const::<2>, ::nalgebra::Const::<2>, $($arg),*),
            (3, 1) => $f(::nalgebra::Const::<3>, ::nalgebra::Const::<1>, $($arg),*),
            (3, 2) => $f(::nalgebra::Const::<3>, ::nalgebra::Const::<2>, $($arg),*),
            (3, 3) => $f(::nalgebra::Const::<3>, ::nalgebra::Const::<3>, $($arg),*),
            (4, 1) => $f(::nalgebra::Const::<4>, ::nalgebra::Const::<1>, $($arg),*),
            (4, 2) => $f(::nalgebra::Const::<4>, ::nalgebra::Const::<2>, $($arg),*),
            (4, 3) => $f(::nalgebra::Const::<4>, ::nalgebra::Const::<3>, $($arg),*),
            (4, 4) => $f(::nalgebra::Const::<4>, ::nalgebra::Const::<4>, $($arg),*),
            (5, 1) => $f(::nalgebra::Const::<5>, ::nalgebra::Const::<1>, $($arg),*),
            (5, 2) => $f(::nalgebra::Const::<5>, ::nalgebra::Const::<2>, $($arg),*),
            (5, 3) => $f(::nalgebra::Const::<5>, ::nalgebra::Const::<3>, $($arg),*),
            (5, 4) => $f(::nalgebra::Const::<5>, ::nalgebra::Const::<4>, $($arg),*),
            (5, 5) => $f(::nalgebra::Const::<5>, ::nalgebra::Const::<5>, $($arg),*),
            (6, 1) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<1>, $($arg),*),
            (6, 2) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<2>, $($arg),*),
            (6, 3) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<3>, $($arg),*),
            (6, 4) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<4>, $($arg),*),
            (6, 5) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<5>, $($arg),*),
            (6, 6) => $f(::nalgebra::Const::<6>, ::nalgebra::Const::<6>, $($arg),*),
            (n, m) => $f(::nalgebra::Dyn(n), ::nalgebra::Dyn(m), $($arg),*),
        }
    };
}

pub(crate) use with_dims;

/// A [`Descriptor::build`](super::Descriptor::build): `$make`, an expression of the model
/// and the prior in nalgebra's dimensions (`$model`, `$prior`) and of the build context
/// (`$b`), boxed, for the extended model's `N` and `M` ([`with_dims`]); `$ty<D, O>` is the
/// estimator built and the `$bound`s types that must be `Send + Sync` for it to be one.
macro_rules! build_in_dims {
    ($build:expr, $ty:ident, |$model:ident, $prior:ident, $b:ident| $make:expr $(, $bound:ty)* $(,)?) => {{
        fn build<D: ::nalgebra::Dim, O: ::nalgebra::Dim>(
            d: D,
            o: O,
            $b: &$crate::estimators::Build<'_>,
        ) -> $crate::error::Result<Box<dyn $crate::estimators::RuntimeFilter>>
        where
            ::nalgebra::DefaultAllocator: $crate::model::Alloc<D, O>,
            $ty<D, O>: $crate::estimators::RuntimeFilter + 'static,
            $($bound: Send + Sync,)*
        {
            let ($model, $prior) = $b.in_dims(d, o)?;
            Ok(Box::new($make))
        }
        let b: &$crate::estimators::Build<'_> = $build;
        $crate::estimators::runtime::with_dims!(b.model.dim(), b.model.obs_dim(), build(b))
    }};
}

pub(crate) use build_in_dims;

/// Whether `(n, m)` runs on fixed sizes (`Const`) rather than `Dyn`.
pub fn is_fixed(n: usize, m: usize) -> bool {
    if cfg!(target_arch = "wasm32") {
        FIXED_ON_WASM.contains(&(n, m))
    } else {
        (1..=MAX_FIXED).contains(&n) && (1..=n).contains(&m)
    }
}

/// [`Error::Diverged`] at step `k` (time `t`) unless the log-likelihood after it is finite.
#[inline]
pub(crate) fn finite_loglik(loglik: f64, k: usize, t: f64) -> Result<()> {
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

pub(crate) fn check_len(step: usize, expected: usize, y: &[f64]) -> Result<()> {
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
    fn restart(&mut self, prior: &Prior<Dyn>) -> Result<()> {
        let prior = prior.to_dim(self.state().m.shape_generic().0)?;
        Filter::restart(self, &prior)
    }
    fn restart_with_delay(&mut self, prior: &Prior<Dyn>, d: usize) -> Result<()> {
        let prior = prior.to_dim(self.state().m.shape_generic().0)?;
        Filter::restart_with_delay(self, &prior, d)
    }
    fn set_input(&mut self, u: &[f64]) -> Result<()> {
        Filter::set_input(self, u)
    }
}

/// What the estimators of model.md §8 share, written once: the accessors of a filter
/// with the fields `model`, `grid`, `k` and `loglik` and its estimate in the fields named
/// `mean` and `cov` (`grid()`, `k()`, `model_dims()`, `mean()`, `cov()`, `loglik()`), and
/// its [`RuntimeFilter`] over them, its `step` on a vector and its `memory_bytes`.
/// Invoked in the estimator's own file; the `$bound`s are types that must also be
/// `Send + Sync`.
macro_rules! reference_estimator {
    ($ty:ident { mean: $mean:ident, cov: $cov:ident } $(, $bound:ty)*) => {
        impl<D: ::nalgebra::Dim, O: ::nalgebra::Dim> $ty<D, O>
        where
            ::nalgebra::DefaultAllocator: $crate::model::Alloc<D, O>,
        {
            /// The time grid.
            pub fn grid(&self) -> &$crate::model::Grid {
                &self.grid
            }

            /// The current step `k`.
            pub fn k(&self) -> usize {
                self.k
            }

            /// The model's dimensions `(N, M)`.
            pub fn model_dims(&self) -> (D, O) {
                self.model.dims()
            }

            /// The estimate of `z_k`.
            pub fn mean(&self) -> &$crate::model::VectorOf<D> {
                &self.$mean
            }

            /// Its covariance.
            pub fn cov(&self) -> &$crate::model::MatrixOf<D, D> {
                &self.$cov
            }

            /// The log-likelihood of the samples consumed so far against the no-signal
            /// model (model.md §9); for the particle filter a Monte Carlo estimate.
            pub fn loglik(&self) -> f64 {
                self.loglik
            }
        }

        impl<D: ::nalgebra::Dim, O: ::nalgebra::Dim> $crate::estimators::RuntimeFilter for $ty<D, O>
        where
            ::nalgebra::DefaultAllocator: $crate::model::Alloc<D, O>,
            Self: Send,
            $($bound: Send + Sync,)*
        {
            fn dim(&self) -> usize {
                self.$mean.len()
            }
            fn obs_dim(&self) -> usize {
                self.model.dims().1.value()
            }
            fn step(&mut self, y: &[f64]) -> $crate::error::Result<()> {
                let (o, k) = (self.model.dims().1, self.k);
                $crate::estimators::runtime::check_len(k, o.value(), y)?;
                $ty::step(self, &$crate::model::VectorOf::<O>::from_column_slice_generic(o, ::nalgebra::U1, y))?;
                $crate::estimators::runtime::finite_loglik(self.loglik, k, self.grid.time(k))
            }
            fn k(&self) -> usize {
                self.k
            }
            fn t(&self) -> f64 {
                self.grid.time(self.k)
            }
            fn m(&self) -> &[f64] {
                self.$mean.as_slice()
            }
            fn p(&self) -> &[f64] {
                self.$cov.as_slice()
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
                self.loglik
            }
            fn loglik_burn_rows(&self) -> usize {
                self.loglik_burn_rows()
            }
            fn set_input(&mut self, u: &[f64]) -> $crate::error::Result<()> {
                $ty::set_input(self, u)
            }
            fn boxed_clone(&self) -> Option<Box<dyn $crate::estimators::RuntimeFilter>> {
                Some(Box::new(self.clone()))
            }
        }
    };
}
pub(crate) use reference_estimator;

/// A simulator of any size, on slices.
pub trait RuntimeSimulator: Send {
    /// Write `z_k` and `y_k` into the buffers (lengths `N`, `M`), advance, return `(k, t_k)`.
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)>;
    /// Give the known input `u_k` (length `L`) of the next step (model.md §12).
    fn set_input(&mut self, u: &[f64]) -> Result<()>;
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
    fn set_input(&mut self, u: &[f64]) -> Result<()> {
        Simulator::set_input(self, u)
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
    if model.substeps > 1 {
        // the truth on the integration grid under the record's (model.md §4)
        let n = model.substeps;
        let inner = runtime_simulator(
            &model.on_integration_grid(),
            truth,
            grid.integration(n)?,
            seed,
            // the last sample's interval too: its n steps are the run's
            horizon.map(|h| h.saturating_add(1).saturating_mul(n)),
        )?;
        return Ok(Box::new(
            super::integration::SimulatorOnIntegrationGrid::new(inner, model, grid, n),
        ));
    }
    with_dims!(
        model.dim(),
        model.obs_dim(),
        make_simulator(model, truth, grid, seed, horizon)
    )
}
