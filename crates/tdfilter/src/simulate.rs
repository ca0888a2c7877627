//! Ground truth: Euler–Maruyama for the stochastic delay system (model.md §4).
//!
//! ```text
//! y_k     = A0 + A z_k + B ξ_k / sqrt(dt)                      ξ_k ~ N(0, I_M)
//! z_{k+1} = z_k + f(z_k, z_{k-d}) dt + diag(s) G ΔW_k          ΔW_k ~ N(0, dt I_N)
//! ```
//!
//! with `z_{k-d}` taken from the initial function `φ` on `[t0-h, t0)` while `k < d`,
//! and `f` the drift of eq. (1) ([`DelayModel::drift`], the same code the filter uses).
//! The row scale `s` switches noise off in chosen rows: the paper's simulation holds
//! the unknown parameters constant (`s = 0` on their rows); the option "wiener" lets
//! them move with the filter's model.
//!
//! Random numbers come from a [`ChaCha8Rng`] seeded with [`SeedableRng::seed_from_u64`]
//! and [`StandardNormal`] from `rand_distr` (which, without its `std_math` feature,
//! computes with `libm` on every platform): the same seed gives the same run bit for
//! bit natively and in wasm. Per step the draws are, in order: the `M` observation
//! normals, then one normal for each column of `G` that is not identically zero.

use crate::error::{Error, Result};
use crate::filter::{Grid, all_finite};
use crate::history::Ring;
use crate::model::{Coefficients, Constant, DelayModel, Frame, Matrix, Vector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The true initial data of a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth<const N: usize> {
    /// `z(t0)`.
    pub z0: Vector<N>,
    /// The initial function `φ(s)` on `[t0-h, t0)` (constant).
    pub z_hist: Vector<N>,
    /// Row scale of the state noise: `1` where `G dW` drives the row, `0` to hold it.
    pub noise_rows: Vector<N>,
}

/// One simulated sample: the true state `z_k` and the observation sample `y_k` at `t_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const N: usize, const M: usize> {
    /// Step index.
    pub k: usize,
    /// Time `t_k`.
    pub t: f64,
    /// True state `z_k`.
    pub z: Vector<N>,
    /// Observation sample `y_k` for `[t_k, t_k + dt)`.
    pub y: Vector<M>,
}

/// The Euler–Maruyama simulator of the delay system.
#[derive(Debug, Clone)]
pub struct Simulator<const N: usize, const M: usize, C = Constant<N, M>> {
    model: DelayModel<N, M, C>,
    frame: Frame<N, M>,
    g: Matrix<N, N>,
    active: [bool; N],
    constant: bool,
    grid: Grid,
    noise_rows: Vector<N>,
    k: usize,
    z: Vector<N>,
    history: Ring<Vector<N>>,
    rng: ChaCha8Rng,
}

impl<const N: usize, const M: usize, C: Coefficients<N, M>> Simulator<N, M, C> {
    /// A simulator on the grid `t_k = t0 + k dt`, seeded with `seed`.
    pub fn new(
        model: DelayModel<N, M, C>,
        truth: &Truth<N>,
        t0: f64,
        dt: f64,
        seed: u64,
    ) -> Result<Self> {
        validate_truth(truth)?;
        let grid = Grid::new(t0, dt, model.delay())?;
        let frame = Frame::new(&model, t0)?;
        let constant = model.coefficients().is_constant();
        let history = Ring::new(grid.d + 1, truth.z_hist);
        let mut sim = Self {
            model,
            frame,
            g: Matrix::zeros(),
            active: [false; N],
            constant,
            grid,
            noise_rows: truth.noise_rows,
            k: 0,
            z: truth.z0,
            history,
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        sim.reset(truth, seed);
        Ok(sim)
    }

    /// Start again at step 0 from `truth` with a new `seed`, reusing all storage (no
    /// allocation): afterwards the simulator is exactly as [`Simulator::new`] would build
    /// it with the same model and grid.
    pub fn restart(&mut self, truth: &Truth<N>, seed: u64) -> Result<()> {
        validate_truth(truth)?;
        self.reset(truth, seed);
        Ok(())
    }

    /// The step-0 state of a (validated) `truth` and `seed`. The frame is not touched:
    /// constant coefficients keep theirs, time-varying ones recompute it every step.
    fn reset(&mut self, truth: &Truth<N>, seed: u64) {
        self.history.refill(truth.z_hist, self.grid.d);
        self.history.push(truth.z0);
        self.noise_rows = truth.noise_rows;
        self.k = 0;
        self.z = truth.z0;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.set_noise(self.grid.t0);
    }

    fn set_noise(&mut self, t: f64) {
        self.g = Matrix::from_diagonal(&self.noise_rows) * self.model.coefficients().g(t);
        for (c, active) in self.active.iter_mut().enumerate() {
            *active = self.g.column(c).iter().any(|v| *v != 0.0);
        }
    }

    /// The current step index `k`.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The current true state `z_k`.
    pub fn z(&self) -> &Vector<N> {
        &self.z
    }

    /// Draw the observation sample `y_k`, return `(t_k, z_k, y_k)`, and advance to `k+1`.
    #[inline]
    pub fn step(&mut self) -> Result<Sample<N, M>> {
        let (k, t, dt) = (self.k, self.grid.time(self.k), self.grid.dt);
        if !self.constant {
            self.frame = Frame::new(&self.model, t)
                .map_err(|_| Error::ObservationNoiseSingular { step: k, time: t })?;
            self.set_noise(t);
        }
        let frame = &self.frame;
        let mut xi = Vector::<M>::zeros();
        for v in xi.iter_mut() {
            *v = self.rng.sample(StandardNormal);
        }
        let b = self.model.coefficients().obs_b(t);
        let y = frame.obs_a0 + frame.obs_a * self.z + b * xi / dt.sqrt();
        if !all_finite(y.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "y",
            });
        }

        let missing = || Error::Invalid {
            what: "history".into(),
            message: format!("too short at step {k}"),
        };
        let zd = self.history.lag(self.grid.d).ok_or_else(missing)?;
        let mut z_next = self.z + self.model.drift(frame, &self.z, zd) * dt;
        let sqrt_dt = dt.sqrt();
        for c in 0..N {
            if self.active[c] {
                let w: f64 = self.rng.sample(StandardNormal);
                z_next += self.g.column(c) * (w * sqrt_dt);
            }
        }
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "x",
            });
        }
        let sample = Sample { k, t, z: self.z, y };
        self.z = z_next;
        self.history.push(z_next);
        self.k += 1;
        Ok(sample)
    }
}

fn validate_truth<const N: usize>(truth: &Truth<N>) -> Result<()> {
    crate::validate::finite("truth.x0", truth.z0.as_slice(), N)?;
    crate::validate::finite("truth.history", truth.z_hist.as_slice(), N)?;
    crate::validate::finite("truth noise rows", truth.noise_rows.as_slice(), N)
}
