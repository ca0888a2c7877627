//! The time grid `t_k = t0 + k dt` and the delay in steps (model.md §4).

use crate::error::{Error, Num, Result};

/// The time grid `t_k = t0 + k dt` (model.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    t0: f64,
    dt: f64,
}

impl Grid {
    /// Check that `t0` is finite and `dt > 0` finite.
    pub fn new(t0: f64, dt: f64) -> Result<Self> {
        if !t0.is_finite() {
            return Err(Error::NonFinite {
                what: "t0".into(),
                index: String::new(),
                value: t0,
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::NotPositive {
                what: "dt".into(),
                value: dt,
            });
        }
        Ok(Self { t0, dt })
    }

    /// Check that the times `t0 + k dt` up to `t_end` are distinct and evenly spaced in
    /// floating point: one unit in the last place of `|t|` at most 1/1000 of `dt` (so
    /// `t0 + dt == t0`, `t0 = 1e15` with `dt = 0.001`, is refused).
    pub fn check_resolution(&self, t_end: f64) -> Result<()> {
        let t_max = self.t0.abs().max(t_end.abs());
        let ulp = ulp(t_max);
        if self.t0 + self.dt == self.t0 || ulp > 1e-3 * self.dt {
            return Err(Error::Invalid {
                what: "run.dt".into(),
                message: format!(
                    "dt = {} is below the resolution of the times (one unit in the last place of t = {} is {}): shift t0 towards 0 or take a larger dt",
                    Num(self.dt),
                    Num(t_max),
                    Num(ulp)
                ),
            });
        }
        Ok(())
    }

    /// The initial time `t0`.
    #[inline]
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// The step `dt`.
    #[inline]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The integration grid of `n` steps per step of this one, `t0 + j dt / n` (model.md
    /// §4, "The integration grid").
    pub fn integration(&self, n: usize) -> Result<Self> {
        Self::new(self.t0, self.dt / n.max(1) as f64)
    }

    /// The delay `h` in steps, `d = h / dt`: an error unless it is a whole number of steps.
    pub fn delay_steps(&self, delay: f64) -> Result<usize> {
        delay_steps(delay, self.dt)
    }

    /// `t_k`.
    #[inline]
    pub fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.dt
    }

    /// The grid index `k` of a record's time `t`, if `t` lies on the grid: within `1e-6 dt`
    /// plus four units in the last place of `t` of `t0 + k dt`, `k >= 0` (model.md §4).
    pub fn index_of(&self, t: f64) -> Option<usize> {
        let k = ((t - self.t0) / self.dt).round();
        let off = (t - (self.t0 + k * self.dt)).abs();
        ((0.0..1e15).contains(&k) && off <= 1e-6 * self.dt + 4.0 * ulp(t)).then_some(k as usize)
    }
}

/// One unit in the last place of `|t|`: the resolution of a time near `t`.
pub fn ulp(t: f64) -> f64 {
    let a = t.abs();
    f64::from_bits(a.to_bits() + 1) - a
}

/// Number of whole steps in the delay: `d = h / dt`, within 1e-9 relative (model.md §4).
pub fn delay_steps(delay: f64, dt: f64) -> Result<usize> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::NotPositive {
            what: "dt".into(),
            value: dt,
        });
    }
    if !(delay.is_finite() && delay > 0.0) {
        return Err(Error::NotPositive {
            what: "delay".into(),
            value: delay,
        });
    }
    let ratio = delay / dt;
    let d = ratio.round();
    if (ratio - d).abs() > 1e-9 * ratio || d < 1.0 || d > (usize::MAX / 4) as f64 {
        return Err(Error::DelayNotWholeSteps { delay, dt, ratio });
    }
    Ok(d as usize)
}
