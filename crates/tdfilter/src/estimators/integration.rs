//! An estimator or the simulator on the integration grid under the record's (model.md §4,
//! "The integration grid"): `n` steps of `δ = dt / n` per sample interval, the sample at
//! its time and nothing observed between, the known input held over the whole interval
//! (zero-order hold) and its dead time counted in steps of `δ`.
//!
//! One implementation for the `ekf`, the `erlang-chain`, the `pf` and the simulator: the
//! inner one is built as on any grid — for the model [`ExtendedModel::on_integration_grid`]
//! (the sample's noise kept the record's) on [`Grid::integration`] — and stepped `n` times
//! per sample, the first with the sample, the others with every component missing (model.md
//! §10: they add nothing to the log-likelihood). So the `ekf` on a record with `n`
//! integration steps *is* the `ekf` on the fine grid with the samples between missing
//! (tested bit for bit), and its state delay and dead time are those of the fine grid.

use super::{RuntimeFilter, RuntimeSimulator};
use crate::error::Result;
use crate::model::{ExtendedModel, Grid, Prior};
use nalgebra::Dyn;

/// An estimator stepped `n` times per sample (module docs).
pub struct OnIntegrationGrid {
    inner: Box<dyn RuntimeFilter>,
    /// The record's grid.
    grid: Grid,
    /// Integration steps per sample.
    n: usize,
    /// The record step `k`.
    k: usize,
    /// The known input of the current sample interval, held over its `n` steps (its
    /// storage reused, `given` whether it was set for this interval).
    input: Vec<f64>,
    given: bool,
    /// A sample with every component missing.
    nothing: Vec<f64>,
}

impl OnIntegrationGrid {
    /// `inner`, built on the integration grid of `n` steps per step of `grid`.
    pub fn new(inner: Box<dyn RuntimeFilter>, grid: Grid, n: usize) -> Self {
        let nothing = vec![f64::NAN; inner.obs_dim()];
        Self {
            inner,
            grid,
            n,
            k: 0,
            input: Vec::new(),
            given: false,
            nothing,
        }
    }
}

impl RuntimeFilter for OnIntegrationGrid {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    /// The sample `y_k` at `t_k`, then `n - 1` steps with nothing observed, each with the
    /// interval's input: the state at `t_{k+1}`.
    fn step(&mut self, y: &[f64]) -> Result<()> {
        // the first step's input was applied by set_input
        self.inner.step(y)?;
        for _ in 1..self.n {
            if self.given {
                self.inner.set_input(&self.input)?;
            }
            self.inner.step(&self.nothing)?;
        }
        self.given = false;
        self.k += 1;
        Ok(())
    }
    fn k(&self) -> usize {
        self.k
    }
    fn t(&self) -> f64 {
        self.grid.time(self.k)
    }
    fn m(&self) -> &[f64] {
        self.inner.m()
    }
    fn p(&self) -> &[f64] {
        self.inner.p()
    }
    fn ptd(&self) -> Option<&[f64]> {
        self.inner.ptd()
    }
    fn p_delayed(&self) -> Option<&[f64]> {
        self.inner.p_delayed()
    }
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes() + 8 * self.nothing.len()
    }
    fn loglik(&self) -> f64 {
        self.inner.loglik()
    }
    /// The inner estimator's rows left out are integration steps; the sample of row `j`
    /// is its step `j n`.
    fn loglik_burn_rows(&self) -> usize {
        self.inner.loglik_burn_rows().div_ceil(self.n)
    }
    fn set_input(&mut self, u: &[f64]) -> Result<()> {
        // checked now (a model without an input refuses it), applied at each step
        self.inner.set_input(u)?;
        self.input.clear();
        self.input.extend_from_slice(u);
        self.given = true;
        Ok(())
    }
    fn restart(&mut self, prior: &Prior<Dyn>) -> Result<()> {
        self.inner.restart(prior)?;
        self.k = 0;
        self.given = false;
        Ok(())
    }
    fn boxed_clone(&self) -> Option<Box<dyn RuntimeFilter>> {
        Some(Box::new(Self {
            inner: self.inner.boxed_clone()?,
            grid: self.grid,
            n: self.n,
            k: self.k,
            input: self.input.clone(),
            given: self.given,
            nothing: self.nothing.clone(),
        }))
    }
}

/// The simulator stepped `n` times per sample: the truth integrated on the fine grid, the
/// sample drawn at each sample's time (module docs).
pub struct SimulatorOnIntegrationGrid {
    inner: Box<dyn RuntimeSimulator>,
    n: usize,
    input: Vec<f64>,
    given: bool,
    /// Scratch for the steps between samples.
    z: Vec<f64>,
    y: Vec<f64>,
    /// The record's grid and step.
    grid: Grid,
    k: usize,
}

impl SimulatorOnIntegrationGrid {
    /// `inner` (on the integration grid of `n` steps per step of `grid`) for `model`.
    pub fn new(
        inner: Box<dyn RuntimeSimulator>,
        model: &ExtendedModel,
        grid: Grid,
        n: usize,
    ) -> Self {
        Self {
            inner,
            n,
            input: Vec::new(),
            given: false,
            z: vec![0.0; model.dim()],
            y: vec![0.0; model.obs_dim()],
            grid,
            k: 0,
        }
    }
}

impl RuntimeSimulator for SimulatorOnIntegrationGrid {
    /// `z_k`, `y_k` at the sample's time `t_k`, then the truth on to `t_{k+1}` in `n`
    /// steps under the interval's input.
    fn step(&mut self, z: &mut [f64], y: &mut [f64]) -> Result<(usize, f64)> {
        // the first step's input was applied by set_input
        self.inner.step(z, y)?;
        for _ in 1..self.n {
            if self.given {
                self.inner.set_input(&self.input)?;
            }
            self.inner.step(&mut self.z, &mut self.y)?;
        }
        self.given = false;
        let k = self.k;
        self.k += 1;
        Ok((k, self.grid.time(k)))
    }
    fn set_input(&mut self, u: &[f64]) -> Result<()> {
        self.inner.set_input(u)?;
        self.input.clear();
        self.input.extend_from_slice(u);
        self.given = true;
        Ok(())
    }
}
