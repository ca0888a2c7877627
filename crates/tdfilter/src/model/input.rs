//! A known input with its own dead time (model.md §12): `u(t) ∈ R^L` enters the drift as
//! `bu u(t) + bu_delay u(t - τ)` and the observation as `du u(t)` — a known, time-varying
//! `c0(t)` and `A0(t)`, held over each step `[t_k, t_{k+1})` (zero-order hold).
//!
//! [`KnownInput`] is the one implementation every estimator and the simulator share: it
//! keeps the inputs its dead time reads and writes `c0(t_k)`, `A0(t_k)` into the step's
//! [`Frame`], so that each estimator's own equations, written for constant `c0` and `A0`,
//! take the input exactly.

use super::{Alloc, Frame, Grid, InputModel, VectorOf};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DefaultAllocator, Dim};

/// The input of a run, as one estimator (or the simulator) takes it step by step.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownInput<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    bu: DMatrix<f64>,
    bu_delay: DMatrix<f64>,
    du: DMatrix<f64>,
    /// The whole steps of the dead time, `d_u = floor(τ / dt)`.
    steps: usize,
    /// Its fraction of a step, `f = τ / dt - d_u` in `[0, 1)` (0 within 1e-9 relative of
    /// a whole number of steps).
    frac: f64,
    /// The last `slots = min(steps, horizon) + 2` inputs, `L` each, oldest overwritten
    /// first.
    past: Vec<f64>,
    slots: usize,
    /// The steps whose input may be given: the run's horizon where the dead time is longer
    /// (its history then holds only the run), else unbounded.
    last_step: usize,
    /// The step whose input is given next.
    k: usize,
    /// Whether the input of step `k` has been given since the last step.
    given: bool,
    /// `c0` and `A0` without the input.
    c0: VectorOf<D>,
    a0: VectorOf<O>,
}

impl<D: Dim, O: Dim> KnownInput<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The input of `model` on `grid` for an estimator whose coefficients (without the
    /// input) are `frame`'s, for a run of at most `horizon` steps when one is given; the
    /// dead time `τ >= 0` is any time, `τ = (d_u + f) dt` with `f` a fraction of a step
    /// (model.md §12, "A dead time between samples"). Its history holds
    /// [`input_history_slots`] inputs: a run shorter than the dead time keeps only the
    /// run's (every delayed input it reads is the zero before `t0`).
    pub fn new(
        model: &InputModel,
        frame: &Frame<D, O>,
        grid: &Grid,
        horizon: Option<usize>,
    ) -> Result<Self> {
        let (steps, frac) = dead_time_steps(model.delay, grid.dt())?;
        let slots = input_history_slots(steps, horizon);
        let len = slots
            .checked_mul(model.inputs)
            .ok_or_else(|| Error::Invalid {
                what: "model.input_delay".into(),
                message: format!("a dead time of {steps} steps is too long"),
            })?;
        let past = crate::ring::try_zeros(len, "the input's dead-time history")?;
        let last_step = match horizon {
            Some(h) if h < steps => h,
            _ => usize::MAX,
        };
        Ok(Self {
            bu: model.bu.clone(),
            bu_delay: model.bu_delay.clone(),
            du: model.du.clone(),
            steps,
            frac,
            past,
            slots,
            last_step,
            k: 0,
            given: false,
            c0: frame.c0.clone(),
            a0: frame.obs_a0.clone(),
        })
    }

    /// `L`.
    pub fn inputs(&self) -> usize {
        self.bu.ncols()
    }

    /// The dead time's whole steps `d_u` and fraction of a step `f`.
    pub fn delay_steps(&self) -> (usize, f64) {
        (self.steps, self.frac)
    }

    /// Take `u_k`, the input over `[t_k, t_{k+1})` (length `L`, finite): `frame` gets
    /// `c0(t_k) = c0 + bu u_k + bu_delay ū_k` and `A0(t_k) = A0 + du u_k`, where
    /// `ū_k = (1 - f) u_{k-d_u} + f u_{k-d_u-1}` is the step's mean of `u(t - τ)`
    /// (`u_{k-d_u}` when `τ` is a whole number of steps), with the input zero before `t0`
    /// (the system at rest; model.md §12). Given again before the step, the last value
    /// counts.
    pub fn apply(&mut self, u: &[f64], frame: &mut Frame<D, O>) -> Result<()> {
        let l = self.inputs();
        if u.len() != l {
            return Err(Error::Length {
                what: format!("the input at step {}", self.k),
                expected: l,
                found: u.len(),
            });
        }
        if let Some(i) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: format!("the input at step {}", self.k),
                index: format!("u{}", i + 1),
                value: u[i],
            });
        }
        if self.k > self.last_step {
            return Err(Error::Invalid {
                what: format!("the input at step {}", self.k),
                message: format!(
                    "beyond the run's {} steps, for which the dead time's history was sized",
                    self.last_step
                ),
            });
        }
        let slots = self.slots;
        let slot = self.k % slots;
        self.past[slot * l..(slot + 1) * l].copy_from_slice(u);
        // u_{k-j} (zero before t0)
        let back = |j: usize| {
            (self.k >= j).then(|| {
                let s = (self.k - j) % slots;
                &self.past[s * l..(s + 1) * l]
            })
        };
        let (near, far) = (back(self.steps), back(self.steps + 1));
        let (w_near, w_far) = (1.0 - self.frac, self.frac);
        // in place: a step with an input allocates nothing
        for i in 0..self.c0.len() {
            let mut c = self.c0[i];
            for (j, uj) in u.iter().enumerate() {
                c += self.bu[(i, j)] * uj;
            }
            if let Some(ud) = near {
                for (j, udj) in ud.iter().enumerate() {
                    c += self.bu_delay[(i, j)] * (w_near * udj);
                }
            }
            if let (Some(ud), true) = (far, self.frac > 0.0) {
                for (j, udj) in ud.iter().enumerate() {
                    c += self.bu_delay[(i, j)] * (w_far * udj);
                }
            }
            frame.c0[i] = c;
        }
        for i in 0..self.a0.len() {
            let mut a = self.a0[i];
            for (j, uj) in u.iter().enumerate() {
                a += self.du[(i, j)] * uj;
            }
            frame.obs_a0[i] = a;
        }
        self.given = true;
        Ok(())
    }

    /// Before the step from `k`: an error unless the input of step `k` was given (a model
    /// with an input is never stepped on a stale one); then on to `k + 1`.
    pub fn take(&mut self, k: usize) -> Result<()> {
        if !self.given || k != self.k {
            return Err(Error::Invalid {
                what: "input".into(),
                message: format!(
                    "the model has a known input: give u at step {k} before its sample (set_input)"
                ),
            });
        }
        self.given = false;
        self.k += 1;
        Ok(())
    }

    /// Back to step 0, the frame's `c0` and `A0` restored.
    pub fn restart(&mut self, frame: &mut Frame<D, O>) {
        self.k = 0;
        self.given = false;
        self.past.fill(0.0);
        frame.c0.copy_from(&self.c0);
        frame.obs_a0.copy_from(&self.a0);
    }
}

/// The inputs a dead time of `steps` whole steps keeps for a run of at most `horizon` steps
/// ([`KnownInput::new`]): `min(steps, horizon) + 2` (saturating). What its memory is counted
/// from before anything is allocated.
pub fn input_history_slots(steps: usize, horizon: Option<usize>) -> usize {
    steps.min(horizon.unwrap_or(usize::MAX)).saturating_add(2)
}

/// The dead time `τ >= 0` on the grid of step `dt` as whole steps and a fraction of a step,
/// `τ = (d_u + f) dt`, `0 <= f < 1`; `f = 0` within 1e-9 relative of a whole number of
/// steps (model.md §12).
pub fn dead_time_steps(tau: f64, dt: f64) -> Result<(usize, f64)> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::NotPositive {
            what: "dt".into(),
            value: dt,
        });
    }
    let ratio = tau / dt;
    if !(ratio.is_finite() && ratio >= 0.0 && ratio <= (usize::MAX / 4) as f64) {
        return Err(Error::Invalid {
            what: "model.input_delay".into(),
            message: format!("{tau} is not a dead time of the grid of dt = {dt} (τ >= 0)"),
        });
    }
    let whole = ratio.round();
    if (ratio - whole).abs() <= 1e-9 * ratio.max(1.0) {
        return Ok((whole as usize, 0.0));
    }
    let steps = ratio.floor();
    Ok((steps as usize, ratio - steps))
}

/// The kind of a generated input (the excitations an experimenter uses, model.md §12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[non_exhaustive]
pub enum InputKind {
    /// `offset` before `start`, `offset + amplitude` from `start` on.
    #[default]
    Step,
    /// Pulses of `amplitude` and length `width`, every `period` from `start`.
    Pulses,
    /// A pseudo-random binary sequence `offset ± amplitude`, held for `period` and then
    /// switched with probability ½ (seeded).
    Prbs,
    /// `offset + amplitude Σ_j sin(2π t / periods_j)` from `start`.
    Sines,
}

crate::names::named!(InputKind, "input kind" {
    Step => "step", "offset, then offset + amplitude from start on";
    Pulses => "pulses", "pulses of amplitude and length width every period from start";
    Prbs => "prbs", "a pseudo-random binary sequence offset ± amplitude switched with probability 1/2 every period (seeded)";
    Sines => "sines", "offset + amplitude times a sum of sines of the given periods";
});

/// A generated input (`[input]` of a scenario, model.md §12): every input column the
/// same kind (a PRBS column `j` seeded `seed + j`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "scenario",
    derive(serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct InputSignal {
    /// The kind.
    pub kind: InputKind,
    /// The amplitude (default 1).
    #[cfg_attr(feature = "scenario", serde(default = "one"))]
    pub amplitude: f64,
    /// The level it starts from (default 0).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub offset: f64,
    /// When it starts (default `t0`; a time of the grid's clock).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub start: Option<f64>,
    /// The period of the pulses, the hold time of the PRBS (default 1).
    #[cfg_attr(feature = "scenario", serde(default = "one"))]
    pub period: f64,
    /// The pulses' length (default half the period).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub width: Option<f64>,
    /// The periods of the sines.
    #[cfg_attr(feature = "scenario", serde(default))]
    pub periods: Vec<f64>,
    /// The PRBS's seed (default 0).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub seed: u64,
}

#[cfg(feature = "scenario")]
fn one() -> f64 {
    1.0
}

impl InputSignal {
    /// The input `u_0 .. u_{rows-1}` on `grid` for `l` inputs, row by row: each value
    /// taken at the step's start `t_k` (held over the step). Checks the numbers.
    pub fn series(&self, grid: &Grid, rows: usize, l: usize) -> Result<Vec<f64>> {
        let bad = |what: &str, message: String| Error::Invalid {
            what: format!("input.{what}"),
            message,
        };
        for (what, v) in [("amplitude", self.amplitude), ("offset", self.offset)] {
            if !v.is_finite() {
                return Err(bad(what, format!("{v} is not finite")));
            }
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(bad("period", format!("{} is not positive", self.period)));
        }
        if self.kind == InputKind::Sines
            && (self.periods.is_empty()
                || self.periods.iter().any(|p| !(p.is_finite() && *p > 0.0)))
        {
            return Err(bad("periods", "sines need positive periods".into()));
        }
        let width = self.width.unwrap_or(self.period / 2.0);
        let start = self.start.unwrap_or(grid.t0());
        let len = rows
            .checked_mul(l)
            .ok_or_else(|| bad("kind", "too many rows".into()))?;
        let mut u = crate::ring::try_zeros(len, "the generated input")?;
        for j in 0..l {
            let mut rng = self
                .seed
                .wrapping_add(j as u64)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                | 1;
            let mut level = 1.0;
            let mut hold_until = f64::NEG_INFINITY;
            for k in 0..rows {
                let t = grid.time(k);
                let since = t - start;
                let value = match self.kind {
                    InputKind::Step => f64::from(u8::from(since >= 0.0)),
                    InputKind::Pulses => f64::from(u8::from(
                        since >= 0.0 && since.rem_euclid(self.period) < width,
                    )),
                    InputKind::Prbs => {
                        if since >= 0.0 && t >= hold_until {
                            // xorshift64: one bit a hold
                            rng ^= rng << 13;
                            rng ^= rng >> 7;
                            rng ^= rng << 17;
                            if rng & 1 == 1 {
                                level = -level;
                            }
                            hold_until =
                                start + ((since / self.period).floor() + 1.0) * self.period;
                        }
                        if since >= 0.0 { level } else { 0.0 }
                    }
                    InputKind::Sines => {
                        if since >= 0.0 {
                            self.periods
                                .iter()
                                .map(|p| (2.0 * std::f64::consts::PI * since / p).sin())
                                .sum()
                        } else {
                            0.0
                        }
                    }
                };
                u[k * l + j] = self.offset + self.amplitude * value;
            }
        }
        Ok(u)
    }
}
