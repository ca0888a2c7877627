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
    /// The dead time in steps, `τ / dt`.
    steps: usize,
    /// The last `steps + 1` inputs, `L` each, oldest overwritten first.
    past: Vec<f64>,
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
    /// input) are `frame`'s; the dead time must be a whole number of steps.
    pub fn new(model: &InputModel, frame: &Frame<D, O>, grid: &Grid) -> Result<Self> {
        let steps = if model.delay == 0.0 {
            0
        } else {
            super::grid::delay_steps(model.delay, grid.dt()).map_err(|e| match e {
                Error::Invalid { message, .. } => Error::Invalid {
                    what: "model.input_delay".into(),
                    message,
                },
                other => other,
            })?
        };
        let len = steps
            .checked_add(1)
            .and_then(|s| s.checked_mul(model.inputs))
            .ok_or_else(|| Error::Invalid {
                what: "model.input_delay".into(),
                message: format!("a dead time of {steps} steps is too long"),
            })?;
        let past = crate::ring::try_zeros(len, "the input's dead-time history")?;
        Ok(Self {
            bu: model.bu.clone(),
            bu_delay: model.bu_delay.clone(),
            du: model.du.clone(),
            steps,
            past,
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

    /// The dead time in steps.
    pub fn delay_steps(&self) -> usize {
        self.steps
    }

    /// Take `u_k`, the input over `[t_k, t_{k+1})` (length `L`, finite): `frame` gets
    /// `c0(t_k) = c0 + bu u_k + bu_delay u_{k-τ/dt}` and `A0(t_k) = A0 + du u_k`, with the
    /// input zero before `t0` (the system at rest). Given again before the step, the last
    /// value counts.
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
        let slots = self.steps + 1;
        let slot = self.k % slots;
        self.past[slot * l..(slot + 1) * l].copy_from_slice(u);
        let delayed = (self.k >= self.steps).then(|| {
            let s = (self.k - self.steps) % slots;
            &self.past[s * l..(s + 1) * l]
        });
        // in place: a step with an input allocates nothing
        for i in 0..self.c0.len() {
            let mut c = self.c0[i];
            for (j, uj) in u.iter().enumerate() {
                c += self.bu[(i, j)] * uj;
            }
            if let Some(ud) = delayed {
                for (j, udj) in ud.iter().enumerate() {
                    c += self.bu_delay[(i, j)] * udj;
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
