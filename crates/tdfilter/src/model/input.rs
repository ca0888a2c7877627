//! A known input with its own dead time (model.md §12): `u(t) ∈ R^L` enters the drift as
//! `bu u(t) + bu_delay u(t - τ)` and the observation as `du u(t)` — a known, time-varying
//! `c0(t)` and `A0(t)`, held over each step `[t_k, t_{k+1})` (zero-order hold).
//!
//! [`KnownInput`] is the one implementation every estimator and the simulator share: it
//! keeps the inputs its dead time reads and writes `c0(t_k)`, `A0(t_k)` into the step's
//! [`Frame`], so that each estimator's own equations, written for constant `c0` and `A0`,
//! take the input exactly.

use super::{Alloc, Frame, Grid, InputModel, VectorOf};
use crate::error::{Error, Num, Result, Time};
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
    /// The delayed input's jump within the step, `bu_delay (u_{k-d_u-1} − u_{k-d_u})`
    /// (zero when `f = 0`): what the exact transition adds to the step's mean
    /// ([`ExactTransition`](super::ExactTransition), model.md §4).
    jump: VectorOf<D>,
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
        tau: f64,
        frame: &Frame<D, O>,
        grid: &Grid,
        horizon: Option<usize>,
    ) -> Result<Self> {
        let (steps, frac) = dead_time_steps(tau, grid.dt())?;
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
            jump: frame.c0.scale(0.0),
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
            // c_old − c_new over the step's two pieces (zero before t0 counts as input 0)
            let mut jump = 0.0;
            if self.frac > 0.0 {
                for j in 0..l {
                    let old = far.map_or(0.0, |u| u[j]);
                    let new = near.map_or(0.0, |u| u[j]);
                    jump += self.bu_delay[(i, j)] * (old - new);
                }
            }
            self.jump[i] = jump;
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

    /// The delayed input's jump within the current step, `bu_delay (u_old − u_new)`
    /// (model.md §4, "Exact between samples"; zero when the dead time is whole steps).
    pub fn delayed_jump(&self) -> &VectorOf<D> {
        &self.jump
    }

    /// Back to step 0, the frame's `c0` and `A0` restored.
    pub fn restart(&mut self, frame: &mut Frame<D, O>) {
        self.jump.fill(0.0);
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
            message: format!(
                "{} is not a dead time of the grid of dt = {} (τ >= 0, at most {} steps)",
                Num(tau),
                Num(dt),
                Num((usize::MAX / 4) as f64)
            ),
        });
    }
    let whole = ratio.round();
    if (ratio - whole).abs() <= 1e-9 * ratio.max(1.0) {
        return Ok((whole as usize, 0.0));
    }
    let steps = ratio.floor();
    Ok((steps as usize, ratio - steps))
}

/// The kind of a generated input (the excitations an experimenter uses, model.md §12,
/// "Generated inputs").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[non_exhaustive]
pub enum InputKind {
    /// `offset` before `start`, `offset + amplitude` from `start` on.
    #[default]
    Step,
    /// Pulses of `amplitude` and length `width`, every `period` from `start`.
    Pulses,
    /// A pseudo-random binary sequence `offset ± amplitude` from `start`, held for
    /// `period` and then switched with probability ½ (seeded).
    Prbs,
    /// `offset + amplitude Σ_j sin(2π (t - start) / periods_j)` from `start`.
    Sines,
}

crate::names::named!(InputKind, "input kind" {
    Step => "step", "offset, then offset + amplitude from start on";
    Pulses => "pulses", "pulses of amplitude and length width every period from start";
    Prbs => "prbs", "a pseudo-random binary sequence offset ± amplitude switched with probability 1/2 every period (seeded)";
    Sines => "sines", "offset + amplitude times a sum of sines of the given periods";
});

impl InputKind {
    /// The fields of `[input]` this kind reads besides `kind`, `amplitude`, `offset` and
    /// `start` (which every kind reads).
    pub const fn fields(self) -> &'static [&'static str] {
        match self {
            InputKind::Step => &[],
            InputKind::Pulses => &["period", "width"],
            InputKind::Prbs => &["period", "seed"],
            InputKind::Sines => &["periods"],
        }
    }
}

/// A generated input (`[input]` of a scenario, model.md §12, "Generated inputs"): every
/// input column the same kind (a PRBS column `j` seeded `seed + j`). Its times are
/// whole steps of the grid: [`InputSignal::check`] refuses a field the kind does not read,
/// a number that is not finite, a time off the grid and a period that is not a whole
/// number of steps.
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
    /// When it starts: a time of the grid `t0 + k dt`, `k` a whole number (negative: before
    /// the run), at or before the run's last time (default `t0`).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub start: Option<f64>,
    /// The period of the pulses, the hold time of the PRBS: a whole number of steps
    /// (default 1).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub period: Option<f64>,
    /// The pulses' length: a whole number of steps, shorter than the period (default half
    /// the period, rounded down to whole steps).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub width: Option<f64>,
    /// The periods of the sines, each longer than two steps (a sine of period `2 dt` or
    /// less, sampled each step, is aliased).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub periods: Vec<f64>,
    /// The PRBS's seed (default 0).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub seed: Option<u64>,
}

#[cfg(feature = "scenario")]
fn one() -> f64 {
    1.0
}

/// The largest number of steps a generated input's time may span (`start`, a period):
/// where `k dt` is still exact enough to count in steps.
const MAX_STEPS: f64 = 1e15;

/// An [`InputSignal`] on a grid, its times in whole steps.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Plan {
    /// The step it starts at, `k_s` (negative: before `t0`).
    start: i64,
    /// The period `P` in steps (pulses, PRBS).
    period: u64,
    /// The pulses' width `W` in steps, `1 <= W < P`.
    width: u64,
}

/// `value` (a duration) in whole steps of `dt`: within 1e-9 relative, at least one step.
fn whole_steps(what: &str, value: f64, dt: f64, default: &str) -> Result<u64> {
    let bad = |message: String| Error::Invalid {
        what: format!("input.{what}"),
        message,
    };
    if !(value.is_finite() && value > 0.0) {
        return Err(bad(format!(
            "{}{default} is not a positive time",
            Num(value)
        )));
    }
    let ratio = value / dt;
    let whole = ratio.round();
    if !(1.0..=MAX_STEPS).contains(&whole) || (ratio - whole).abs() > 1e-9 * ratio {
        return Err(bad(format!(
            "{}{default} is {} steps of dt = {}: a held input changes only at a step, so it must be a whole number of steps (from 1 to 1e15)",
            Num(value),
            Num(ratio),
            Num(dt)
        )));
    }
    Ok(whole as u64)
}

/// SplitMix64's output function (Steele, Lea and Flood 2014): a bijection of `u64` that
/// mixes every input bit into every output bit.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The Weyl increment of SplitMix64.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

impl InputSignal {
    /// Check every field against `grid` and a run of `rows` rows and give the times in
    /// steps (model.md §12, "Generated inputs").
    fn plan(&self, grid: &Grid, rows: usize) -> Result<Plan> {
        let bad = |what: &str, message: String| Error::Invalid {
            what: format!("input.{what}"),
            message,
        };
        let kind = self.kind;
        let given = [
            ("period", self.period.is_some()),
            ("width", self.width.is_some()),
            ("periods", !self.periods.is_empty()),
            ("seed", self.seed.is_some()),
        ];
        if let Some((field, _)) = given
            .iter()
            .find(|(field, given)| *given && !kind.fields().contains(field))
        {
            let mut reads = vec!["amplitude", "offset", "start"];
            reads.extend(kind.fields());
            return Err(bad(
                field,
                format!(
                    "kind = \"{kind}\" has no {field} (it reads {})",
                    reads.join(", ")
                ),
            ));
        }
        for (what, v) in [("amplitude", self.amplitude), ("offset", self.offset)] {
            if !v.is_finite() {
                return Err(bad(what, format!("{} is not a finite number", Num(v))));
            }
        }
        let dt = grid.dt();
        // the start: a time of the grid, as a record's times are (model.md §4)
        let start = match self.start {
            None => 0,
            Some(s) => {
                let k = ((s - grid.t0()) / dt).round();
                let off = (s - (grid.t0() + k * dt)).abs();
                if !(s.is_finite() && k.abs() <= MAX_STEPS) {
                    return Err(bad(
                        "start",
                        format!(
                            "{} is not a time within 1e15 steps of t0 = {}",
                            Num(s),
                            Num(grid.t0())
                        ),
                    ));
                }
                if off > 1e-6 * dt + 4.0 * crate::model::ulp(s) {
                    return Err(bad(
                        "start",
                        format!(
                            "{} is not a time of the grid t0 + k dt (t0 = {}, dt = {}): a held input changes only at a step; take {} or {}",
                            Num(s),
                            Num(grid.t0()),
                            Num(dt),
                            Time(grid.t0() + ((s - grid.t0()) / dt).floor() * dt),
                            Time(grid.t0() + ((s - grid.t0()) / dt).ceil() * dt)
                        ),
                    ));
                }
                k as i64
            }
        };
        if rows > 0 && start > (rows - 1) as i64 {
            return Err(bad(
                "start",
                format!(
                    "{} is after the run's last time {}: the input would be its offset {} throughout",
                    Num(self.start.unwrap_or(f64::NAN)),
                    Time(grid.time(rows - 1)),
                    Num(self.offset)
                ),
            ));
        }
        let (mut period, mut width) = (0, 0);
        if matches!(kind, InputKind::Pulses | InputKind::Prbs) {
            let (p, default) = match self.period {
                Some(p) => (p, ""),
                None => (1.0, " (the default)"),
            };
            period = whole_steps("period", p, dt, default)?;
        }
        if kind == InputKind::Pulses {
            width = match self.width {
                Some(w) => whole_steps("width", w, dt, "")?,
                None => period / 2,
            };
            if width == 0 || width >= period {
                return Err(bad(
                    "width",
                    format!(
                        "{width} steps{} with a period of {period} steps: a pulse lasts at least one step and less than its period (one as long as its period is a step: kind = \"step\")",
                        if self.width.is_some() {
                            ""
                        } else {
                            " (the default, half the period rounded down to whole steps)"
                        }
                    ),
                ));
            }
        }
        if kind == InputKind::Sines {
            if self.periods.is_empty() {
                return Err(bad(
                    "periods",
                    "missing: sines need their periods (periods = [..])".into(),
                ));
            }
            for (i, &p) in self.periods.iter().enumerate() {
                if !(p.is_finite() && p > 2.0 * dt) {
                    return Err(bad(
                        &format!("periods[{i}]"),
                        format!(
                            "{} is not a period longer than two steps (2 dt = {}): a sine sampled each step needs one, or it is aliased",
                            Num(p),
                            Num(2.0 * dt)
                        ),
                    ));
                }
            }
        }
        // every value offset + amplitude v, |v| <= peak, finite (monotone rounding)
        let peak = if kind == InputKind::Sines {
            self.periods.len() as f64
        } else {
            1.0
        };
        let bound = self.offset.abs() + self.amplitude.abs() * peak;
        if !bound.is_finite() {
            return Err(bad(
                "amplitude",
                format!(
                    "offset {} and amplitude {} overflow double precision",
                    Num(self.offset),
                    Num(self.amplitude)
                ),
            ));
        }
        Ok(Plan {
            start,
            period,
            width,
        })
    }

    /// Check every field for a run of `rows` rows on `grid` (model.md §12, "Generated
    /// inputs"): an error names the field.
    pub fn check(&self, grid: &Grid, rows: usize) -> Result<()> {
        self.plan(grid, rows).map(|_| ())
    }

    /// The input `u_0 .. u_{rows-1}` on `grid` for `l` inputs, row by row: each value
    /// taken at the step's start `t_k` (held over the step), its times counted in whole
    /// steps from the start `k_s` (model.md §12, "Generated inputs"). Checks the fields
    /// first ([`InputSignal::check`]); every value is finite.
    pub fn series(&self, grid: &Grid, rows: usize, l: usize) -> Result<Vec<f64>> {
        let plan = self.plan(grid, rows)?;
        let len = rows.checked_mul(l).ok_or_else(|| Error::Invalid {
            what: "input".into(),
            message: format!("{rows} rows of {l} inputs are too many"),
        })?;
        let mut u = crate::ring::try_zeros(len, "the generated input")?;
        let (period, width) = (plan.period.max(1) as i64, plan.width as i64);
        let dt = grid.dt();
        for j in 0..l {
            // SplitMix64 from the seed's mixed value: one bit (the top one) a hold
            let mut state = mix(self.seed.unwrap_or(0).wrapping_add(j as u64));
            let mut level = 1.0;
            let mut hold = None;
            for k in 0..rows {
                // steps since the start (k_s >= -1e15, k <= 1e12: no overflow)
                let since = k as i64 - plan.start;
                let value = match self.kind {
                    InputKind::Step => f64::from(u8::from(since >= 0)),
                    InputKind::Pulses => {
                        f64::from(u8::from(since >= 0 && since.rem_euclid(period) < width))
                    }
                    InputKind::Prbs => {
                        let h = since.div_euclid(period);
                        if since >= 0 && hold != Some(h) {
                            state = state.wrapping_add(GOLDEN);
                            if mix(state) >> 63 == 1 {
                                level = -level;
                            }
                            hold = Some(h);
                        }
                        if since >= 0 { level } else { 0.0 }
                    }
                    InputKind::Sines => {
                        if since >= 0 {
                            let t = since as f64 * dt;
                            self.periods
                                .iter()
                                .map(|p| {
                                    // the phase in turns, reduced first: exact for long runs
                                    (2.0 * std::f64::consts::PI * (t / p).rem_euclid(1.0)).sin()
                                })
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

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(kind: InputKind) -> InputSignal {
        InputSignal {
            kind,
            amplitude: 1.0,
            offset: 0.0,
            start: None,
            period: None,
            width: None,
            periods: vec![],
            seed: None,
        }
    }

    /// The steps at which column 0 of `u` (`l` columns) changes.
    fn switches(u: &[f64], l: usize) -> Vec<usize> {
        (1..u.len() / l)
            .filter(|&k| u[k * l] != u[(k - 1) * l])
            .collect()
    }

    /// issue 40: `width = -1`, `start = nan` and the like gave an input that is 0
    /// throughout, silently. Every field of every kind is checked, the error naming it.
    #[test]
    fn every_field_of_every_generator_is_checked_and_named() {
        let grid = Grid::new(0.0, 0.1).unwrap();
        let rows = 101; // t = 0 .. 10
        let cases: Vec<(InputSignal, &str, &str)> = vec![
            (
                InputSignal {
                    width: Some(-1.0),
                    period: Some(2.0),
                    ..signal(InputKind::Pulses)
                },
                "input.width",
                "-1 is not a positive time",
            ),
            (
                InputSignal {
                    start: Some(f64::NAN),
                    ..signal(InputKind::Step)
                },
                "input.start",
                "NaN is not a time",
            ),
            (
                InputSignal {
                    start: Some(1e300),
                    ..signal(InputKind::Step)
                },
                "input.start",
                "1e300 is not a time within 1e15 steps",
            ),
            (
                InputSignal {
                    start: Some(0.15),
                    ..signal(InputKind::Step)
                },
                "input.start",
                "take 0.1 or 0.2",
            ),
            (
                InputSignal {
                    start: Some(9.95),
                    ..signal(InputKind::Step)
                },
                "input.start",
                "take 9.9 or 10", // grid times at their resolution, not 9.900000000000002
            ),
            (
                InputSignal {
                    start: Some(12.0),
                    ..signal(InputKind::Prbs)
                },
                "input.start",
                "after the run's last time 10",
            ),
            (
                InputSignal {
                    amplitude: f64::INFINITY,
                    ..signal(InputKind::Step)
                },
                "input.amplitude",
                "inf is not a finite number",
            ),
            (
                InputSignal {
                    offset: f64::NAN,
                    ..signal(InputKind::Sines)
                },
                "input.offset",
                "NaN is not a finite number",
            ),
            (
                InputSignal {
                    offset: 1e308,
                    amplitude: 1e308,
                    ..signal(InputKind::Prbs)
                },
                "input.amplitude",
                "overflow",
            ),
            (
                InputSignal {
                    period: Some(0.25),
                    ..signal(InputKind::Prbs)
                },
                "input.period",
                "0.25 is 2.5 steps of dt = 0.1",
            ),
            (
                InputSignal {
                    period: Some(0.0),
                    ..signal(InputKind::Pulses)
                },
                "input.period",
                "0 is not a positive time",
            ),
            (
                InputSignal {
                    period: Some(0.1),
                    ..signal(InputKind::Pulses)
                },
                "input.width",
                "0 steps (the default, half the period rounded down",
            ),
            (
                InputSignal {
                    period: Some(1.0),
                    width: Some(1.0),
                    ..signal(InputKind::Pulses)
                },
                "input.width",
                "10 steps with a period of 10 steps",
            ),
            (
                InputSignal {
                    period: Some(2.0),
                    ..signal(InputKind::Step)
                },
                "input.period",
                "kind = \"step\" has no period (it reads amplitude, offset, start)",
            ),
            (
                InputSignal {
                    seed: Some(3),
                    ..signal(InputKind::Pulses)
                },
                "input.seed",
                "kind = \"pulses\" has no seed",
            ),
            (
                InputSignal {
                    periods: vec![1.0],
                    ..signal(InputKind::Prbs)
                },
                "input.periods",
                "kind = \"prbs\" has no periods",
            ),
            (
                InputSignal {
                    width: Some(0.5),
                    ..signal(InputKind::Sines)
                },
                "input.width",
                "kind = \"sines\" has no width",
            ),
            (
                signal(InputKind::Sines),
                "input.periods",
                "missing: sines need their periods",
            ),
            (
                InputSignal {
                    periods: vec![1.0, 0.2],
                    ..signal(InputKind::Sines)
                },
                "input.periods[1]",
                "0.2 is not a period longer than two steps",
            ),
            (
                InputSignal {
                    periods: vec![f64::NAN],
                    ..signal(InputKind::Sines)
                },
                "input.periods[0]",
                "NaN is not a period",
            ),
        ];
        for (s, what, needle) in cases {
            let e = s.series(&grid, rows, 1).expect_err(what).to_string();
            assert!(
                e.starts_with(&format!("{what}: ")) && e.contains(needle),
                "{what}: {e}"
            );
            assert_eq!(s.check(&grid, rows).unwrap_err().to_string(), e);
        }
        // a start before t0 and at the last time are times of the grid
        for start in [-3.0, 10.0] {
            let s = InputSignal {
                start: Some(start),
                ..signal(InputKind::Step)
            };
            let u = s.series(&grid, rows, 1).unwrap();
            assert_eq!(u[rows - 1], 1.0);
            assert_eq!(u[0], f64::from(u8::from(start < 0.0)));
        }
    }

    /// issue 40: a PRBS with `t0 = 0.7, period = 0.3, dt = 0.1` switched at t = 8.3, off
    /// its hold grid (the holds were compared in floating point). They are counted in
    /// whole steps: every switch of a PRBS or of pulses is on its grid `k_s + i P`
    /// (pulses: `+ W`).
    #[test]
    fn prbs_and_pulses_switch_only_on_their_hold_grid() {
        let grid = Grid::new(0.7, 0.1).unwrap();
        let rows = 3000;
        for seed in 0..20 {
            let s = InputSignal {
                period: Some(0.3),
                seed: Some(seed),
                ..signal(InputKind::Prbs)
            };
            let u = s.series(&grid, rows, 2).unwrap();
            let k = switches(&u, 2);
            assert!(k.len() > 400, "seed {seed}: {} switches", k.len());
            assert!(k.iter().all(|k| k % 3 == 0), "seed {seed}: {k:?}");
            assert!(u.iter().all(|v| *v == 1.0 || *v == -1.0));
        }
        // started off t0, at 1.3 (step 6): holds of 3 steps from there
        let s = InputSignal {
            period: Some(0.3),
            start: Some(1.3),
            ..signal(InputKind::Prbs)
        };
        let u = s.series(&grid, rows, 1).unwrap();
        assert!(u[..6].iter().all(|v| *v == 0.0));
        assert!(switches(&u, 1).iter().all(|k| k % 3 == 0));
        let s = InputSignal {
            period: Some(0.7),
            width: Some(0.2),
            start: Some(1.0),
            ..signal(InputKind::Pulses)
        };
        let u = s.series(&grid, rows, 1).unwrap();
        let k = switches(&u, 1);
        assert_eq!(k.len(), 2 * ((rows - 3).div_ceil(7)) - 1);
        assert!(
            k.iter()
                .all(|&k| (k - 3) % 7 == 0 && u[k] == 1.0 || (k - 3) % 7 == 2 && u[k] == 0.0),
            "{k:?}"
        );
    }

    /// issue 40: the default seed (0) switched on each of its first 9 holds, a square
    /// wave, because its register started at 1. Every seed's register is mixed first
    /// (SplitMix64): a switch at a hold is a fair coin from the first hold on.
    #[test]
    fn the_default_seed_switches_like_a_coin_from_its_first_hold() {
        let grid = Grid::new(0.0, 0.1).unwrap();
        let rows = 4000;
        let s = InputSignal {
            period: Some(0.1),
            ..signal(InputKind::Prbs)
        };
        let u = s.series(&grid, rows, 3).unwrap();
        for j in 0..3 {
            let column: Vec<f64> = (0..rows).map(|k| u[k * 3 + j]).collect();
            let flips: Vec<bool> = (1..rows).map(|k| column[k] != column[k - 1]).collect();
            assert!(
                !flips[..8].iter().all(|f| *f),
                "column {j} starts as a square wave"
            );
            let share = flips.iter().filter(|f| **f).count() as f64 / flips.len() as f64;
            // a fair coin: 0.5 ± 4 sd (sd = 0.0079)
            assert!((share - 0.5).abs() < 0.032, "column {j}: {share}");
            // runs of equal levels as long as a coin's: no run over 30 holds in 4000
            let longest = flips.split(|f| *f).map(<[bool]>::len).max().unwrap_or(0);
            assert!(longest < 30, "column {j}: a run of {longest} holds");
        }
        // the columns are different sequences
        assert!((0..rows).any(|k| u[k * 3] != u[k * 3 + 1]));
    }

    /// The sines' phase is reduced to a turn before `sin` (exact for long runs), and a
    /// sine is sampled at `t_k - start` from the start on.
    #[test]
    fn sines_are_sampled_from_their_start() {
        let grid = Grid::new(0.0, 0.25).unwrap();
        let s = InputSignal {
            periods: vec![1.0],
            start: Some(0.5),
            offset: 2.0,
            ..signal(InputKind::Sines)
        };
        let u = s.series(&grid, 8, 1).unwrap();
        let expected = [2.0, 2.0, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0];
        for (a, b) in u.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12, "{u:?}");
        }
    }
}
