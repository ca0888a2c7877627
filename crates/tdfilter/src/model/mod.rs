//! The model layer: what is estimated, before any estimator (model.md §1–§5).
//!
//! * the user's linear delay system and the Theorem 2 construction
//!   ([`LinearDelaySystem`] → [`extend`] → [`ExtendedModel`], model.md §3);
//! * the bilinear system of Theorem 1 in nalgebra types ([`DelayModel`], its
//!   [`Coefficients`] — [`ConstantCoefficients`] the default — and the sparse [`Bilinear`]
//!   term, model.md §1);
//! * the time [`Grid`] and the delay in steps (model.md §4), the integration grid under a
//!   record's ([`integration_steps`], model.md §4), the [`Prior`] (model.md §2);
//! * a known input with its dead time ([`KnownInput`], model.md §12);
//! * the ground truth, Euler–Maruyama on the grid ([`Simulator`], [`Truth`], model.md §4).

mod coefficients;
mod delays;
mod exact;
mod extended;
mod grid;
mod input;
mod integration;
mod missing;
mod prior;
mod simulate;
mod system;

pub use coefficients::*;
pub use delays::{DelaySteps, Delays, ExtraDelay};
pub use exact::ExactTransition;
pub use extended::*;
pub use grid::*;
pub use input::{InputKind, InputSignal, KnownInput, dead_time_steps, input_history_slots};
pub use integration::{
    INTEGRATION_ACCURACY, MAX_INTEGRATION_STEPS, integration_steps, rate_bound, steps_for_accuracy,
};
pub use missing::is_complete;
pub(crate) use missing::{decoupled, filled, observed_inverse};
pub use prior::*;
pub use simulate::*;
pub use system::*;
