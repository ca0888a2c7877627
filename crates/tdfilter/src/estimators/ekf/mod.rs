//! The delay-augmented (extended) Kalman filter.

mod chandrasekhar;
mod full;
mod stationary;
mod steady_phase;

use chandrasekhar::Chandrasekhar;
use full::{add_aged_gain, transition};
use stationary::stationary_law;

use super::gaussian::{innovation_inverse, inverse_and_logdet, loglik_term};
use super::steady::Convergence;
use crate::error::{Error, Num, Result};
use crate::model::{Alloc, Coefficients, DelayModel, Frame, MatrixOf, VectorOf};
use crate::model::{Grid, Prior};
use crate::validate::all_finite;
use nalgebra::{DefaultAllocator, Dim};

/// Kalman filter of the augmented state `X_k = [z_k, z_{k-1}, .., z_{k-d}]` (model.md §8),
/// linearised at the estimate where `a2 != 0`.
///
/// Transition: `z_{k+1} = z_k + f(z_k, z_{k-d}) dt + G ΔW`, the rest of `X` shifts.
/// Linearised: `F0 = I + (a1 + a2 · z_{k-d}) dt` on `z_k`, `F1 = (a1d + a2 ∘ z_k) dt` on
/// `z_{k-d}`. Measurement: `y_k = A0 + A z_k + noise(R/dt)`.
///
/// **Structure exploited** (each exact, so the filter is the Kalman filter of the
/// discretised system, not an approximation of it):
///
/// * **Only what the drift reads is kept delayed.** The transition reads `z_{k-d}` only in
///   the `r` components that `a1d` or `a2` couple (the paper's example: `r = 1` of `N = 3`),
///   and the measurement reads `z_k` only, so `X = [z_k, w_{k-1}, .., w_{k-d}]` with `w` those
///   `r` components is closed: `N + r d` entries instead of `N (d + 1)`.
/// * **The shift is an index.** The `d` lagged blocks live in a ring of slots; a step
///   rewrites the rows of `z_k` and of the oldest slot (`O((N + r d) N (N + r))`) and
///   moves nothing.
/// * **One triangle.** The covariance is symmetric: only its lower triangle is stored,
///   packed by columns (`(N + r d)(N + r d + 1) / 2` doubles), and the measurement update
///   is the symmetric rank-`M` correction `Σ -= W Uᵀ` on it, column by column (contiguous,
///   vectorised), half the work of the full product.
///
/// For a **linear** model (no bilinear term: nothing unknown in the state) two more, each
/// exact up to rounding or to the stated tolerance (model.md §8, "Linear models: the
/// Chandrasekhar and steady-state phases"):
///
/// * **Chandrasekhar recursions** from the start: the prior's covariance has rank `N`, so
///   the change `Σ_{k+1} − Σ_k = L_k M_k L_kᵀ` has rank at most `3N` and the gain is
///   propagated through `L_k` (`(N + r d) x 3N`) in `O((N + r d) N M)` per step, the
///   triangle untouched;
/// * **the steady state**: once the gain has converged ([`super::STEADY_TOLERANCE`]) the
///   step updates and predicts the mean alone with the gain, the innovation covariance
///   and the covariance frozen (`O((N + r d) M)`).
///
/// A missing sample (a different measurement) returns to the full recursion: the
/// triangle is brought to the current step by replaying the covariance recursion (which
/// does not depend on the samples), and the steady state is entered again once the gain
/// has converged. [`DelayEkf::with_steady_state`] turns both off.
///
/// **Memory:** for the paper's example (`N = 3`, `r = 1`, `d = 5000`) 100 MB, for `d = 1000`
/// 4 MB.
#[derive(Debug, Clone)]
pub struct DelayEkf<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    model: DelayModel<D, O>,
    frame: Frame<D, O>,
    grid: Grid,
    d: usize,
    k: usize,
    /// The components of `z` that the drift reads delayed (`r` of them).
    delayed: Vec<usize>,
    /// The estimate of `z_k` (`z_{k|k-1}`).
    z: VectorOf<D>,
    /// The lagged means: slot `s` holds the delayed components of `z_j` for
    /// `j + offset ≡ s (mod d)`, `k - d <= j < k`.
    lags: Vec<f64>,
    /// The rotation of the slots (changed when the steady state ends, so that the frozen
    /// covariance keeps its layout and only the lagged means move).
    offset: usize,
    /// The lower triangle of `Cov(X_j)`, packed by columns, `j` = [`Phase::sigma_at`].
    sigma: Vec<f64>,
    /// `R / dt`.
    r_dt: MatrixOf<O, O>,
    /// `(R/dt)⁻¹` and `log det(R/dt)`: the no-signal model of the log-likelihood.
    r_dt_inv: MatrixOf<O, O>,
    r_dt_logdet: f64,
    /// The log-likelihood of the samples consumed so far (model.md §9).
    loglik: f64,
    /// Scratch: `U = Σ[:, z] Aᵀ` and `W = U S⁻¹` (`len x M`, column-major), and the new
    /// covariance rows of `z_{k+1}` (`N x len`, column-major).
    u: Vec<f64>,
    w: Vec<f64>,
    rows: Vec<f64>,
    /// The covariance of `z_k`.
    out_p: MatrixOf<D, D>,
    phase: Phase,
    /// `S_k⁻¹` and `log det S_k` of the current step in the Chandrasekhar phase; the frozen
    /// ones in the steady state.
    s_inv: MatrixOf<O, O>,
    s_logdet: f64,
    /// `S_k` in the Chandrasekhar phase.
    s: MatrixOf<O, O>,
    /// The linear model's `F0 = I + a1 dt` (or `e^{a1 dt}`, exact), and its reads of the
    /// lags with `F1_i = a1d_i dt` weighted.
    f0: MatrixOf<D, D>,
    reads: Vec<LagRead<D>>,
    /// Scratch of the full step: the reads with the step's linearisation.
    step_reads: Vec<LagRead<D>>,
    /// Scratch: `z(t_k - h_i)` of each delayed term (the first, then the further ones).
    zd: Vec<VectorOf<D>>,
    /// The state noise of a step: `Q dt`, or `Q_δ` of the exact transition.
    q_step: MatrixOf<D, D>,
    /// The exact transition between samples, where the model has one and the filter was
    /// built for it (model.md §4, "Exact between samples").
    exact: Option<crate::model::ExactTransition<D>>,
    chandrasekhar: Chandrasekhar,
    /// The gain `W` of the last full or Chandrasekhar step with the lags oldest first
    /// (`len x M`, column-major): `[z; w_{k-d}, .., w_{k-1}]`; frozen in the steady state.
    gain: Vec<f64>,
    convergence: Convergence,
    /// Observed components still to leave out of `ℓ` (the diffuse start's burn-in), and
    /// the rows left out so far.
    burn: usize,
    burned: usize,
    /// Whether the triangle starts at the stationary law (the Chandrasekhar start of
    /// rank `M`) rather than the constant initial function's (rank `N`).
    stationary_start: bool,
    /// The known input (model.md §12): `c0` and `A0` of the frame, step by step.
    input: Option<crate::model::KnownInput<D, O>>,
    /// The steps with nothing observed since the last sample (model.md §8: a periodic
    /// steady state repeats them).
    blind_run: usize,
    /// Samples fall every `every` steps, the steps between observing nothing (the
    /// integration grid's, model.md §4); 1 on a record's own grid.
    every: usize,
    /// `Cov(z)` at a sample's time and just after it, frozen with the gain of a periodic
    /// steady state (the one the integration grid reads at the sample times).
    p_sample: MatrixOf<D, D>,
    p_after: MatrixOf<D, D>,
}

/// A read of the lag ring by the transition (model.md §8, "Several delays"): `F1` on the
/// lagged block `age` steps back, `1 <= age <= d`. A delay of whole steps is one read of
/// weight 1; a delay between grid points two, of its neighbouring lags (model.md §4, "A
/// state delay between grid points"); several delays a read (or two) each.
#[derive(Debug, Clone)]
pub(super) struct LagRead<D: Dim>
where
    DefaultAllocator: nalgebra::allocator::Allocator<D, D>,
{
    /// Steps back, `1..=d`.
    pub(super) age: usize,
    /// The lag's weight in its term's `z(t - h_i)`.
    pub(super) weight: f64,
    /// The delayed term: 0 the first (`a1d`, `a2`), `i` the model's `extra_delays()[i - 1]`.
    pub(super) term: usize,
    /// `weight · F1_term`: the linear model's `a1d_i dt`, or the step's linearisation.
    pub(super) f1: MatrixOf<D, D>,
}

/// Where the recursion is (model.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Every step updates the triangle (a bilinear model, a missing sample, or turned off).
    Full,
    /// The gain through `L_k M_k L_kᵀ`; the triangle holds `Σ_0`.
    Chandrasekhar,
    /// The mean alone; the gain frozen from step `since`, the triangle holding `Σ_{sigma_at}`;
    /// samples every `period + 1` steps, the `period` between with nothing observed (the
    /// integration grid's, model.md §4; 0 when every step is a sample).
    Steady {
        since: usize,
        sigma_at: usize,
        period: usize,
    },
}

impl Phase {
    /// The step whose predicted covariance the triangle holds, if not the current one.
    fn sigma_at(self) -> Option<usize> {
        match self {
            Phase::Full => None,
            Phase::Chandrasekhar => Some(0),
            Phase::Steady { sigma_at, .. } => Some(sigma_at),
        }
    }
}

/// Where `(i, j)`, `i >= j`, of a symmetric `len x len` matrix is in its packed lower triangle.
#[inline(always)]
fn packed(len: usize, i: usize, j: usize) -> usize {
    let (i, j) = if i >= j { (i, j) } else { (j, i) };
    j * len - j * (j + 1) / 2 + i
}

/// The start of column `j` of the packed lower triangle (its entry `(j, j)` is at
/// `column_start(len, j) + j`).
#[inline(always)]
fn column_start(len: usize, j: usize) -> usize {
    j * len - j * (j + 1) / 2
}

impl<D: Dim, O: Dim> DelayEkf<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The augmented filter for `model` on `grid` (constant coefficients).
    pub fn new(model: DelayModel<D, O>, prior: &Prior<D>, grid: Grid) -> Result<Self> {
        Self::with_horizon(model, prior, grid, None)
    }

    /// As [`DelayEkf::new`], for a run of at most `horizon` steps when one is given: the
    /// known input's dead-time history then holds no more than the run (its augmented
    /// state always spans the whole delay, model.md §8).
    pub fn with_horizon(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        horizon: Option<usize>,
    ) -> Result<Self> {
        Self::with_transition(model, prior, grid, horizon, false)
    }

    /// As [`DelayEkf::with_horizon`], with the exact transition between samples when
    /// `exact` (model.md §4, "Exact between samples": for a linear model without a delayed
    /// state term, an error otherwise) instead of Euler's.
    pub fn with_transition(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        horizon: Option<usize>,
        exact: bool,
    ) -> Result<Self> {
        let (t0, dt) = (grid.t0(), grid.dt());
        let (nd, no) = model.dims();
        let (n, m) = (nd.value(), no.value());
        prior.check_dim(nd.value())?;
        // every delayed term's lags (whole steps: one read; between grid points: two)
        let mut ages: Vec<(usize, f64, usize)> = Vec::new();
        let delays =
            std::iter::once(model.delay()).chain(model.extra_delays().iter().map(|t| t.delay));
        for (term, h) in delays.enumerate() {
            ages.extend(
                grid.delay_steps(h)
                    .map(|d| vec![(d, 1.0)])?
                    .into_iter()
                    .map(|(age, weight)| (age, weight, term)),
            );
        }
        let d = ages.iter().map(|a| a.0).max().unwrap_or(0);
        if d == 0 {
            return Err(Error::Invalid {
                what: "ekf".into(),
                message: "the delay must be at least one step".into(),
            });
        }
        let frame = Frame::new(&model, t0)?;
        let delayed = model.delayed_components(t0);
        let r = delayed.len();
        let too_large = || Error::Invalid {
            what: "ekf".into(),
            message: format!("the augmented state ({n} + {r} x {d}) is too large"),
        };
        let len = r
            .checked_mul(d)
            .and_then(|x| x.checked_add(n))
            .ok_or_else(too_large)?;
        let tri = len
            .checked_mul(len + 1)
            .map(|x| x / 2)
            .filter(|&x| x as u64 <= 1 << 34)
            .ok_or_else(too_large)?;
        let mut sigma = crate::ring::try_zeros(tri, "the EKF's augmented covariance")?;
        // Every block is P0 restricted: z(t0) and the constant initial function share one
        // random offset (model.md §8); with the independent start the blocks between them
        // are Rtd's.
        let component = |i: usize| if i < n { i } else { delayed[(i - n) % r] };
        for j in 0..len {
            let start = column_start(len, j);
            for i in j..len {
                sigma[start + i] =
                    prior.initial_covariance((i >= n, component(i)), (j >= n, component(j)));
            }
        }
        let independent = prior.start() == crate::model::Start::Independent;
        let mut lags: Vec<f64> = (0..r * d).map(|i| prior.m_hist()[delayed[i % r]]).collect();
        let mut z = prior.m0().clone();
        let mut out_p = prior.p0().clone();
        let linear = model.is_linear();
        let exact = match exact {
            false => None,
            true if linear && r == 0 => {
                let (_, frac) = crate::model::dead_time_steps(model.delays().input, dt)?;
                Some(crate::model::ExactTransition::new(
                    &frame.a1, &frame.q, dt, frac,
                )?)
            }
            true => {
                return Err(Error::Invalid {
                    what: "ekf".into(),
                    message: "the exact transition needs a linear model without a delayed state term (model.md §4)".into(),
                });
            }
        };
        let (f0, q_step) = match &exact {
            Some(e) => (e.f.clone(), e.q.clone()),
            None => (
                MatrixOf::<D, D>::identity_generic(nd, nd) + &frame.a1 * dt,
                &frame.q * dt,
            ),
        };
        let reads: Vec<LagRead<D>> = ages
            .iter()
            .map(|&(age, weight, term)| {
                let a1d = match term {
                    0 => &frame.a1d,
                    t => &model.extra_delays()[t - 1].a1d,
                };
                let f1 = a1d * dt;
                LagRead {
                    age,
                    weight,
                    term,
                    f1: if weight == 1.0 { f1 } else { f1 * weight },
                }
            })
            .collect();
        let stationary = prior.start() == crate::model::Start::Stationary;
        if stationary {
            if !linear {
                return Err(Error::Invalid {
                    what: "filter.start".into(),
                    message: "the stationary start needs a linear model, nothing unknown in the state: fit the parameters as constants (tdfilter fit --fit NAME) or choose another start".into(),
                });
            }
            let a1d_sum = model
                .extra_delays()
                .iter()
                .fold(frame.a1d.clone(), |acc, t| acc + &t.a1d);
            let law = stationary_law(&frame, &f0, &reads, &a1d_sum, &delayed, len, &q_step)?;
            for j in 0..len {
                let start = column_start(len, j);
                for i in j..len {
                    sigma[start + i] = law.covariance[(i, j)];
                }
            }
            for (i, zi) in z.iter_mut().enumerate() {
                *zi = law.mean[i];
            }
            for (i, lag) in lags.iter_mut().enumerate() {
                *lag = law.mean[delayed[i % r]];
            }
            out_p = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| law.covariance[(i, j)]);
        }
        let b = model.coefficients().obs_b(t0);
        let r_dt = &b * b.transpose() / dt;
        let (r_dt_inv, r_dt_logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
        let input = model.known_input(&frame, &grid, horizon)?;
        let alpha = 3 * n;
        let model_terms = model.extra_delays().len();
        let chandrasekhar = if linear {
            Chandrasekhar {
                l: crate::ring::try_zeros(len * alpha, "the EKF's Chandrasekhar factors")?,
                m: vec![0.0; alpha * alpha],
                hl: vec![0.0; m * alpha],
                t: vec![0.0; alpha * m],
                next_m: vec![0.0; alpha * alpha],
                alpha,
            }
        } else {
            Chandrasekhar::default()
        };
        Ok(Self {
            model,
            frame,
            grid,
            d,
            k: 0,
            delayed,
            z,
            lags,
            offset: 0,
            sigma,
            r_dt_inv,
            r_dt_logdet,
            loglik: 0.0,
            u: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            w: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            rows: crate::ring::try_zeros(n * len, "the EKF's prediction rows")?,
            out_p,
            // from the stationary law the factors need M columns of the 3N; the
            // independent start's first change has no factors of that form
            phase: if linear && !(stationary && m > alpha) && !independent {
                Phase::Chandrasekhar
            } else {
                Phase::Full
            },
            s_inv: r_dt.clone(),
            s_logdet: 0.0,
            s: r_dt.clone(),
            r_dt,
            f0,
            step_reads: reads.clone(),
            reads,
            zd: vec![VectorOf::<D>::zeros_generic(nd, nalgebra::U1); 1 + model_terms],
            q_step,
            exact,
            chandrasekhar,
            gain: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            convergence: Convergence::with_capacity(len * m + m * m + n * n),
            burn: 0,
            burned: 0,
            stationary_start: stationary,
            input,
            blind_run: 0,
            every: 1,
            p_sample: prior.p0().clone(),
            p_after: prior.p0().clone(),
        })
    }

    /// The same filter without the Chandrasekhar and steady-state phases when `fast` is
    /// false: the full recursion at every step (the reference they are tested against).
    /// Call it before the first step.
    pub fn with_steady_state(mut self, fast: bool) -> Self {
        if !fast && self.k == 0 {
            self.phase = Phase::Full;
            self.chandrasekhar = Chandrasekhar::default();
        }
        self
    }

    /// The same filter for samples every `every` steps, nothing observed between (the
    /// integration grid's, model.md §4): the gain is watched across those steps and the
    /// steady state is periodic (model.md §8). Call it before the first step.
    pub fn sampled_every(mut self, every: usize) -> Self {
        self.every = every.max(1);
        self
    }

    /// The filter with the log-density of its first samples left out of `ℓ` until
    /// `components` observed components have been consumed (the diffuse start's burn-in,
    /// model.md §2, "The start"); the sample that reaches the count is left out whole.
    pub fn with_loglik_burn(mut self, components: usize) -> Self {
        self.burn = components;
        self
    }

    /// The samples (rows from the first) whose log-density `ℓ` leaves out.
    pub fn loglik_burn_rows(&self) -> usize {
        self.burned
    }

    /// `ℓ += term` for a sample of `observed` components, unless it is in the burn-in.
    fn add_loglik(&mut self, term: f64, observed: usize) {
        if self.burn > 0 {
            if observed > 0 {
                self.burn = self.burn.saturating_sub(observed);
                self.burned = self.k + 1;
            }
        } else {
            self.loglik += term;
        }
    }

    /// The step from which the gain is frozen, while the filter is in its steady state.
    pub fn steady_since(&self) -> Option<usize> {
        match self.phase {
            Phase::Steady { since, .. } => Some(since),
            _ => None,
        }
    }

    /// The length of the augmented state, `N + r d`.
    fn len(&self) -> usize {
        self.z.len() + self.delayed.len() * self.d
    }

    /// Whether the steady state may be entered: a linear model with the fast phases on.
    fn steady_allowed(&self) -> bool {
        self.chandrasekhar.alpha > 0
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        let c = &self.chandrasekhar;
        8 * (self.sigma.len()
            + self.u.len()
            + self.w.len()
            + self.gain.len()
            + self.rows.len()
            + self.lags.len()
            + c.l.len()
            + c.m.len()
            + c.hl.len()
            + c.t.len()
            + c.next_m.len())
    }

    /// The bytes [`DelayEkf::new`] allocates for `n` states, `m` observations, a delay of
    /// `d` steps and `r` components read delayed (computed before allocating).
    pub fn bytes_needed(n: usize, m: usize, d: usize, r: usize) -> u128 {
        let len = n as u128 + (r as u128).saturating_mul(d as u128);
        let tri = len.saturating_mul(len + 1) / 2;
        let alpha = 3 * n as u128;
        tri.saturating_add(len * (3 * m as u128 + n as u128 + alpha) + r as u128 * d as u128)
            .saturating_add(alpha * (2 * alpha + 2 * m as u128))
            .saturating_mul(8)
    }

    /// Consume `y_k`: measurement update of `X_k`, then prediction to `X_{k+1}` — through
    /// the phase the filter is in (model.md §8).
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<()> {
        if let Some(input) = &mut self.input {
            input.take(self.k)?;
        }
        let complete = crate::estimators::is_complete(y.as_slice());
        let nothing = !complete && y.iter().all(|v| v.is_nan());
        match self.phase {
            Phase::Steady { period, .. } if complete && self.blind_run == period => {
                return self.steady_step(y);
            }
            Phase::Steady { period, .. } if nothing && self.blind_run < period => {
                return self.steady_blind_step();
            }
            Phase::Chandrasekhar if complete => return self.chandrasekhar_step(y),
            Phase::Full => {}
            _ => self.return_to_full_recursion()?,
        }
        self.full_step(y, complete)
    }

    /// Give the known input `u_k` of the next step (model.md §12).
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        match &mut self.input {
            Some(input) => input.apply(u, &mut self.frame),
            None => Err(crate::estimators::no_input()),
        }
    }

    /// `ν = y − A0 − A z` of a complete sample, and its term of `ℓ` with `S⁻¹`, `log det S`.
    fn innovation(
        &mut self,
        y: &VectorOf<O>,
        s_inv: &MatrixOf<O, O>,
        s_logdet: f64,
    ) -> VectorOf<O> {
        let f = &self.frame;
        let nu = y - &f.obs_a0 - &f.obs_a * &self.z;
        let term = loglik_term(
            y,
            (&self.r_dt_inv, self.r_dt_logdet),
            &nu,
            (s_inv, s_logdet),
        );
        self.add_loglik(term, y.len());
        nu
    }

    /// `z(t_k - h_i)` of each delayed term into [`DelayEkf::zd`] from the ring whose
    /// oldest slot is `oldest` (the slot of age `a` is `oldest + d - a` mod `d`): its lag,
    /// or the weighted sum of its two lags (model.md §4, "A state delay between grid
    /// points").
    fn delayed_means(&mut self, oldest: usize) {
        let (r, d) = (self.delayed.len(), self.d);
        for zd in &mut self.zd {
            zd.fill(0.0);
        }
        for read in &self.reads {
            // `oldest < d`, so `oldest + d − age < 2 d`: one subtraction for the `mod d`
            let slot = oldest + d - read.age;
            let slot = if slot >= d { slot - d } else { slot };
            let lag = &self.lags[slot * r..(slot + 1) * r];
            let zd = &mut self.zd[read.term];
            for (c, &comp) in self.delayed.iter().enumerate() {
                if read.weight == 1.0 {
                    zd[comp] = lag[c];
                } else {
                    zd[comp] += read.weight * lag[c];
                }
            }
        }
    }

    /// The mean's prediction of a linear model from the ring (its lags read, then the
    /// oldest slot takes `z_k`'s delayed components).
    fn predict_mean(&mut self) -> Result<()> {
        let (k, r) = (self.k, self.delayed.len());
        let oldest = (k + self.offset) % self.d;
        self.delayed_means(oldest);
        let slot = &mut self.lags[oldest * r..(oldest + 1) * r];
        for (c, &comp) in self.delayed.iter().enumerate() {
            slot[c] = self.z[comp];
        }
        let z_next = self.mean_transition(&self.z);
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: self.grid.time(k),
                quantity: "m is not finite",
            });
        }
        self.z = z_next;
        Ok(())
    }

    /// The mean's transition `z_{k+1}` from `z_k` and the delayed means in
    /// [`DelayEkf::zd`]: Euler's `z + f(z, z(t - h_1), ..) dt`, or with the exact
    /// transition (model.md §4, "Exact between samples") `F z + Γ c̄ + J (c_old − c_new)`,
    /// `c̄` the frame's `c0` (the step's mean).
    fn mean_transition(&self, z: &VectorOf<D>) -> VectorOf<D> {
        match &self.exact {
            None if self.zd.len() > 1 => {
                let mut f = self.model.drift(&self.frame, z, &self.zd[0]);
                self.model.add_extra_drift(&mut f, z, &self.zd[1..]);
                z + f * self.grid.dt()
            }
            None => z + self.model.drift(&self.frame, z, &self.zd[0]) * self.grid.dt(),
            Some(exact) => {
                let mut next = &exact.f * z + &exact.gamma * &self.frame.c0;
                if let Some(input) = &self.input {
                    next += &exact.jump * input.delayed_jump();
                }
                next
            }
        }
    }

    /// `X += W ν` with `W` (in [`DelayEkf::w`]) in the slots' layout.
    fn update_mean(&mut self, nu: &VectorOf<O>) {
        let (n, len) = (self.z.len(), self.len());
        for (c, &nu_c) in nu.iter().enumerate() {
            let wc = &self.w[c * len..(c + 1) * len];
            for (zi, wi) in self.z.iter_mut().zip(&wc[..n]) {
                *zi += wi * nu_c;
            }
            for (lag, wi) in self.lags.iter_mut().zip(&wc[n..]) {
                *lag += wi * nu_c;
            }
        }
    }
}

super::runtime::reference_estimator!(DelayEkf {
    mean: z,
    cov: out_p
});

/// The `ekf`'s [`Descriptor`](super::Descriptor).
pub(crate) struct EkfDescriptor;

/// The one [`EkfDescriptor`].
pub(crate) const DESCRIPTOR: EkfDescriptor = EkfDescriptor;

impl super::Descriptor for EkfDescriptor {
    fn likelihood(&self) -> super::Likelihood {
        super::Likelihood::Exact
    }

    fn supports(&self) -> super::Supports {
        super::Supports {
            every_start: true,
            names_in_a: true,
            exact_transition: super::ExactBetweenSamples::WithoutDelayedTerm,
            several_delays: true,
        }
    }

    fn memory_bytes(&self, _: &super::EstimatorSpec, s: super::Sizes) -> u128 {
        DelayEkf::<nalgebra::Dyn, nalgebra::Dyn>::bytes_needed(s.n, s.m, s.d, s.r)
    }

    /// The augmented covariance's update, `(N + r d)²/2` multiply-adds.
    fn work_per_step(&self, _: &super::EstimatorSpec, s: super::Sizes) -> f64 {
        let len = (s.n + s.r * s.d) as f64;
        len * len / 2.0
    }

    /// A diffuse start leaves the first `n` samples out of the likelihood (model.md §2).
    fn build(&self, b: &super::Build<'_>) -> Result<Box<dyn super::RuntimeFilter>> {
        super::runtime::build_in_dims!(b, DelayEkf, |model, prior, b| {
            let diffuse = prior.start() == crate::model::Start::Diffuse;
            DelayEkf::with_transition(model, &prior, b.grid, b.spec.horizon, b.exact)?
                .sampled_every(b.model.sampled_every)
                .with_loglik_burn(if diffuse { b.model.n } else { 0 })
        })
    }
}
