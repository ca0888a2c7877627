//! The delay-augmented (extended) Kalman filter.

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
    /// The linear model's `F0 = I + a1 dt` and `F1 = a1d dt`.
    f0: MatrixOf<D, D>,
    f1: MatrixOf<D, D>,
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
}

/// Where the recursion is (model.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Every step updates the triangle (a bilinear model, a missing sample, or turned off).
    Full,
    /// The gain through `L_k M_k L_kᵀ`; the triangle holds `Σ_0`.
    Chandrasekhar,
    /// The mean alone; the gain frozen from step `since`, the triangle holding `Σ_{sigma_at}`.
    Steady { since: usize, sigma_at: usize },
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

/// The factors of `Σ_{k+1} − Σ_k = L M Lᵀ` and their scratch (column-major).
#[derive(Debug, Clone, Default)]
struct Chandrasekhar {
    /// `α` columns of `len`.
    l: Vec<f64>,
    /// `α x α`.
    m: Vec<f64>,
    /// `H L` (`M x α`), `T = M (H L)ᵀ` (`α x M`), the next `M`.
    hl: Vec<f64>,
    t: Vec<f64>,
    next_m: Vec<f64>,
    alpha: usize,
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
        let (t0, dt) = (grid.t0(), grid.dt());
        let (nd, no) = model.dims();
        let (n, m) = (nd.value(), no.value());
        prior.check_dim(nd.value())?;
        let d = grid.delay_steps(model.delay())?;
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
        let f0 = MatrixOf::<D, D>::identity_generic(nd, nd) + &frame.a1 * dt;
        let f1 = &frame.a1d * dt;
        let stationary = prior.start() == crate::model::Start::Stationary;
        if stationary {
            if !linear {
                return Err(Error::Invalid {
                    what: "filter.start".into(),
                    message: "the stationary start needs a linear model, nothing unknown in the state: fit the parameters as constants (tdfilter fit --fit NAME) or choose another start".into(),
                });
            }
            let law = stationary_law(&frame, &f0, &f1, &delayed, len, dt)?;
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
        let input = model
            .input()
            .map(|i| crate::model::KnownInput::new(i, &frame, &grid, horizon))
            .transpose()?;
        let alpha = 3 * n;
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
            f1,
            chandrasekhar,
            gain: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            convergence: Convergence::with_capacity(len * m + m * m + n * n),
            burn: 0,
            burned: 0,
            stationary_start: stationary,
            input,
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
        match self.phase {
            Phase::Steady { .. } if complete => return self.steady_step(y),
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

    /// The mean's prediction of a linear model from the oldest slot (the ring: the slot is
    /// read, then takes `z_k`'s delayed components).
    fn predict_mean(&mut self) -> Result<()> {
        let (k, dt, r) = (self.k, self.grid.dt(), self.delayed.len());
        let oldest = (k + self.offset) % self.d;
        let mut zd = VectorOf::<D>::zeros_generic(self.model.dims().0, nalgebra::U1);
        let slot = &mut self.lags[oldest * r..(oldest + 1) * r];
        for (c, &comp) in self.delayed.iter().enumerate() {
            zd[comp] = slot[c];
            slot[c] = self.z[comp];
        }
        let z_next = &self.z + self.model.drift(&self.frame, &self.z, &zd) * dt;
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

    /// The steady-state step (model.md §8): `ν`, `X += W ν` with the frozen gain, `ℓ` with
    /// the frozen `S`, then the mean's prediction.
    fn steady_step(&mut self, y: &VectorOf<O>) -> Result<()> {
        let (n, r, d, len) = (self.z.len(), self.delayed.len(), self.d, self.len());
        let s_inv = self.s_inv.clone();
        let nu = self.innovation(y, &s_inv, self.s_logdet);
        let oldest = (self.k + self.offset) % d;
        add_aged_gain(
            &mut self.z,
            &mut self.lags,
            &self.gain,
            &nu,
            (n, r, d, len),
            oldest,
        );
        self.predict_mean()?;
        self.k += 1;
        Ok(())
    }

    /// `W` (in [`DelayEkf::w`]; in the slots' layout unless `aged`) into
    /// [`DelayEkf::gain`] with the lags oldest first, and whether it, `S⁻¹` and the
    /// covariance of `z_{k+1}` have converged.
    fn watch(&mut self, s_inv: &MatrixOf<O, O>, p_next: &MatrixOf<D, D>, aged: bool) -> bool {
        let (n, r, d, len) = (self.z.len(), self.delayed.len(), self.d, self.len());
        if aged {
            self.gain.copy_from_slice(&self.w);
        } else {
            let oldest = (self.k + self.offset) % d;
            let first = n + oldest * r;
            for (g, wc) in self
                .gain
                .chunks_exact_mut(len)
                .zip(self.w.chunks_exact(len))
            {
                g[..n].copy_from_slice(&wc[..n]);
                let tail = (d - oldest) * r;
                g[n..n + tail].copy_from_slice(&wc[first..]);
                g[n + tail..].copy_from_slice(&wc[n..first]);
            }
        }
        let watched = self
            .gain
            .iter()
            .chain(s_inv.iter())
            .chain(p_next.iter())
            .copied();
        self.convergence.converged(watched)
    }

    /// The Chandrasekhar step of a linear model (model.md §8): the update and the mean's
    /// prediction with `W_k = Ū_k S_k⁻¹`, then the gain's recursion, in the lags' ages
    /// (oldest first: there the transition `F` is the same at every step)
    /// `Ū_{k+1} = Ū_k + L M (H L)ᵀ`, `S_{k+1} = S_k + H L M (H L)ᵀ`,
    /// `M_{k+1} = M + M (H L)ᵀ S_k⁻¹ H L M`, `L_{k+1} = F_{k+1} (L − W_{k+1} H L)`.
    fn chandrasekhar_step(&mut self, y: &VectorOf<O>) -> Result<()> {
        if self.k == 0 {
            self.chandrasekhar_start()?;
        }
        let (k, n, r, d) = (self.k, self.z.len(), self.delayed.len(), self.d);
        let (m, len) = (self.model.dims().1.value(), self.len());
        let (s_inv_k, s_logdet_k) = (self.s_inv.clone(), self.s_logdet);
        let nu = self.innovation(y, &s_inv_k, s_logdet_k);
        let oldest = (k + self.offset) % d;
        add_aged_gain(
            &mut self.z,
            &mut self.lags,
            &self.w,
            &nu,
            (n, r, d, len),
            oldest,
        );
        let c = &mut self.chandrasekhar;
        let alpha = c.alpha;
        // H L (only z's rows), T = M (H L)ᵀ, Cov(z_{k+1}) = Cov(z_k) + L_z M L_zᵀ
        let a = &self.frame.obs_a;
        for b in 0..alpha {
            let lb = &c.l[b * len..b * len + n];
            for e in 0..m {
                c.hl[b * m + e] = (0..n).map(|j| a[(e, j)] * lb[j]).sum();
            }
        }
        for e in 0..m {
            for b in 0..alpha {
                c.t[e * alpha + b] = (0..alpha)
                    .map(|q| c.m[q * alpha + b] * c.hl[q * m + e])
                    .sum();
            }
        }
        let p_next =
            MatrixOf::<D, D>::from_fn_generic(self.model.dims().0, self.model.dims().0, |i, j| {
                let mut acc = self.out_p[(i, j)];
                for q in 0..alpha {
                    let lmq: f64 = (0..alpha)
                        .map(|b| c.m[b * alpha + q] * c.l[b * len + i])
                        .sum();
                    acc += lmq * c.l[q * len + j];
                }
                acc
            });
        let p_next = (&p_next + p_next.transpose()) * 0.5;
        if self.watch(&s_inv_k, &p_next, true) {
            self.phase = Phase::Steady {
                since: k + 1,
                sigma_at: 0,
            };
            self.s_inv = s_inv_k;
            self.s_logdet = s_logdet_k;
            self.predict_mean()?;
            self.out_p = p_next;
            self.k += 1;
            return Ok(());
        }
        self.predict_mean()?;
        let c = &mut self.chandrasekhar;
        // Ū += L T;  S += (H L) T;  M += T S_k⁻¹ Tᵀ
        for e in 0..m {
            let ue = &mut self.u[e * len..(e + 1) * len];
            for b in 0..alpha {
                let t = c.t[e * alpha + b];
                for (ui, li) in ue.iter_mut().zip(&c.l[b * len..(b + 1) * len]) {
                    *ui += li * t;
                }
            }
        }
        for e in 0..m {
            for f in 0..m {
                self.s[(e, f)] += (0..alpha)
                    .map(|b| c.hl[b * m + e] * c.t[f * alpha + b])
                    .sum::<f64>();
            }
        }
        for q in 0..alpha {
            for b in 0..alpha {
                let mut acc = c.m[q * alpha + b];
                for e in 0..m {
                    for f in 0..m {
                        acc += c.t[e * alpha + b] * s_inv_k[(e, f)] * c.t[f * alpha + q];
                    }
                }
                c.next_m[q * alpha + b] = acc;
            }
        }
        std::mem::swap(&mut c.m, &mut c.next_m);
        let s = (&self.s + self.s.transpose()) * 0.5;
        let (s_inv, s_logdet) = innovation_inverse(s, k + 1, &self.grid)?;
        self.w_from_u(&s_inv);
        self.s_inv = s_inv;
        self.s_logdet = s_logdet;
        // L ← F (L − W_{k+1} H L)
        let c = &mut self.chandrasekhar;
        for b in 0..alpha {
            let lb = &mut c.l[b * len..(b + 1) * len];
            for e in 0..m {
                let hl = c.hl[b * m + e];
                for (li, wi) in lb.iter_mut().zip(&self.w[e * len..(e + 1) * len]) {
                    *li -= wi * hl;
                }
            }
            transition(lb, n, &self.delayed, &self.f0, &self.f1);
        }
        self.out_p = p_next;
        self.k += 1;
        Ok(())
    }

    /// `W = Ū S⁻¹` into [`DelayEkf::w`].
    fn w_from_u(&mut self, s_inv: &MatrixOf<O, O>) {
        let (m, len) = (self.model.dims().1.value(), self.len());
        self.w.fill(0.0);
        for c in 0..m {
            for e in 0..m {
                let s_ec = s_inv[(e, c)];
                let (ue, wc) = (
                    &self.u[e * len..(e + 1) * len],
                    &mut self.w[c * len..(c + 1) * len],
                );
                for (wi, ui) in wc.iter_mut().zip(ue) {
                    *wi += ui * s_ec;
                }
            }
        }
    }

    /// The Chandrasekhar phase's start from the prior `Σ_0 = E P0 Eᵀ` (`E` copies `z(t0)`
    /// into every lag): `Ū_0 = Σ_0 Hᵀ`, `S_0`, and `Σ_1 − Σ_0 = L_0 M_0 L_0ᵀ` with
    /// `L_0 = [F_0 E, Z, E]`, `M_0 = diag(P0 − P0 Aᵀ S_0⁻¹ A P0, Q dt, −P0)` (`Z` selects `z`).
    /// From the stationary law (`Σ_0 = F Σ_0 Fᵀ + Q̃`) the change has rank `M`:
    /// `Σ_1 − Σ_0 = −F Ū_0 S_0⁻¹ Ū_0ᵀ Fᵀ`, so `L_0 = [F Ū_0, 0]`, `M_0 = diag(−S_0⁻¹, 0)`.
    fn chandrasekhar_start(&mut self) -> Result<()> {
        if self.stationary_start {
            return self.chandrasekhar_start_stationary();
        }
        let (nd, no) = self.model.dims();
        let (n, m, len, r) = (nd.value(), no.value(), self.len(), self.delayed.len());
        let p0 = self.out_p.clone();
        let a = &self.frame.obs_a;
        let component = |i: usize| if i < n { i } else { self.delayed[(i - n) % r] };
        let pat = &p0 * a.transpose(); // P0 Aᵀ, n x m
        for e in 0..m {
            for i in 0..len {
                self.u[e * len + i] = pat[(component(i), e)];
            }
        }
        self.s = a * &pat + &self.r_dt;
        let (s_inv, s_logdet) = innovation_inverse(self.s.clone(), 0, &self.grid)?;
        let filtered = &p0 - &pat * &s_inv * pat.transpose();
        let c = &mut self.chandrasekhar;
        let alpha = c.alpha;
        c.l.fill(0.0);
        c.m.fill(0.0);
        for j in 0..n {
            for (block, col) in [(0, j), (2, 2 * n + j)] {
                let l = &mut c.l[col * len..(col + 1) * len];
                for (i, li) in l.iter_mut().enumerate() {
                    *li = if component(i) == j { 1.0 } else { 0.0 };
                }
                if block == 0 {
                    transition(l, n, &self.delayed, &self.f0, &self.f1);
                }
            }
            c.l[(n + j) * len + j] = 1.0;
            for i in 0..n {
                c.m[j * alpha + i] = filtered[(i, j)];
                c.m[(n + j) * alpha + n + i] = self.frame.q[(i, j)] * self.grid.dt();
                c.m[(2 * n + j) * alpha + 2 * n + i] = -p0[(i, j)];
            }
        }
        self.w_from_u(&s_inv);
        self.s_inv = s_inv;
        self.s_logdet = s_logdet;
        Ok(())
    }

    /// [`DelayEkf::chandrasekhar_start`] from the stationary law held in the triangle.
    fn chandrasekhar_start_stationary(&mut self) -> Result<()> {
        let (nd, no) = self.model.dims();
        let (n, m, len) = (nd.value(), no.value(), self.len());
        let a = self.frame.obs_a.clone();
        let r_dt = self.r_dt.clone();
        let (s_inv, s_logdet) = self.gain_from_sigma(&a, &r_dt, 0)?;
        self.s = {
            let sigma = &self.sigma;
            let szz = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| sigma[packed(len, i, j)]);
            &a * szz * a.transpose() + &r_dt
        };
        let c = &mut self.chandrasekhar;
        let alpha = c.alpha; // >= M: DelayEkf::new chose the full recursion otherwise
        c.l.fill(0.0);
        c.m.fill(0.0);
        for e in 0..m {
            let l = &mut c.l[e * len..(e + 1) * len];
            l.copy_from_slice(&self.u[e * len..(e + 1) * len]);
            transition(l, n, &self.delayed, &self.f0, &self.f1);
            for f in 0..m {
                c.m[f * alpha + e] = -s_inv[(e, f)];
            }
        }
        self.s_inv = s_inv;
        self.s_logdet = s_logdet;
        Ok(())
    }

    /// Leave the Chandrasekhar or the steady state for the full recursion at step `k`: the
    /// triangle brought to the step it stands for by replaying the covariance recursion,
    /// and, from the steady state entered at step `f`, the slots relabelled
    /// (`offset += f − k mod d`) and the lagged means rotated to match, since the frozen
    /// covariance is that of `X_f` in the slots' layout then.
    fn return_to_full_recursion(&mut self) -> Result<()> {
        let (target, since) = match self.phase {
            Phase::Full => return Ok(()),
            Phase::Chandrasekhar => (self.k, None),
            Phase::Steady { since, .. } => (since, Some(since)),
        };
        if let Some(from) = self.phase.sigma_at() {
            let a = self.frame.obs_a.clone();
            let r_dt = self.r_dt.clone();
            let (f0, f1) = (self.f0.clone(), self.f1.clone());
            for j in from..target {
                self.gain_from_sigma(&a, &r_dt, j)?;
                self.correct_sigma();
                let slot = (j + self.offset) % self.d;
                self.predict_sigma(slot, &f0, &f1, j)?;
            }
        }
        if let Some(since) = since {
            let d = self.d;
            let shift = (since % d + d - self.k % d) % d;
            self.lags.rotate_right(shift * self.delayed.len());
            self.offset = (self.offset + shift) % d;
        }
        self.phase = Phase::Full;
        self.convergence.reset();
        Ok(())
    }

    /// `U = Σ[:, z] Aᵀ`, `S = A Σzz Aᵀ + R/dt` and `W = U S⁻¹` from the triangle at step
    /// `k`: `S⁻¹` and `log det S`.
    fn gain_from_sigma(
        &mut self,
        a: &MatrixOf<O, D>,
        r_dt: &MatrixOf<O, O>,
        k: usize,
    ) -> Result<(MatrixOf<O, O>, f64)> {
        let (nd, no) = self.model.dims();
        let (n, m, len) = (nd.value(), no.value(), self.len());
        let sigma = &self.sigma;
        let szz = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| sigma[packed(len, i, j)]);
        let s = a * szz * a.transpose() + r_dt;
        let (s_inv, s_logdet) = innovation_inverse(s, k, &self.grid)?;
        let u = &mut self.u;
        u.fill(0.0);
        for j in 0..n {
            // Σ[i, j] for i >= j is column j of the triangle; the few i < j come from row j.
            let start = column_start(len, j);
            for c in 0..m {
                let a_cj = a[(c, j)];
                let uc = &mut u[c * len..(c + 1) * len];
                for (i, ui) in uc.iter_mut().enumerate().take(j) {
                    *ui += sigma[packed(len, j, i)] * a_cj;
                }
                for (ui, s) in uc[j..].iter_mut().zip(&sigma[start + j..start + len]) {
                    *ui += s * a_cj;
                }
            }
        }
        self.w_from_u(&s_inv);
        Ok((s_inv, s_logdet))
    }

    /// The symmetric rank-`M` correction `Σ -= W Uᵀ` on the lower triangle, column by column.
    fn correct_sigma(&mut self) {
        let (m, len) = (self.model.dims().1.value(), self.len());
        let (sigma, u, w) = (&mut self.sigma, &self.u, &self.w);
        for j in 0..len {
            let start = column_start(len, j);
            let col = &mut sigma[start + j..start + len];
            for c in 0..m {
                let ujc = u[c * len + j];
                for (x, wi) in col.iter_mut().zip(&w[c * len + j..(c + 1) * len]) {
                    *x -= wi * ujc;
                }
            }
        }
    }

    /// The covariance's prediction with `F0` on `z_k` and `F1` on `z_{k-d}` (in the oldest
    /// slot `slot`): `Σ_{k+1}` in the triangle; the new covariance of `z_{k+1}` in
    /// [`DelayEkf::out_p`].
    fn predict_sigma(
        &mut self,
        slot: usize,
        f0: &MatrixOf<D, D>,
        f1: &MatrixOf<D, D>,
        k: usize,
    ) -> Result<()> {
        let nd = self.model.dims().0;
        let (n, r, len, dt) = (nd.value(), self.delayed.len(), self.len(), self.grid.dt());
        let first = n + slot * r; // the oldest slot's first index in X
        let (sigma, rows, f) = (&mut self.sigma, &mut self.rows, &self.frame);
        let at = |s: &[f64], i: usize, j: usize| s[packed(len, i, j)];
        // rows[:, b] = Cov(z_{k+1}, X_b) = F0 Σ[z, b] + F1 Σ[w_{k-d}, b], for every b.
        for b in 0..len {
            let out = &mut rows[b * n..(b + 1) * n];
            for (i, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0;
                for j in 0..n {
                    acc += f0[(i, j)] * at(sigma, j, b);
                }
                for (c, &comp) in self.delayed.iter().enumerate() {
                    acc += f1[(i, comp)] * at(sigma, first + c, b);
                }
                *o = acc;
            }
        }
        // Cov(z_{k+1}, z_{k+1}) = rows[:, z] F0ᵀ + rows[:, w_{k-d}] F1ᵀ + Q dt.
        let corner = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| {
            let mut acc = f.q[(i, j)] * dt;
            for l in 0..n {
                acc += rows[l * n + i] * f0[(j, l)];
            }
            for (c, &comp) in self.delayed.iter().enumerate() {
                acc += rows[(first + c) * n + i] * f1[(j, comp)];
            }
            acc
        });
        let corner = (&corner + corner.transpose()) * 0.5;
        let t = self.grid.time(k);
        if !all_finite(corner.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "P is not finite",
            });
        }
        if !crate::validate::nonnegative_diagonal(&corner) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "P has a negative variance",
            });
        }
        // The oldest slot becomes w_k, the delayed components of z_k: its covariances are
        // those of z_k's rows (read before z's rows are overwritten).
        let other_slot = |b: usize| b >= n && (b < first || b >= first + r);
        for (c, &comp) in self.delayed.iter().enumerate() {
            for b in (0..len).filter(|&b| other_slot(b)) {
                sigma[packed(len, first + c, b)] = at(sigma, comp, b);
            }
            for (e, &comp_e) in self.delayed.iter().enumerate().take(c + 1) {
                sigma[packed(len, first + c, first + e)] = at(sigma, comp, comp_e);
            }
        }
        // z_{k+1}'s rows: against the other slots, against the new slot (= w_k ⊂ z_k), itself.
        for b in (0..len).filter(|&b| other_slot(b)) {
            for i in 0..n {
                sigma[packed(len, b, i)] = rows[b * n + i];
            }
        }
        for (c, &comp) in self.delayed.iter().enumerate() {
            for i in 0..n {
                sigma[packed(len, first + c, i)] = rows[comp * n + i];
            }
        }
        for j in 0..n {
            for i in j..n {
                sigma[packed(len, i, j)] = corner[(i, j)];
            }
        }
        self.out_p = corner;
        Ok(())
    }

    /// The full step: the covariance's update and prediction with the mean's (linearised
    /// at the estimate for a bilinear model); the gain watched for convergence on complete
    /// samples of a linear model.
    fn full_step(&mut self, y: &VectorOf<O>, complete: bool) -> Result<()> {
        let (k, dt) = (self.k, self.grid.dt());
        let t = self.grid.time(k);
        let (nd, no) = self.model.dims();
        let (m, r, d) = (no.value(), self.delayed.len(), self.d);
        let observed = y.iter().filter(|v| !v.is_nan()).count();

        // Missing components (model.md §10): their rows of A and A0 and their sample set to
        // zero, R/dt decoupled (identity there), so the update is that of the observed ones.
        let (a, a0, r_dt, y, r_dt_inv, r_dt_logdet) = if complete {
            (
                self.frame.obs_a.clone(),
                self.frame.obs_a0.clone(),
                self.r_dt.clone(),
                y.clone(),
                self.r_dt_inv.clone(),
                self.r_dt_logdet,
            )
        } else {
            let observed = |i: usize| !y[i].is_nan();
            let mut a = self.frame.obs_a.clone();
            let mut a0 = self.frame.obs_a0.clone();
            for i in (0..m).filter(|&i| !observed(i)) {
                a.row_mut(i).fill(0.0);
                a0[i] = 0.0;
            }
            let r_dt = crate::estimators::decoupled(&self.r_dt, observed);
            let (inv, logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
            (
                a,
                a0,
                r_dt,
                crate::estimators::filled(no, y.as_slice()),
                inv,
                logdet,
            )
        };
        // Update: S = A Σzz Aᵀ + R/dt, U = Σ[:, z] Aᵀ, X += W ν with W = U S⁻¹, Σ -= W Uᵀ.
        let (s_inv, s_logdet) = self.gain_from_sigma(&a, &r_dt, k)?;
        let nu = &y - a0 - &a * &self.z;
        let term = loglik_term(&y, (&r_dt_inv, r_dt_logdet), &nu, (&s_inv, s_logdet));
        self.add_loglik(term, observed);
        self.update_mean(&nu);
        self.correct_sigma();

        // Predict: z_{k+1} = z_k + f(z_k, z_{k-d}) dt; the oldest slot (z_{k-d}) then takes
        // the delayed components of z_k.
        let slot = (k + self.offset) % d;
        let z = self.z.clone();
        let mut zd = VectorOf::<D>::zeros_generic(nd, nalgebra::U1);
        for (c, &comp) in self.delayed.iter().enumerate() {
            zd[comp] = self.lags[slot * r + c];
        }
        let a2 = self.model.a2();
        let mut j0 = &self.frame.a1 + a2.dot_delayed(&zd);
        if let Some(j) = self.model.current_jacobian(&z) {
            j0 += j; // a name in `a`: θ x(t) linearised at the estimate (model.md §8)
        }
        let f0 = MatrixOf::<D, D>::identity_generic(nd, nd) + j0 * dt;
        let f1 = (&self.frame.a1d + a2.dot_current(&z)) * dt; // only the delayed columns are non-zero
        let z_next = &z + self.model.drift(&self.frame, &z, &zd) * dt;
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "m is not finite",
            });
        }
        self.predict_sigma(slot, &f0, &f1, k)?;
        if self.steady_allowed() && complete {
            let p_next = self.out_p.clone();
            if self.watch(&s_inv, &p_next, false) {
                self.phase = Phase::Steady {
                    since: k + 1,
                    sigma_at: k + 1,
                };
                self.s_inv = s_inv;
                self.s_logdet = s_logdet;
            }
        } else {
            self.convergence.reset();
        }
        for (c, &comp) in self.delayed.iter().enumerate() {
            self.lags[slot * r + c] = z[comp];
        }
        self.z = z_next;
        self.k += 1;
        Ok(())
    }
}

/// The stationary law of the augmented state `[z; w_{k-d}, .., w_{k-1}]` (dense, `len x len`).
struct StationaryLaw {
    mean: nalgebra::DVector<f64>,
    covariance: nalgebra::DMatrix<f64>,
}

/// The largest augmented state whose stationary law is solved (dense `O(len³)` per
/// doubling step, four `len x len` matrices).
pub const MAX_STATIONARY_LEN: usize = 2000;

/// The stationary law of the discretised linear delay system (model.md §2, "The start"):
/// the mean `μ` with `(a1 + a1d) μ = −c0` in every lag, and the covariance `Σ = F Σ Fᵀ +
/// Q̃` (`Q̃ = Q dt` on `z`), solved by doubling (`Σ ← Σ + A Σ Aᵀ`, `A ← A²`, from `A = F`,
/// `Σ = Q̃`, until the increment is below `1e-16` of `Σ` and `F^(2^j)` below `1e-8`);
/// refused when the powers of `F` do not vanish (an eigenvalue of modulus `>= 1`).
fn stationary_law<D: Dim, O: Dim>(
    frame: &Frame<D, O>,
    f0: &MatrixOf<D, D>,
    f1: &MatrixOf<D, D>,
    delayed: &[usize],
    len: usize,
    dt: f64,
) -> Result<StationaryLaw>
where
    DefaultAllocator: Alloc<D, O>,
{
    use nalgebra::{DMatrix, DVector};
    let n = f0.nrows();
    let refuse = |message: String| Error::Invalid {
        what: "filter.start = \"stationary\"".into(),
        message,
    };
    if len > MAX_STATIONARY_LEN {
        return Err(refuse(format!(
            "the augmented state has {len} entries, above {MAX_STATIONARY_LEN}: its stationary law (a dense Lyapunov equation) is not solved; take a coarser dt or another start"
        )));
    }
    let mut f = DMatrix::zeros(len, len);
    let mut e = vec![0.0; len];
    for j in 0..len {
        e.fill(0.0);
        e[j] = 1.0;
        transition(&mut e, n, delayed, f0, f1);
        f.column_mut(j).copy_from_slice(&e);
    }
    let unstable = |modulus: String| {
        refuse(format!(
            "the model is not stable (the discretised transition has an eigenvalue of modulus {modulus}): it has no stationary law; take start = \"diffuse\" or \"constant\""
        ))
    };
    let a_sum = DMatrix::from_fn(n, n, |i, j| frame.a1[(i, j)] + frame.a1d[(i, j)]);
    let c0 = DVector::from_fn(n, |i, _| -frame.c0[i]);
    let mu = a_sum
        .lu()
        .solve(&c0)
        .ok_or_else(|| refuse("a1 + a1d is singular: the stationary mean is not defined".into()))?;
    let mut mean = DVector::zeros(len);
    for i in 0..len {
        mean[i] = if i < n {
            mu[i]
        } else {
            mu[delayed[(i - n) % delayed.len()]]
        };
    }
    let mut sigma = DMatrix::zeros(len, len);
    for i in 0..n {
        for j in 0..n {
            sigma[(i, j)] = frame.q[(i, j)] * dt;
        }
    }
    // A = F^(2^j): the doubling converges when A Σ Aᵀ vanishes and A → 0 (every eigenvalue
    // inside the unit circle); a power of F that grows, or stays, is an eigenvalue of
    // modulus >= 1 (|λ|^(2^j) = ‖A‖ to leading order gives its modulus).
    let mut a = f;
    for j in 0..64 {
        let increment = &a * &sigma * a.transpose();
        let scale = sigma.amax();
        sigma += &increment;
        let norm = a.amax();
        if !norm.is_finite() || norm > 1e12 || (j >= 40 && norm > 1e-3) {
            let modulus = norm.powf(0.5_f64.powi(j)).max(1.0);
            return Err(unstable(format!("{}", Num(modulus))));
        }
        if increment.amax() <= 1e-16 * scale && norm < 1e-8 {
            let covariance = (&sigma + sigma.transpose()) * 0.5;
            return Ok(StationaryLaw { mean, covariance });
        }
        a = &a * &a;
    }
    Err(unstable("about 1".into()))
}

/// `v ← F v` for a vector of the augmented state with the lags oldest first
/// (`[z; w_{k-d}, .., w_{k-1}]`), for a linear model: `z ← F0 z + F1 w_{k-d}`, the lags
/// move one place older and the newest takes `z`'s delayed components (the old `z`).
fn transition<D: Dim>(
    v: &mut [f64],
    n: usize,
    delayed: &[usize],
    f0: &MatrixOf<D, D>,
    f1: &MatrixOf<D, D>,
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D, D>,
{
    let r = delayed.len();
    // n is small (the model's state): a stack copy of z for the usual sizes
    let mut z = [0.0; 16];
    let mut heap = Vec::new();
    let z: &mut [f64] = if n <= 16 {
        &mut z[..n]
    } else {
        heap.resize(n, 0.0);
        &mut heap
    };
    z.copy_from_slice(&v[..n]);
    for i in 0..n {
        let mut acc = 0.0;
        for j in 0..n {
            acc += f0[(i, j)] * z[j];
        }
        for (c, &comp) in delayed.iter().enumerate() {
            acc += f1[(i, comp)] * v[n + c];
        }
        v[i] = acc;
    }
    if r > 0 {
        let len = v.len();
        v.copy_within(n + r.., n);
        for (c, &comp) in delayed.iter().enumerate() {
            v[len - r + c] = z[comp];
        }
    }
}

/// `X += W ν` with `W` given with the lags oldest first (`gain`, `len x M`) onto the
/// lagged means' ring whose oldest slot is `oldest` (slot `oldest + p` mod `d` holds the
/// `p`-th oldest).
fn add_aged_gain<D: Dim, O: Dim>(
    z: &mut VectorOf<D>,
    lags: &mut [f64],
    gain: &[f64],
    nu: &VectorOf<O>,
    (n, r, d, len): (usize, usize, usize, usize),
    oldest: usize,
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D> + nalgebra::allocator::Allocator<O>,
{
    let (older, newer) = lags.split_at_mut(oldest * r);
    for (c, &nu_c) in nu.iter().enumerate() {
        let (gz, glags) = gain[c * len..(c + 1) * len].split_at(n);
        for (zi, gi) in z.iter_mut().zip(gz) {
            *zi += gi * nu_c;
        }
        let (g_newer, g_older) = glags.split_at((d - oldest) * r);
        for (lag, gi) in newer.iter_mut().zip(g_newer) {
            *lag += gi * nu_c;
        }
        for (lag, gi) in older.iter_mut().zip(g_older) {
            *lag += gi * nu_c;
        }
    }
}

super::runtime::reference_estimator!(DelayEkf {
    mean: z,
    cov: out_p
});
