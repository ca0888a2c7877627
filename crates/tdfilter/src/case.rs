//! The case layer: a validated scenario — the system and its Theorem 2 construction, the
//! prior, the estimator named, the truth, the grid and the generated input — as the run
//! and the studies take it. The TOML format that writes one is io's
//! ([`crate::io::scenario`] validates into a [`Validated`]); nothing here knows of it.

use crate::error::{Error, Num, Result};
use crate::estimators::{Estimator, EstimatorSpec};
use crate::estimators::{RuntimeFilter, runtime_estimator, runtime_simulator};
use crate::model::{
    DelaySteps, ExtendedModel, Grid, InputSignal, LinearDelaySystem, ParameterModel, Prior, Truth,
};
use crate::run::{Record, Simulation};
use nalgebra::Dyn;

/// The time grid of a validated run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    /// `t0`.
    pub t0: f64,
    /// `dt`.
    pub dt: f64,
    /// Number of steps `K = round(horizon / dt)` of a simulation: rows `k = 0..=K`;
    /// `None` without `[run] horizon` (a record gives its own length).
    pub steps: Option<usize>,
    /// The delays in steps of the integration grid `dt / substeps`: `d = h substeps / dt`,
    /// and the dead time's whole steps and fraction.
    pub delays: DelaySteps,
    /// The integration grid's steps per sample (model.md §4, "The integration grid"): 1
    /// integrates on the record's grid.
    pub substeps: usize,
    /// The seed.
    pub seed: u64,
    /// The grid `t0 + k dt`.
    pub grid: Grid,
    /// The most memory one estimator may take, in bytes.
    pub max_memory: u64,
}

impl RunConfig {
    /// The number of steps `K` of a run the scenario makes itself (a simulation): an error
    /// naming `run.horizon` without one.
    pub fn horizon_steps(&self) -> Result<usize> {
        self.steps.ok_or_else(|| Error::Invalid {
            what: "run.horizon".into(),
            message: "missing field `horizon`: a simulation needs the length of its run, T - t0 (filter, fit and forecast take it from the record)".into(),
        })
    }
}

/// A validated scenario: what the filter, the simulator and the adapters consume.
#[derive(Debug, Clone, PartialEq)]
pub struct Validated {
    /// The user's linear delay system, as written (validated by [`extend`](crate::model::extend)
    /// into `model`).
    pub system: LinearDelaySystem,
    /// The Theorem 2 construction.
    pub model: ExtendedModel,
    /// The filter's prior (validated: finite, `P0` symmetric positive semi-definite).
    pub prior: Prior<Dyn>,
    /// The estimator the scenario names (`[filter] variant`; `"paper"` where it names
    /// none).
    pub estimator: Estimator,
    /// Whether the scenario names it (`fit` chooses its own where it does not,
    /// `studies::fit::fit_spec`).
    pub estimator_named: bool,
    /// The truth, if `[truth]` was given.
    pub truth: Option<ValidatedTruth>,
    /// The grid.
    pub run: RunConfig,
    /// The generated input of a simulation, if `[input]` was given (model.md §12).
    pub input: Option<InputSignal>,
}

/// The validated `[truth]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidatedTruth {
    /// Initial data over `z = [x, θ]`.
    pub truth: Truth<Dyn>,
    /// The true parameter values, in the model's parameter order.
    pub parameters: Vec<f64>,
    /// How the parameters evolve.
    pub parameter_model: ParameterModel,
    /// The model the truth is simulated with when `[truth] parameters` gives a constant
    /// (a name with a value in `[parameters]`) another value than the filter's; `None`
    /// when it is the filter's model.
    pub model: Option<ExtendedModel>,
}

impl Validated {
    /// The simulation of `[truth]` with `seed`, as a [`Source`](crate::run::Source).
    pub fn simulation(&self, seed: u64) -> Result<Simulation> {
        let truth = self.truth.as_ref().ok_or_else(|| Error::Invalid {
            what: "truth".into(),
            message: "a simulation needs a [truth] table".into(),
        })?;
        // the simulator's delay history: min(d, K) + 1 states of N, within the same limit
        // as an estimator's memory
        let steps = self.run.horizon_steps()?;
        let n = self.run.substeps;
        let inner_steps = steps.saturating_mul(n);
        // the longest state delay sets the history (model.md §3, "Several delays")
        let dt_inner = self.run.dt / n as f64;
        let longest = self
            .model
            .state_delays()
            .into_iter()
            .map(|h| (h / dt_inner).round() as usize)
            .fold(self.run.delays.state, usize::max);
        let states = longest.min(inner_steps) as u128 + 1;
        let input = crate::estimators::input_history_bytes(
            &self.model,
            self.grid().integration(n)?,
            Some(inner_steps),
        )?;
        let bytes = states
            .saturating_mul(self.model.dim() as u128 * 8)
            .saturating_add(input);
        if bytes > self.run.max_memory as u128 {
            return Err(Error::Invalid {
                what: "truth (the simulator's delay history)".into(),
                message: format!(
                    "{states} states of {} entries and the input's dead-time history ({input} bytes) need {} bytes, above the limit of {} bytes (--max-memory, [run] max_memory)",
                    self.model.dim(),
                    Num(bytes as f64),
                    Num(self.run.max_memory as f64)
                ),
            });
        }
        let sim = runtime_simulator(
            truth.model.as_ref().unwrap_or(&self.model),
            &truth.truth,
            self.grid(),
            seed,
            Some(steps),
        )?;
        let simulation = Simulation::new(sim, self.model.dim(), self.model.obs_dim());
        match (&self.model.input, &self.input) {
            (None, _) => Ok(simulation),
            (Some(i), Some(signal)) => {
                let u = signal.series(&self.grid(), steps + 1, i.inputs)?;
                simulation.with_input(i.inputs, u)
            }
            (Some(_), None) => Err(Error::Invalid {
                what: "input".into(),
                message: "the model has an input term (bu, bu_delay or du): a simulation needs the input it is driven with, an [input] table in the scenario (kind = \"step\", \"pulses\", \"prbs\" or \"sines\", model.md §12); a measured input goes with its record, as the columns u1..uL that `filter` and `fit` read".into(),
            }),
        }
    }

    /// An estimator of the extended model with the scenario's prior, on the scenario's grid.
    pub fn estimator(&self, spec: EstimatorSpec) -> Result<Box<dyn RuntimeFilter>> {
        self.estimator_on(spec, self.grid())
    }

    /// The step a delay is counted in on a record of spacing `dt`: the integration grid's,
    /// `dt / substeps` (model.md §4, "The integration grid"), so that a state delay or a
    /// candidate of `fit --delay` may lie between samples.
    pub fn delay_step(&self, dt: f64) -> f64 {
        dt / self.model.substeps.max(1) as f64
    }

    /// The scenario's grid `t0 + k dt`.
    pub fn grid(&self) -> Grid {
        self.run.grid
    }

    /// The same on the grid `t0 + k dt` of a record.
    pub fn estimator_on(&self, spec: EstimatorSpec, grid: Grid) -> Result<Box<dyn RuntimeFilter>> {
        runtime_estimator(&self.model, &self.prior, grid, spec)
    }
}

impl Record {
    /// The record a simulation of `v`'s `[truth]` with `seed` makes: every sample
    /// `y_0 .. y_K` of its grid (what `tdfilter simulate` writes and `fit` then reads).
    pub fn simulated(v: &Validated, seed: u64) -> Result<Self> {
        let mut rec = Self::recording(v.grid(), v.model.dim(), v.model.obs_dim(), false);
        let steps = v.run.horizon_steps()?;
        crate::run::run::<_, _, Error>(&mut v.simulation(seed)?, &mut [], steps, &mut rec)?;
        rec.finish(v.run.t0, v.run.dt)
    }
}
