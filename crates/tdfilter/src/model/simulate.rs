//! Ground truth: Euler–Maruyama for the stochastic delay system (model.md §4).
//!
//! ```text
//! y_k     = A0 + A z_k + B ξ_k / sqrt(dt)                      ξ_k ~ N(0, I_M)
//! z_{k+1} = z_k + f(z_k, z_{k-d}) dt + diag(s) G ΔW_k          ΔW_k ~ N(0, dt I_N)
//! ```
//!
//! with `z_{k-d}` taken from the initial function `φ` on `[t0-h, t0)` while `k < d`,
//! and `f` the drift of eq. (1) (`DelayModel::drift`, the same code the filter uses;
//! with several delays each term reads its own lag, model.md §3 "Several delays").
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
use crate::model::Grid;
use crate::model::{
    Alloc, Coefficients, ConstantCoefficients, DelayModel, Frame, MatrixOf, VectorOf,
};
use crate::ring::Ring;
use crate::validate::all_finite;
use nalgebra::{DefaultAllocator, Dim, U1, allocator::Allocator};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The true initial data of a simulation, over the (extended) state `z`.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    z0: VectorOf<D>,
    z_hist: VectorOf<D>,
    noise_rows: VectorOf<D>,
}

impl<D: Dim> Truth<D>
where
    DefaultAllocator: Allocator<D>,
{
    /// `z(t0) = z0`, the initial function `φ(s) = z_hist` on `[t0-h, t0)` (constant), and
    /// the row scale of the state noise (`1` where `G dW` drives the row, `0` to hold it,
    /// as the paper's simulation holds the parameters: see
    /// [`ExtendedModel::noise_rows`](crate::ExtendedModel::noise_rows)). Every number must be finite.
    pub fn new(z0: VectorOf<D>, z_hist: VectorOf<D>, noise_rows: VectorOf<D>) -> Result<Self> {
        let n = z0.len();
        for (what, v) in [
            ("truth.x0", &z0),
            ("truth.history", &z_hist),
            ("truth noise rows", &noise_rows),
        ] {
            if v.len() != n {
                return Err(Error::Length {
                    what: what.into(),
                    expected: n,
                    found: v.len(),
                });
            }
            crate::validate::finite(what, v.as_slice(), n)?;
        }
        Ok(Self {
            z0,
            z_hist,
            noise_rows,
        })
    }

    /// `z(t0)`.
    pub fn z0(&self) -> &VectorOf<D> {
        &self.z0
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.z0.len()
    }

    /// The same truth in dimension `E` (a change of storage; only the dimension is checked).
    pub fn to_dim<E: Dim>(&self, e: E) -> Result<Truth<E>>
    where
        DefaultAllocator: Allocator<E>,
    {
        if e.value() != self.dim() {
            return Err(Error::Length {
                what: "truth (its dimension against the model's N)".into(),
                expected: e.value(),
                found: self.dim(),
            });
        }
        let v = |x: &VectorOf<D>| VectorOf::<E>::from_column_slice_generic(e, U1, x.as_slice());
        Ok(Truth {
            z0: v(&self.z0),
            z_hist: v(&self.z_hist),
            noise_rows: v(&self.noise_rows),
        })
    }
}

/// One simulated sample: the true state `z_k` and the observation sample `y_k` at `t_k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// Step index.
    pub k: usize,
    /// Time `t_k`.
    pub t: f64,
    /// True state `z_k`.
    pub z: VectorOf<D>,
    /// Observation sample `y_k` for `[t_k, t_k + dt)`.
    pub y: VectorOf<O>,
}

/// Fixed-size samples are plain values.
impl<const N: usize, const M: usize> Copy for Sample<nalgebra::Const<N>, nalgebra::Const<M>> {}

/// The Euler–Maruyama simulator of the delay system.
#[derive(Debug, Clone)]
pub struct Simulator<D: Dim, O: Dim, C = ConstantCoefficients<D, O>>
where
    DefaultAllocator: Alloc<D, O>,
{
    model: DelayModel<D, O, C>,
    frame: Frame<D, O>,
    g: MatrixOf<D, D>,
    active: Vec<bool>,
    constant: bool,
    grid: Grid,
    d: usize,
    noise_rows: VectorOf<D>,
    k: usize,
    z: VectorOf<D>,
    history: Ring<VectorOf<D>>,
    /// The initial function `φ`: `z_{k-d}` while `k < d`.
    z_hist: VectorOf<D>,
    /// The further state delays in steps, and scratch for their `z(t_k - h_i)` (model.md
    /// §3, "Several delays").
    extra_d: Vec<usize>,
    extra_zd: Vec<VectorOf<D>>,
    rng: ChaCha8Rng,
    /// The known input (model.md §12): `c0` and `A0` of the frame, step by step.
    input: Option<super::KnownInput<D, O>>,
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> Simulator<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// A simulator on `grid`, seeded with `seed`; `truth` may be of any storage (`Const`
    /// or `Dyn`) of the model's dimension.
    pub fn new<E: Dim>(
        model: DelayModel<D, O, C>,
        truth: &Truth<E>,
        grid: Grid,
        seed: u64,
    ) -> Result<Self>
    where
        DefaultAllocator: Allocator<E>,
    {
        Self::with_horizon(model, truth, grid, seed, None)
    }

    /// As [`Simulator::new`], for a run of at most `horizon` steps when one is given (the
    /// history then holds `min(d, horizon) + 1` states).
    pub fn with_horizon<E: Dim>(
        model: DelayModel<D, O, C>,
        truth: &Truth<E>,
        grid: Grid,
        seed: u64,
        horizon: Option<usize>,
    ) -> Result<Self>
    where
        DefaultAllocator: Allocator<E>,
    {
        let (nd, _) = model.dims();
        let truth = truth.to_dim(nd)?;
        let d = grid.delay_steps(model.delay())?;
        let extra_d = model
            .extra_delays()
            .iter()
            .map(|t| grid.delay_steps(t.delay))
            .collect::<Result<Vec<usize>>>()?;
        let longest = extra_d.iter().copied().fold(d, usize::max);
        let frame = Frame::new(&model, grid.t0())?;
        let constant = model.coefficients().is_constant();
        let input = match model.input() {
            Some(_) if !constant => {
                return Err(Error::Invalid {
                    what: "input".into(),
                    message: "a known input needs constant coefficients (it is their c0(t), A0(t))"
                        .into(),
                });
            }
            _ => model.known_input(&frame, &grid, horizon)?,
        };
        let capacity = longest.min(horizon.unwrap_or(usize::MAX)).saturating_add(1);
        let history = Ring::try_new(
            capacity,
            truth.z_hist.clone(),
            "the simulator's delay history",
        )?;
        let mut sim = Self {
            model,
            frame,
            g: MatrixOf::<D, D>::zeros_generic(nd, nd),
            active: vec![false; nd.value()],
            constant,
            grid,
            d,
            noise_rows: truth.noise_rows.clone(),
            k: 0,
            z: truth.z0.clone(),
            history,
            z_hist: truth.z_hist.clone(),
            extra_zd: vec![truth.z_hist.clone(); extra_d.len()],
            extra_d,
            rng: ChaCha8Rng::seed_from_u64(seed),
            input,
        };
        sim.reset(&truth, seed);
        Ok(sim)
    }

    /// Start again at step 0 from `truth` with a new `seed`, reusing all storage (no
    /// allocation): afterwards the simulator is exactly as [`Simulator::new`] would build
    /// it with the same model and grid.
    pub fn restart(&mut self, truth: &Truth<D>, seed: u64) -> Result<()> {
        if truth.dim() != self.z.len() {
            return Err(Error::Length {
                what: "truth (its dimension against the model's N)".into(),
                expected: self.z.len(),
                found: truth.dim(),
            });
        }
        self.reset(truth, seed);
        Ok(())
    }

    /// The step-0 state of a (validated) `truth` and `seed`. The frame is not touched:
    /// constant coefficients keep theirs, time-varying ones recompute it every step.
    fn reset(&mut self, truth: &Truth<D>, seed: u64) {
        self.history.refill(&truth.z_hist, 0);
        self.history.push(&truth.z0);
        self.z_hist.copy_from(&truth.z_hist);
        self.noise_rows.copy_from(&truth.noise_rows);
        self.k = 0;
        self.z.copy_from(&truth.z0);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        if let Some(input) = &mut self.input {
            input.restart(&mut self.frame);
        }
        self.set_noise(self.grid.t0());
    }

    /// Give the known input `u_k` of the next step (model.md §12): needed before every
    /// step of a model with an input.
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        match &mut self.input {
            Some(input) => input.apply(u, &mut self.frame),
            None => Err(crate::error::no_input()),
        }
    }

    /// The number of inputs `L` (0 without an input).
    pub fn inputs(&self) -> usize {
        self.input.as_ref().map_or(0, |i| i.inputs())
    }

    fn set_noise(&mut self, t: f64) {
        self.g = MatrixOf::<D, D>::from_diagonal(&self.noise_rows) * self.model.coefficients().g(t);
        for (c, active) in self.active.iter_mut().enumerate() {
            *active = self.g.column(c).iter().any(|v| *v != 0.0);
        }
    }

    /// The current step index `k`.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The model's dimensions `(N, M)`.
    pub fn model_dims(&self) -> (D, O) {
        self.model.dims()
    }

    /// The current true state `z_k`.
    pub fn z(&self) -> &VectorOf<D> {
        &self.z
    }

    /// Draw the observation sample `y_k`, return `(t_k, z_k, y_k)`, and advance to `k+1`.
    #[inline]
    pub fn step(&mut self) -> Result<Sample<D, O>> {
        let (k, t, dt) = (self.k, self.grid.time(self.k), self.grid.dt());
        if let Some(input) = &mut self.input {
            input.take(k)?;
        }
        if !self.constant {
            self.frame = Frame::new(&self.model, t)
                .map_err(|_| Error::ObservationNoiseSingular { step: k, time: t })?;
            self.set_noise(t);
        }
        let (nd, no) = self.model.dims();
        let frame = &self.frame;
        let mut xi = VectorOf::<O>::zeros_generic(no, U1);
        for v in xi.iter_mut() {
            *v = self.rng.sample(StandardNormal);
        }
        let b = self.model.coefficients().obs_b(t);
        let y = &frame.obs_a0 + &frame.obs_a * &self.z + b * xi / dt.sqrt();
        if !all_finite(y.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "y is not finite",
            });
        }

        let missing = || Error::Invalid {
            what: "history".into(),
            message: format!("too short at step {k}"),
        };
        let zd = if self.d > k {
            &self.z_hist
        } else {
            self.history.lag(self.d).ok_or_else(missing)?
        };
        let mut z_next = if self.extra_d.is_empty() {
            &self.z + self.model.drift(frame, &self.z, zd) * dt
        } else {
            for (out, &d) in self.extra_zd.iter_mut().zip(&self.extra_d) {
                out.copy_from(if d > k {
                    &self.z_hist
                } else {
                    self.history.lag(d).ok_or_else(missing)?
                });
            }
            let mut f = self.model.drift(frame, &self.z, zd);
            self.model.add_extra_drift(&mut f, &self.z, &self.extra_zd);
            &self.z + f * dt
        };
        let sqrt_dt = dt.sqrt();
        for c in 0..nd.value() {
            if self.active[c] {
                let w: f64 = self.rng.sample(StandardNormal);
                z_next += self.g.column(c) * (w * sqrt_dt);
            }
        }
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "x is not finite",
            });
        }
        let sample = Sample {
            k,
            t,
            z: self.z.clone(),
            y,
        };
        self.history.push(&z_next);
        self.z = z_next;
        self.k += 1;
        Ok(sample)
    }
}
