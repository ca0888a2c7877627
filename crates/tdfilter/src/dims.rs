//! Runtime dimensions: the one place where a scenario's `N` and `M` become const generics.
//!
//! [`dispatch`] calls a [`DimVisitor`] with `N` and `M` as const parameters for every
//! `1 <= M <= N <= MAX_DIM`; [`runtime_estimator`] and [`runtime_simulator`] use it to
//! box the fixed-size [`Filter`] and [`Simulator`] behind object-safe traits working
//! on slices. The equations exist once, in their fixed-size form; the runtime path
//! adds one virtual call and a copy of `y` per step (measured in `benches/`).

use crate::error::{Error, Result};
use crate::estimator::{Estimator, EstimatorSpec};
use crate::extend::ExtendedModel;
use crate::filter::{Filter, Prior};
use crate::model::{Matrix, Vector};
use crate::reference::{DelayEkf, ParticleFilter};
use crate::simulate::{Simulator, Truth};
use nalgebra::DMatrix;

/// The largest `N` (and `M`) the runtime-dimension path covers.
pub const MAX_DIM: usize = 12;

/// Something to do with `N` and `M` known at compile time.
pub trait DimVisitor {
    /// What it produces.
    type Output;
    /// Do it for these sizes.
    fn visit<const N: usize, const M: usize>(self) -> Self::Output;
}

macro_rules! dispatch_arms {
    ($n:expr, $m:expr, $v:expr; $( $N:literal => [$($M:literal),*] )*) => {
        match ($n, $m) {
            $( $( ($N, $M) => Ok($v.visit::<$N, $M>()), )* )*
            (n, m) => Err(Error::UnsupportedDimension { n, m, max: MAX_DIM }),
        }
    };
}

/// Call `visitor` with `N = n`, `M = m`; an error unless `1 <= m <= n <= MAX_DIM`.
pub fn dispatch<V: DimVisitor>(n: usize, m: usize, visitor: V) -> Result<V::Output> {
    dispatch_arms!(n, m, visitor;
        1 => [1]
        2 => [1, 2]
        3 => [1, 2, 3]
        4 => [1, 2, 3, 4]
        5 => [1, 2, 3, 4, 5]
        6 => [1, 2, 3, 4, 5, 6]
        7 => [1, 2, 3, 4, 5, 6, 7]
        8 => [1, 2, 3, 4, 5, 6, 7, 8]
        9 => [1, 2, 3, 4, 5, 6, 7, 8, 9]
        10 => [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
        11 => [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
        12 => [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]
    )
}

/// A filter of any supported size, on slices (column-major matrices).
pub trait RuntimeFilter: Send {
    /// `N`.
    fn dim(&self) -> usize;
    /// `M`.
    fn obs_dim(&self) -> usize;
    /// Consume `y_k` (length `M`) and advance to `k+1`.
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
}

impl<const N: usize, const M: usize> RuntimeFilter for Filter<N, M> {
    fn dim(&self) -> usize {
        N
    }
    fn obs_dim(&self) -> usize {
        M
    }
    #[inline]
    fn step(&mut self, y: &[f64]) -> Result<()> {
        if y.len() != M {
            return Err(Error::ObservationLength {
                step: self.state().k,
                expected: M,
                found: y.len(),
            });
        }
        Filter::step(self, &Vector::<M>::from_column_slice(y)).map(|_| ())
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
            .p(self.stepper().grid().d)
            .map(|p| p.as_slice())
    }
    fn memory_bytes(&self) -> usize {
        Filter::memory_bytes(self)
    }
}

macro_rules! reference_runtime_filter {
    ($ty:ident) => {
        impl<const N: usize, const M: usize> RuntimeFilter for $ty<N, M> {
            fn dim(&self) -> usize {
                N
            }
            fn obs_dim(&self) -> usize {
                M
            }
            fn step(&mut self, y: &[f64]) -> Result<()> {
                if y.len() != M {
                    return Err(Error::ObservationLength {
                        step: self.k(),
                        expected: M,
                        found: y.len(),
                    });
                }
                $ty::step(self, &Vector::<M>::from_column_slice(y))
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
        }
    };
}
reference_runtime_filter!(DelayEkf);
reference_runtime_filter!(ParticleFilter);

struct MakeEstimator<'a> {
    model: &'a ExtendedModel,
    prior: &'a DynPrior,
    t0: f64,
    dt: f64,
    spec: EstimatorSpec,
}

impl DimVisitor for MakeEstimator<'_> {
    type Output = Result<Box<dyn RuntimeFilter>>;
    fn visit<const N: usize, const M: usize>(self) -> Self::Output {
        let model = self.model.to_model::<N, M>(self.t0)?;
        let prior = self.prior.to_fixed::<N>()?;
        let (t0, dt) = (self.t0, self.dt);
        let EstimatorSpec {
            estimator,
            particles,
            seed,
        } = self.spec;
        Ok(match (estimator.variant(), estimator) {
            (Some(v), _) => Box::new(Filter::with_variant(model, &prior, t0, dt, v)?),
            (None, Estimator::Ekf) => Box::new(DelayEkf::new(model, &prior, t0, dt)?),
            (None, _) => Box::new(ParticleFilter::new(model, &prior, t0, dt, particles, seed)?),
        })
    }
}

/// A boxed estimator for the extended model's `N` and `M`.
pub fn runtime_estimator(
    model: &ExtendedModel,
    prior: &DynPrior,
    t0: f64,
    dt: f64,
    spec: EstimatorSpec,
) -> Result<Box<dyn RuntimeFilter>> {
    dispatch(
        model.dim(),
        model.obs_dim(),
        MakeEstimator {
            model,
            prior,
            t0,
            dt,
            spec,
        },
    )?
}

/// A simulator of any supported size, on slices.
pub trait RuntimeSimulator: Send {
    /// Write `z_k` and `y_k` into the buffers (lengths `N`, `M`), advance, return `(k, t_k)`.
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)>;
}

impl<const N: usize, const M: usize> RuntimeSimulator for Simulator<N, M> {
    #[inline]
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)> {
        if z.len() != N || y.len() != M {
            return Err(Error::ObservationLength {
                step: self.k(),
                expected: M,
                found: y.len(),
            });
        }
        let s = Simulator::step(self)?;
        z.copy_from_slice(s.z.as_slice());
        y.copy_from_slice(s.y.as_slice());
        Ok((s.k, s.t))
    }
}

/// The prior in runtime dimensions (validated when the filter is built).
#[derive(Debug, Clone, PartialEq)]
pub struct DynPrior {
    /// `m(t0)`.
    pub m0: Vec<f64>,
    /// Prior mean of the initial function on `[t0-h, t0)`.
    pub m_hist: Vec<f64>,
    /// `P(t0)`.
    pub p0: DMatrix<f64>,
    /// `P(s, s-h)` on `[t0, t0+h]`.
    pub rtd: DMatrix<f64>,
}

impl DynPrior {
    /// The fixed-size prior; errors name the field whose length or shape is wrong.
    pub fn to_fixed<const N: usize>(&self) -> Result<Prior<N>> {
        let vector = |what: &str, v: &[f64]| {
            if v.len() == N {
                Ok(Vector::<N>::from_column_slice(v))
            } else {
                Err(Error::Length {
                    what: what.into(),
                    expected: N,
                    found: v.len(),
                })
            }
        };
        let matrix = |what: &str, m: &DMatrix<f64>| {
            crate::validate::shape(what, m, N, N)?;
            Ok(Matrix::<N, N>::from_column_slice(m.as_slice()))
        };
        Prior::new(
            vector("filter.m0", &self.m0)?,
            vector("filter.history", &self.m_hist)?,
            matrix("filter.p0", &self.p0)?,
            matrix("filter.cross_covariance0", &self.rtd)?,
        )
    }
}

/// The truth in runtime dimensions (over `z = [x, θ]`).
#[derive(Debug, Clone, PartialEq)]
pub struct DynTruth {
    /// `z(t0)`.
    pub z0: Vec<f64>,
    /// The initial function on `[t0-h, t0)`.
    pub z_hist: Vec<f64>,
    /// Row scale of the state noise.
    pub noise_rows: Vec<f64>,
}

impl DynTruth {
    /// The fixed-size truth.
    pub fn to_fixed<const N: usize>(&self) -> Result<Truth<N>> {
        let vector = |what: &str, v: &[f64]| {
            if v.len() == N {
                Ok(Vector::<N>::from_column_slice(v))
            } else {
                Err(Error::Length {
                    what: what.into(),
                    expected: N,
                    found: v.len(),
                })
            }
        };
        Ok(Truth {
            z0: vector("truth.x0 and parameters", &self.z0)?,
            z_hist: vector("truth.history", &self.z_hist)?,
            noise_rows: vector("truth noise rows", &self.noise_rows)?,
        })
    }
}

struct MakeSimulator<'a> {
    model: &'a ExtendedModel,
    truth: &'a DynTruth,
    t0: f64,
    dt: f64,
    seed: u64,
}

impl DimVisitor for MakeSimulator<'_> {
    type Output = Result<Box<dyn RuntimeSimulator>>;
    fn visit<const N: usize, const M: usize>(self) -> Self::Output {
        let model = self.model.to_model::<N, M>(self.t0)?;
        let truth = self.truth.to_fixed::<N>()?;
        Ok(Box::new(Simulator::new(
            model, &truth, self.t0, self.dt, self.seed,
        )?))
    }
}

/// A boxed fixed-size simulator for the extended model's `N` and `M`.
pub fn runtime_simulator(
    model: &ExtendedModel,
    truth: &DynTruth,
    t0: f64,
    dt: f64,
    seed: u64,
) -> Result<Box<dyn RuntimeSimulator>> {
    dispatch(
        model.dim(),
        model.obs_dim(),
        MakeSimulator {
            model,
            truth,
            t0,
            dt,
            seed,
        },
    )?
}
