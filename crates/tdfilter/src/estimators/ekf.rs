//! The delay-augmented (extended) Kalman filter.

use crate::error::{Error, Result};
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
    /// The lagged means: slot `s` holds the delayed components of `z_j` for `j ≡ s (mod d)`,
    /// `k - d <= j < k`.
    lags: Vec<f64>,
    /// The lower triangle of `Cov(X)`, packed by columns.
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
        // random offset (model.md §8).
        let component = |i: usize| if i < n { i } else { delayed[(i - n) % r] };
        for j in 0..len {
            let start = column_start(len, j);
            for i in j..len {
                sigma[start + i] = prior.p0()[(component(i), component(j))];
            }
        }
        let lags = (0..r * d).map(|i| prior.m_hist()[delayed[i % r]]).collect();
        let b = model.coefficients().obs_b(t0);
        let r_dt = &b * b.transpose() / dt;
        let (r_dt_inv, r_dt_logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
        Ok(Self {
            model,
            frame,
            grid,
            d,
            k: 0,
            delayed,
            z: prior.m0().clone(),
            lags,
            sigma,
            r_dt,
            r_dt_inv,
            r_dt_logdet,
            loglik: 0.0,
            u: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            w: crate::ring::try_zeros(len * m, "the EKF's gain")?,
            rows: crate::ring::try_zeros(n * len, "the EKF's prediction rows")?,
            out_p: prior.p0().clone(),
        })
    }

    /// The length of the augmented state, `N + r d`.
    fn len(&self) -> usize {
        self.z.len() + self.delayed.len() * self.d
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        8 * (self.sigma.len() + self.u.len() + self.w.len() + self.rows.len() + self.lags.len())
    }

    /// The bytes [`DelayEkf::new`] allocates for `n` states, `m` observations, a delay of
    /// `d` steps and `r` components read delayed (computed before allocating).
    pub fn bytes_needed(n: usize, m: usize, d: usize, r: usize) -> u128 {
        let len = n as u128 + (r as u128).saturating_mul(d as u128);
        let tri = len.saturating_mul(len + 1) / 2;
        tri.saturating_add(len * (2 * m as u128 + n as u128) + r as u128 * d as u128)
            .saturating_mul(8)
    }

    /// Consume `y_k`: measurement update of `X_k`, then prediction to `X_{k+1}`.
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<()> {
        let (k, dt) = (self.k, self.grid.dt());
        let t = self.grid.time(k);
        let (nd, no) = self.model.dims();
        let (n, m) = (nd.value(), no.value());
        let (len, r, d) = (self.len(), self.delayed.len(), self.d);
        let f = &self.frame;

        // Missing components (model.md §10): their rows of A and A0 and their sample set to
        // zero, R/dt decoupled (identity there), so the update is that of the observed ones.
        let restricted;
        let (a, a0, r_dt, y, r_dt_inv, r_dt_logdet) =
            if crate::estimators::is_complete(y.as_slice()) {
                (
                    &f.obs_a,
                    &f.obs_a0,
                    &self.r_dt,
                    y,
                    &self.r_dt_inv,
                    self.r_dt_logdet,
                )
            } else {
                let observed = |i: usize| !y[i].is_nan();
                let mut a = f.obs_a.clone();
                let mut a0 = f.obs_a0.clone();
                for i in (0..m).filter(|&i| !observed(i)) {
                    a.row_mut(i).fill(0.0);
                    a0[i] = 0.0;
                }
                let r_dt = crate::estimators::decoupled(&self.r_dt, observed);
                let (inv, logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
                restricted = (
                    a,
                    a0,
                    r_dt,
                    inv,
                    crate::estimators::filled(no, y.as_slice()),
                );
                let (a, a0, r, inv, y) = &restricted;
                (a, a0, r, y, inv, logdet)
            };
        let sigma = &mut self.sigma;
        let at = |s: &[f64], i: usize, j: usize| s[packed(len, i, j)];

        // Update: S = A Σzz Aᵀ + R/dt, U = Σ[:, z] Aᵀ, X += W ν with W = U S⁻¹, Σ -= W Uᵀ.
        let szz = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| at(sigma, i, j));
        let s = a * szz * a.transpose() + r_dt;
        let (s_inv, s_logdet) =
            inverse_and_logdet(s, "innovation covariance").map_err(|_| Error::Diverged {
                step: k,
                time: t,
                quantity: "the innovation covariance is not positive definite",
            })?;
        let (u, w) = (&mut self.u, &mut self.w);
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
        w.fill(0.0);
        for c in 0..m {
            for e in 0..m {
                let s_ec = s_inv[(e, c)];
                let (ue, wc) = (&u[e * len..(e + 1) * len], &mut w[c * len..(c + 1) * len]);
                for (wi, ui) in wc.iter_mut().zip(ue) {
                    *wi += ui * s_ec;
                }
            }
        }
        let nu = y - a0 - a * &self.z;
        // log N(y; A0 + A m, S) − log N(y; 0, R/dt): the exact predictive density against
        // the no-signal model (the 2π terms and the Jacobian of Δy = y dt cancel).
        self.loglik += 0.5
            * ((y.transpose() * r_dt_inv * y)[(0, 0)] + r_dt_logdet
                - (nu.transpose() * &s_inv * &nu)[(0, 0)]
                - s_logdet);
        for c in 0..m {
            let wc = &w[c * len..(c + 1) * len];
            for (zi, wi) in self.z.iter_mut().zip(&wc[..n]) {
                *zi += wi * nu[c];
            }
            for (lag, wi) in self.lags.iter_mut().zip(&wc[n..]) {
                *lag += wi * nu[c];
            }
        }
        // The symmetric rank-M correction on the lower triangle, column by column.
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

        // Predict: z_{k+1} = z_k + f(z_k, z_{k-d}) dt; the oldest slot (z_{k-d}) then takes
        // the delayed components of z_k.
        let slot = k % d;
        let first = n + slot * r; // the oldest slot's first index in X
        let z = self.z.clone();
        let mut zd = VectorOf::<D>::zeros_generic(nd, nalgebra::U1);
        for (c, &comp) in self.delayed.iter().enumerate() {
            zd[comp] = self.lags[slot * r + c];
        }
        let a2 = self.model.a2();
        let f0 = MatrixOf::<D, D>::identity_generic(nd, nd) + (&f.a1 + a2.dot_delayed(&zd)) * dt;
        let f1 = (&f.a1d + a2.dot_current(&z)) * dt; // only the delayed columns are non-zero
        let z_next = &z + self.model.drift(f, &z, &zd) * dt;
        // rows[:, b] = Cov(z_{k+1}, X_b) = F0 Σ[z, b] + F1 Σ[w_{k-d}, b], for every b.
        let rows = &mut self.rows;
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
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "m is not finite",
            });
        }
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
        for (c, &comp) in self.delayed.iter().enumerate() {
            self.lags[slot * r + c] = z[comp];
        }
        self.z = z_next;
        self.out_p = corner;
        self.k += 1;
        Ok(())
    }
}

impl<D: Dim, O: Dim, C: Coefficients<D, O>> DelayModel<D, O, C>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The indices of the delayed state that the drift reads (columns of `a1d`, `k` of `a2`).
    pub(crate) fn delayed_components(&self, t: f64) -> Vec<usize> {
        let a1d = self.coefficients().a1d(t);
        delayed_components(self.dims().0.value(), |i, k| a1d[(i, k)], self.a2().terms())
    }
}

/// The components `k` of `z(t-h)` that a drift with delayed linear term `a1d` and bilinear
/// terms `a2` reads: a non-zero column of `a1d`, or the delayed index of a term of `a2`.
pub(crate) fn delayed_components(
    n: usize,
    a1d: impl Fn(usize, usize) -> f64,
    a2: &[crate::model::A2Term],
) -> Vec<usize> {
    (0..n)
        .filter(|&k| (0..n).any(|i| a1d(i, k) != 0.0) || a2.iter().any(|t| t.k == k))
        .collect()
}

/// `S⁻¹` and `log det S` of a symmetric positive definite `S`, by one Cholesky factorisation.
fn inverse_and_logdet<O: Dim>(s: MatrixOf<O, O>, what: &str) -> Result<(MatrixOf<O, O>, f64)>
where
    DefaultAllocator: nalgebra::allocator::Allocator<O, O> + nalgebra::allocator::Allocator<O>,
{
    let chol = s
        .cholesky()
        .ok_or_else(|| Error::NotPositiveDefinite { what: what.into() })?;
    let logdet = 2.0
        * chol
            .l_dirty()
            .diagonal()
            .iter()
            .map(|v| v.ln())
            .sum::<f64>();
    Ok((chol.inverse(), logdet))
}

super::runtime::reference_estimator!(DelayEkf {
    mean: z,
    cov: out_p
});
