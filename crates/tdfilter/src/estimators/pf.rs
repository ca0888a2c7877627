//! The bootstrap particle filter with per-particle delay history.

use super::psd_factor;
use crate::error::{Error, Result};
use crate::model::{Alloc, Coefficients, DelayModel, Frame, MatrixOf, VectorOf, spd_inverse};
use crate::model::{Grid, Prior};
use nalgebra::{DefaultAllocator, Dim, U1};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Bootstrap particle filter for the delay system (model.md §4 model, the filter's noise).
///
/// Each particle carries its delay history in a ring of `d+1` steps holding only the
/// components of `z(t-h)` that the drift reads (columns of `a1d`, the delayed index of
/// `a2`). A step weights the particles by the likelihood of `y_k` (noise `R/dt`),
/// resamples systematically when the effective sample size falls below half the
/// particle count, and propagates them by Euler–Maruyama.
///
/// **Determinism.** Particle slot `i` owns the random stream `i` of a ChaCha8 generator
/// keyed by the seed, and resampling draws its single uniform from a separate stream, so
/// the result is the same bit for bit whatever the number of threads. With the
/// `parallel` feature the propagation runs on rayon.
///
/// Cost per step `O(P (N² + |D|))` plus `O(P d |D|)` per resampling (history copies),
/// memory `O(P d |D|)`, `P` particles, `|D|` delayed components read.
#[derive(Debug, Clone)]
pub struct ParticleFilter<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The known input (model.md §12): `c0` and `A0` of the frame, step by step.
    input: Option<crate::model::KnownInput<D, O>>,
    model: DelayModel<D, O>,
    frame: Frame<D, O>,
    grid: Grid,
    /// Slots of each particle's history ring: `d + 1`, or `K + 1` for a run of `K < d`
    /// steps (then every delayed value read is the initial function's, each slot read once
    /// before it is overwritten, so the shorter ring gives the same numbers).
    ring: usize,
    /// Each delayed term's delay in steps: the first, then the further ones (model.md §3,
    /// "Several delays").
    lags: Vec<usize>,
    /// The most steps this filter takes (`K` when built for a run, else unbounded).
    max_steps: usize,
    k: usize,
    delayed: Vec<usize>,
    z: Vec<VectorOf<D>>,
    /// `[particle][slot][component]`, flat.
    hist: Vec<f64>,
    hist_next: Vec<f64>,
    z_next: Vec<VectorOf<D>>,
    logw: Vec<f64>,
    rngs: Vec<ChaCha8Rng>,
    resampler: ChaCha8Rng,
    r_dt_inv: MatrixOf<O, O>,
    mean: VectorOf<D>,
    cov: MatrixOf<D, D>,
    /// The estimate of the log-likelihood of the samples consumed so far (model.md §9).
    loglik: f64,
    resamplings: usize,
}

impl<D: Dim, O: Dim> ParticleFilter<D, O>
where
    DefaultAllocator: Alloc<D, O>,
    VectorOf<D>: Send + Sync,
    MatrixOf<D, D>: Sync,
    DelayModel<D, O>: Sync,
    Frame<D, O>: Sync,
{
    /// `particles` particles drawn from the prior (see the module docs), seeded with `seed`.
    pub fn new(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        particles: usize,
        seed: u64,
    ) -> Result<Self> {
        Self::with_horizon(model, prior, grid, particles, seed, None)
    }

    /// As [`ParticleFilter::new`], for a run of at most `horizon` steps when one is given:
    /// the histories then hold `min(d, horizon) + 1` steps (a run shorter than its delay
    /// reads only the initial function), and a step beyond the horizon is an error.
    pub fn with_horizon(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        particles: usize,
        seed: u64,
        horizon: Option<usize>,
    ) -> Result<Self> {
        super::EstimatorOption::Particles.check(particles)?;
        let (t0, dt) = (grid.t0(), grid.dt());
        let (nd, _) = model.dims();
        prior.check_dim(nd.value())?;
        let d = grid.delay_steps(model.delay())?;
        // every delay's steps: the first, then the further ones (model.md §3)
        let mut lags = vec![d];
        for term in model.extra_delays() {
            lags.push(grid.delay_steps(term.delay)?);
        }
        let longest = lags.iter().copied().fold(d, usize::max);
        let frame = Frame::new(&model, t0)?;
        let delayed = model.delayed_components(t0);
        let max_steps = horizon.unwrap_or(usize::MAX);
        let l = longest.min(max_steps) + 1;
        let width = l * delayed.len();
        let base = ChaCha8Rng::seed_from_u64(seed);
        let rngs: Vec<ChaCha8Rng> = (0..particles)
            .map(|i| {
                let mut r = base.clone();
                r.set_stream(i as u64 + 1);
                r
            })
            .collect();
        let mut resampler = base;
        resampler.set_stream(0);
        let chol = psd_factor(prior.p0(), "filter.p0")?;
        let offset = prior.m_hist() - prior.m0();
        // The independent start draws (z(t0), φ) from their joint law (model.md §2).
        let joint = if prior.start() == crate::model::Start::Independent {
            let law = prior.initial_law()?;
            Some(psd_factor(&law, "filter.cross_covariance0")?)
        } else {
            None
        };
        let n = nd.value();
        let mut z = Vec::with_capacity(particles);
        let mut hist = crate::ring::try_zeros(
            particles.saturating_mul(width),
            "the particle filter's delay histories",
        )?;
        let mut init = ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
        for i in 0..particles {
            let (z0, h0) = match &joint {
                None => {
                    let xi =
                        VectorOf::<D>::from_fn_generic(nd, U1, |_, _| init.sample(StandardNormal));
                    let z0 = prior.m0() + &chol * xi;
                    let h0 = &z0 + &offset;
                    (z0, h0)
                }
                Some(l) => {
                    let xi = nalgebra::DVector::<f64>::from_fn(2 * n, |_, _| {
                        init.sample(StandardNormal)
                    });
                    let draw = l * xi;
                    (
                        VectorOf::<D>::from_fn_generic(nd, U1, |i, _| prior.m0()[i] + draw[i]),
                        VectorOf::<D>::from_fn_generic(nd, U1, |i, _| {
                            prior.m_hist()[i] + draw[n + i]
                        }),
                    )
                }
            };
            let row = &mut hist[i * width..(i + 1) * width];
            for slot in 0..l {
                for (c, &comp) in delayed.iter().enumerate() {
                    // slot 0 = step 0 (z0); the others hold steps -1 .. -d (the initial function)
                    row[slot * delayed.len() + c] = if slot == 0 { z0[comp] } else { h0[comp] };
                }
            }
            z.push(z0);
        }
        let b = model.coefficients().obs_b(t0);
        let r_dt_inv = spd_inverse(&b * b.transpose() / dt, "R/dt")?;
        let input = model.known_input(&frame, &grid, horizon)?;
        let mut pf = Self {
            input,
            model,
            frame,
            grid,
            ring: l,
            lags,
            max_steps,
            k: 0,
            delayed,
            z_next: z.clone(),
            z,
            hist_next: hist.clone(),
            hist,
            logw: vec![0.0; particles],
            rngs,
            resampler,
            r_dt_inv,
            mean: VectorOf::<D>::zeros_generic(nd, U1),
            cov: MatrixOf::<D, D>::zeros_generic(nd, nd),
            loglik: 0.0,
            resamplings: 0,
        };
        pf.moments();
        Ok(pf)
    }

    /// How many times the filter resampled so far.
    pub fn resamplings(&self) -> usize {
        self.resamplings
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        8 * (self.hist.len() + self.hist_next.len() + self.logw.len())
            + (self.z.len() + self.z_next.len()) * 8 * self.mean.len()
            + self.rngs.len() * std::mem::size_of::<ChaCha8Rng>()
    }

    fn weights(&self) -> Vec<f64> {
        let max = self.logw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = self.logw.iter().map(|l| (l - max).exp()).collect();
        let sum: f64 = w.iter().sum();
        w.into_iter().map(|v| v / sum).collect()
    }

    fn moments(&mut self) {
        let w = self.weights();
        let nd = self.mean.shape_generic().0;
        let mean = self
            .z
            .iter()
            .zip(&w)
            .fold(VectorOf::<D>::zeros_generic(nd, U1), |acc, (z, w)| {
                acc + z * *w
            });
        let cov =
            self.z
                .iter()
                .zip(&w)
                .fold(MatrixOf::<D, D>::zeros_generic(nd, nd), |acc, (z, w)| {
                    let e = z - &mean;
                    acc + &e * e.transpose() * *w
                });
        self.mean = mean;
        self.cov = cov;
    }

    /// Give the known input `u_k` of the next step (model.md §12).
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        match &mut self.input {
            Some(input) => input.apply(u, &mut self.frame),
            None => Err(crate::estimators::no_input()),
        }
    }

    /// Consume `y_k`: weight, resample if needed, propagate to `k+1`.
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<()> {
        if let Some(input) = &mut self.input {
            input.take(self.k)?;
        }
        let (k, t, dt) = (self.k, self.grid.time(self.k), self.grid.dt());
        if k >= self.max_steps {
            return Err(Error::Invalid {
                what: "particle filter".into(),
                message: format!(
                    "built for a run of {} steps, asked for step {k}",
                    self.max_steps
                ),
            });
        }
        let f = &self.frame;
        let before = log_sum_exp(&self.logw);
        // Missing components (model.md §10): weights from the observed ones, whose
        // precision is `E = (R_OO/dt)⁻¹` embedded with zeros (the sample's NaN set to zero).
        let restricted;
        let (y, r_dt_inv) = if crate::estimators::is_complete(y.as_slice()) {
            (y, &self.r_dt_inv)
        } else {
            let b = self.model.coefficients().obs_b(t);
            let r_dt = &b * b.transpose() / dt;
            restricted = (
                crate::estimators::filled(y.shape_generic().0, y.as_slice()),
                crate::estimators::observed_inverse(&r_dt, |i| !y[i].is_nan(), "R/dt")?,
            );
            (&restricted.0, &restricted.1)
        };
        for (lw, z) in self.logw.iter_mut().zip(&self.z) {
            let nu = y - &f.obs_a0 - &f.obs_a * z;
            *lw -= 0.5 * (nu.transpose() * r_dt_inv * &nu)[(0, 0)];
        }
        // The particle estimate of p(y_k | y_0..y_{k-1}) against the no-signal model.
        self.loglik +=
            log_sum_exp(&self.logw) - before + 0.5 * (y.transpose() * r_dt_inv * y)[(0, 0)];
        let w = self.weights();
        if w.iter().any(|v| !v.is_finite()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "the particle weights are not finite",
            });
        }
        let ess = 1.0 / w.iter().map(|v| v * v).sum::<f64>();
        let p = self.z.len();
        let width = self.ring * self.delayed.len();
        if ess < 0.5 * p as f64 {
            // Systematic resampling: one uniform, P evenly spaced pointers.
            let u0: f64 = self.resampler.random::<f64>() / p as f64;
            let mut cum = 0.0;
            let mut j = 0;
            for i in 0..p {
                let target = u0 + i as f64 / p as f64;
                while j + 1 < p && cum + w[j] < target {
                    cum += w[j];
                    j += 1;
                }
                self.z_next[i].copy_from(&self.z[j]);
                self.hist_next[i * width..(i + 1) * width]
                    .copy_from_slice(&self.hist[j * width..(j + 1) * width]);
            }
            std::mem::swap(&mut self.z, &mut self.z_next);
            std::mem::swap(&mut self.hist, &mut self.hist_next);
            self.logw.iter_mut().for_each(|l| *l = 0.0);
            self.resamplings += 1;
        }

        // Propagate every particle: z += f(z, z_{k-d}, ..) dt + G ΔW, then store z_{k+1} in
        // its ring.
        let l = self.ring;
        // slot s holds the latest z_j with j ≡ s (mod l); the slot of z_{k-d_i} (a delay
        // the ring is too short for reads the initial function, held in the next slot),
        // and the next slot, overwritten by z_{k+1} once everything has been read
        let slot_of = |d: usize| if d < l { (k + l - d) % l } else { (k + 1) % l };
        let (slot_delayed, slot_next) = (slot_of(self.lags[0]), (k + 1) % l);
        let model = &self.model;
        let g = model.coefficients().g(t);
        let delayed = &self.delayed;
        let lags = &self.lags;
        let sqrt_dt = dt.sqrt();
        let nd = self.mean.shape_generic().0;
        let propagate = |z: &mut VectorOf<D>, hist: &mut [f64], rng: &mut ChaCha8Rng| {
            let mut zd = VectorOf::<D>::zeros_generic(nd, U1);
            for (c, &comp) in delayed.iter().enumerate() {
                zd[comp] = hist[slot_delayed * delayed.len() + c];
            }
            let noise = VectorOf::<D>::from_fn_generic(nd, U1, |_, _| {
                rng.sample::<f64, _>(StandardNormal) * sqrt_dt
            });
            let mut fz = model.drift(f, z, &zd);
            for (i, &d) in lags.iter().enumerate().skip(1) {
                let slot = slot_of(d);
                for (c, &comp) in delayed.iter().enumerate() {
                    zd[comp] = hist[slot * delayed.len() + c];
                }
                model.add_extra_term(i - 1, &mut fz, z, &zd);
            }
            *z += fz * dt + &g * noise;
            for (c, &comp) in delayed.iter().enumerate() {
                hist[slot_next * delayed.len() + c] = z[comp];
            }
        };
        propagate_all(
            &mut self.z,
            &mut self.hist,
            width,
            &mut self.rngs,
            propagate,
        );
        if self.z.iter().any(|z| z.iter().any(|v| !v.is_finite())) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "a particle is not finite",
            });
        }
        self.k += 1;
        self.moments();
        Ok(())
    }
}

/// Apply `f` to every particle with its history slice (`width` values) and its generator.
#[cfg(feature = "parallel")]
fn propagate_all<V: Send, F>(
    z: &mut [V],
    hist: &mut [f64],
    width: usize,
    rngs: &mut [ChaCha8Rng],
    f: F,
) where
    F: Fn(&mut V, &mut [f64], &mut ChaCha8Rng) + Sync + Send,
{
    use rayon::prelude::*;
    if width == 0 {
        z.par_iter_mut()
            .zip(rngs.par_iter_mut())
            .for_each(|(z, r)| f(z, &mut [], r));
    } else {
        z.par_iter_mut()
            .zip(hist.par_chunks_mut(width))
            .zip(rngs.par_iter_mut())
            .for_each(|((z, h), r)| f(z, h, r));
    }
}

/// Apply `f` to every particle with its history slice (`width` values) and its generator.
#[cfg(not(feature = "parallel"))]
fn propagate_all<V, F>(z: &mut [V], hist: &mut [f64], width: usize, rngs: &mut [ChaCha8Rng], f: F)
where
    F: Fn(&mut V, &mut [f64], &mut ChaCha8Rng),
{
    if width == 0 {
        z.iter_mut()
            .zip(rngs.iter_mut())
            .for_each(|(z, r)| f(z, &mut [], r));
    } else {
        z.iter_mut()
            .zip(hist.chunks_mut(width))
            .zip(rngs.iter_mut())
            .for_each(|((z, h), r)| f(z, h, r));
    }
}

/// `log Σ exp(v)`, shifted by the maximum.
fn log_sum_exp(v: &[f64]) -> f64 {
    let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    max + v.iter().map(|x| (x - max).exp()).sum::<f64>().ln()
}

impl<D: Dim, O: Dim> ParticleFilter<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// No burn-in: the diffuse start is the `ekf`'s (model.md §2, "The start").
    pub fn loglik_burn_rows(&self) -> usize {
        0
    }
}

super::runtime::reference_estimator!(ParticleFilter { mean: mean, cov: cov },
    VectorOf<D>,
    MatrixOf<D, D>,
    DelayModel<D, O>,
    crate::model::Frame<D, O>
);

/// The `pf`'s [`Descriptor`](super::Descriptor).
pub(crate) struct PfDescriptor;

/// The one [`PfDescriptor`].
pub(crate) const DESCRIPTOR: PfDescriptor = PfDescriptor;

impl super::Descriptor for PfDescriptor {
    fn options(&self) -> &'static [super::EstimatorOption] {
        &[super::EstimatorOption::Particles]
    }

    fn likelihood(&self) -> super::Likelihood {
        super::Likelihood::MonteCarlo
    }

    /// Its particles step on rayon's pool.
    fn uses_threads(&self) -> bool {
        cfg!(feature = "parallel")
    }

    fn supports(&self) -> super::Supports {
        super::Supports {
            every_start: false,
            names_in_a: true,
            exact_transition: super::ExactBetweenSamples::Never,
            several_delays: true,
        }
    }

    /// Per particle: its state and the delayed components' history (twice: the particles
    /// and their resampled copy), and a fixed overhead.
    fn memory_bytes(&self, spec: &super::EstimatorSpec, s: super::Sizes) -> u128 {
        let (n, d, r) = (s.n as u128, spec.history(s.d as u128), s.r as u128);
        let p = spec.particles() as u128;
        p.saturating_mul((d + 1).saturating_mul(r) * 2 + 2 * n)
            .saturating_mul(8)
            .saturating_add(p * 256)
    }

    /// Particles.
    fn work_per_step(&self, spec: &super::EstimatorSpec, _: super::Sizes) -> f64 {
        spec.particles() as f64
    }

    fn build(&self, b: &super::Build<'_>) -> Result<Box<dyn super::RuntimeFilter>> {
        super::runtime::build_in_dims!(
            b,
            ParticleFilter,
            |model, prior, b| {
                let spec = &b.spec;
                ParticleFilter::with_horizon(
                    model,
                    &prior,
                    b.grid,
                    spec.particles(),
                    spec.seed,
                    spec.horizon,
                )?
            },
            VectorOf<D>,
            MatrixOf<D, D>,
            DelayModel<D, O>,
            Frame<D, O>,
        )
    }
}
