//! The delays of a model (model.md §3, §4, §12): the state delay `h` of `x(t-h)` and the
//! known input's dead time `τ` of `u(t-τ)`, in the record's time unit, and the same in
//! steps of a grid; and the further state delays of a model with several
//! ([`ExtraDelay`], model.md §3 "Several delays").

use super::{Bilinear, MatrixOf, dead_time_steps, delay_steps};
use crate::error::{Error, Result};
use nalgebra::{DefaultAllocator, Dim, allocator::Allocator};

/// A further state delay of the drift (model.md §3, "Several delays"): the drift gets
/// `a1d z(t - delay) + a2 ⊗ (z(t), z(t - delay))` beside the first delayed term
/// `a1d z(t - h) + a2 ⊗ (z(t), z(t - h))` of Theorem 1. Constant coefficients.
#[derive(Debug, Clone, PartialEq)]
pub struct ExtraDelay<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// Its delay `h_i > 0`.
    pub delay: f64,
    /// Its linear term `a1d_i` (`N x N`).
    pub a1d: MatrixOf<D, D>,
    /// Its bilinear terms `a2_i` (an unknown in its `a_delay`, model.md §3).
    pub a2: Bilinear,
}

impl<D: Dim> ExtraDelay<D>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// The same term in dimension `E` (a change of storage: `Dyn` to `Const<N>`).
    pub fn to_dim<E: Dim>(&self, e: E) -> Result<ExtraDelay<E>>
    where
        DefaultAllocator: Allocator<E, E>,
    {
        if self.a1d.nrows() != e.value() {
            return Err(Error::Length {
                what: "a further delayed term (its dimension against the model's N)".into(),
                expected: e.value(),
                found: self.a1d.nrows(),
            });
        }
        Ok(ExtraDelay {
            delay: self.delay,
            a1d: MatrixOf::<E, E>::from_column_slice_generic(e, e, self.a1d.as_slice()),
            a2: self.a2.clone(),
        })
    }
}

/// A model's delays, in time units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delays {
    /// The state delay `h > 0` (`[model] delay`).
    pub state: f64,
    /// The known input's dead time `τ >= 0` (`[model] input_delay`); 0 without an input
    /// or without `bu_delay`.
    pub input: f64,
}

/// A model's delays in steps of a grid of step `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelaySteps {
    /// `d = h / dt`, a whole number of steps (model.md §4).
    pub state: usize,
    /// The dead time's whole steps `d_u` and its fraction `f ∈ [0, 1)` of a step, `τ =
    /// (d_u + f) dt` (model.md §12, "A dead time between samples").
    pub input: (usize, f64),
}

impl Delays {
    /// The state delay `h` alone (no input's dead time).
    pub const fn state(h: f64) -> Self {
        Self {
            state: h,
            input: 0.0,
        }
    }

    /// The same with the input's dead time `τ`.
    pub const fn with_input(self, tau: f64) -> Self {
        Self { input: tau, ..self }
    }

    /// In steps of `dt`: the state delay a whole number of them ([`delay_steps`]), the dead
    /// time in whole steps and a fraction ([`dead_time_steps`]).
    pub fn steps(&self, dt: f64) -> Result<DelaySteps> {
        Ok(DelaySteps {
            state: delay_steps(self.state, dt)?,
            input: dead_time_steps(self.input, dt)?,
        })
    }
}
