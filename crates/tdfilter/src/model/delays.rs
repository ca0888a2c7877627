//! The delays of a model (model.md §3, §4, §12): the state delay `h` of `x(t-h)` and the
//! known input's dead time `τ` of `u(t-τ)`, in the record's time unit, and the same in
//! steps of a grid. One of each today; the type is where several state delays and a dead
//! time per input will stand.

use super::{dead_time_steps, delay_steps};
use crate::error::Result;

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
