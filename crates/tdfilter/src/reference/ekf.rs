//! The delay-augmented (extended) Kalman filter.

use crate::error::{Error, Result};
use crate::filter::{Grid, Prior, all_finite};
use crate::model::{Alloc, Coefficients, DelayModel, Frame, MatrixOf, VectorOf};
use nalgebra::{DMatrix, DefaultAllocator, Dim};

/// Kalman filter of the augmented state `X_k = [z_k, z_{k-1}, .., z_{k-d}]` (model.md §4 model),
/// linearised at the estimate where `a2 != 0`.
///
/// Transition: `z_{k+1} = z_k + f(z_k, z_{k-d}) dt + G ΔW`, the rest of `X` shifts.
/// Linearised: `F0 = I + (a1 + a2 · z_{k-d}) dt` on `z_k`, `F1 = (a1d + a2 ∘ z_k) dt` on
/// `z_{k-d}`. Measurement: `y_k = A0 + A z_k + noise(R/dt)`.
///
/// **Shift structure.** The `L = d+1` blocks of `X` live in a ring of slots; the shift is
/// a change of the slot index, never a copy, and the dense `(NL)²` transition product is
/// never formed: the prediction rewrites one block row (`O(L N³)`), the measurement
/// update is a rank-`M` correction of the whole covariance (`O((N L)² M)`), which
/// dominates. **Memory:** the covariance, `(N L)²` doubles — 72 MB for `N = 3`,
/// `d = 1000`; 1.8 GB for the paper's example (`d = 5000`), where this reference is
/// impractical and the particle filter serves instead.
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
    /// The mean of slot `s`.
    mean: Vec<VectorOf<D>>,
    /// Covariance of the slots: block `(a, b)` is `Cov(slot a, slot b)`.
    sigma: DMatrix<f64>,
    /// `R / dt`.
    r_dt: MatrixOf<O, O>,
    /// `(R/dt)⁻¹` and `log det(R/dt)`: the no-signal model of the log-likelihood.
    r_dt_inv: MatrixOf<O, O>,
    r_dt_logdet: f64,
    /// The log-likelihood of the samples consumed so far (model.md §9).
    loglik: f64,
    /// Scratch: `Σ[:, c] Aᵀ` and `Σ[:, c] Aᵀ S⁻¹`.
    u: DMatrix<f64>,
    w: DMatrix<f64>,
    /// The current estimate `z_{k|k-1}` and its covariance (slot `k mod L`).
    out_p: MatrixOf<D, D>,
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
        let frame = Frame::new(&model, t0)?;
        let l = d + 1;
        let nl = n
            .checked_mul(l)
            .filter(|&x| x.checked_mul(x).is_some_and(|e| e <= 1 << 31))
            .ok_or_else(|| Error::Invalid {
                what: "ekf".into(),
                message: format!(
                    "the augmented covariance ({}x{}) is too large",
                    n * l,
                    n * l
                ),
            })?;
        // Slot 0 holds z_0; slots 1..=d hold z_{-1} .. z_{-d} at slots (k mod L): z_{-j} -> L - j.
        let mut mean = vec![prior.m_hist().clone(); l];
        mean[0] = prior.m0().clone();
        let mut sigma = DMatrix::from_vec(
            nl,
            nl,
            crate::history::try_zeros(nl * nl, "the EKF's augmented covariance")?,
        );
        for a in 0..l {
            for b in 0..l {
                sigma
                    .generic_view_mut((a * n, b * n), (nd, nd))
                    .copy_from(prior.p0());
            }
        }
        let b = model.coefficients().obs_b(t0);
        let r_dt = &b * b.transpose() / dt;
        let (r_dt_inv, r_dt_logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
        Ok(Self {
            model,
            frame,
            grid,
            d,
            k: 0,
            mean,
            sigma,
            r_dt,
            r_dt_inv,
            r_dt_logdet,
            loglik: 0.0,
            u: DMatrix::zeros(nl, m),
            w: DMatrix::zeros(nl, m),
            out_p: prior.p0().clone(),
        })
    }

    fn slots(&self) -> usize {
        self.d + 1
    }

    /// The time grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The current step `k`.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The model's dimensions `(N, M)`.
    pub fn model_dims(&self) -> (D, O) {
        self.model.dims()
    }

    /// The estimate of `z_k`.
    pub fn mean(&self) -> &VectorOf<D> {
        &self.mean[self.k % self.slots()]
    }

    /// Its covariance.
    pub fn cov(&self) -> &MatrixOf<D, D> {
        &self.out_p
    }

    /// The log-likelihood of the samples consumed so far (model.md §9).
    pub fn loglik(&self) -> f64 {
        self.loglik
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        8 * (self.sigma.len() + self.u.len() + self.w.len())
            + self.mean.len() * 8 * self.out_p.nrows()
    }

    /// Consume `y_k`: measurement update of `X_k`, then prediction to `X_{k+1}`.
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<()> {
        let (l, k, dt) = (self.slots(), self.k, self.grid.dt());
        let t = self.grid.time(k);
        let (nd, no) = self.model.dims();
        let (n, m) = (nd.value(), no.value());
        let c = k % l;
        let cn = (k + 1) % l; // holds z_{k-d} now, will hold z_{k+1}
        let f = &self.frame;

        // Missing components (model.md §10): their rows of A and A0 and their sample set to
        // zero, R/dt decoupled (identity there), so the update is that of the observed ones.
        let restricted;
        let (a, a0, r_dt, y, r_dt_inv, r_dt_logdet) = if crate::missing::is_complete(y.as_slice()) {
            let a = (&f.obs_a, &f.obs_a0, &self.r_dt, y.clone());
            (a.0, a.1, a.2, a.3, &self.r_dt_inv, self.r_dt_logdet)
        } else {
            let observed = |i: usize| !y[i].is_nan();
            let mut a = f.obs_a.clone();
            let mut a0 = f.obs_a0.clone();
            for i in (0..m).filter(|&i| !observed(i)) {
                a.row_mut(i).fill(0.0);
                a0[i] = 0.0;
            }
            let r_dt = crate::missing::decoupled(&self.r_dt, observed);
            let (inv, logdet) = inverse_and_logdet(r_dt.clone(), "R/dt")?;
            restricted = (a, a0, r_dt, inv);
            let y = crate::missing::filled(no, y.as_slice());
            (
                &restricted.0,
                &restricted.1,
                &restricted.2,
                y,
                &restricted.3,
                logdet,
            )
        };
        let y = &y;
        // Update: S = A Σcc Aᵀ + R/dt, U = Σ[:, c] Aᵀ, X += U S⁻¹ ν, Σ -= U S⁻¹ Uᵀ.
        let scc: MatrixOf<D, D> = self
            .sigma
            .generic_view((c * n, c * n), (nd, nd))
            .into_owned();
        let s = a * scc * a.transpose() + r_dt;
        let (s_inv, s_logdet) =
            inverse_and_logdet(s, "innovation covariance").map_err(|_| Error::Diverged {
                step: k,
                time: t,
                quantity: "the innovation covariance is not positive definite",
            })?;
        let a_dyn = DMatrix::from_column_slice(m, n, a.as_slice());
        self.u
            .gemm(1.0, &self.sigma.columns(c * n, n), &a_dyn.transpose(), 0.0);
        let s_inv_dyn = DMatrix::from_column_slice(m, m, s_inv.as_slice());
        self.w.gemm(1.0, &self.u, &s_inv_dyn, 0.0);
        let nu = y - a0 - a * &self.mean[c];
        // log N(y; A0 + A m, S) − log N(y; 0, R/dt): the exact predictive density against
        // the no-signal model (the 2π terms and the Jacobian of Δy = y dt cancel).
        self.loglik += 0.5
            * ((y.transpose() * r_dt_inv * y)[(0, 0)] + r_dt_logdet
                - (nu.transpose() * &s_inv * &nu)[(0, 0)]
                - s_logdet);
        for (slot, mean) in self.mean.iter_mut().enumerate() {
            let w_slot = self.w.generic_view((slot * n, 0), (nd, no));
            *mean += w_slot * &nu;
        }
        self.sigma.gemm(-1.0, &self.w, &self.u.transpose(), 1.0);

        // Predict: z_{k+1} = z_k + f(z_k, z_{k-d}) dt into slot cn.
        let (z, zd) = (self.mean[c].clone(), self.mean[cn].clone());
        let a2 = self.model.a2();
        let f0 = MatrixOf::<D, D>::identity_generic(nd, nd) + (&f.a1 + a2.dot_delayed(&zd)) * dt;
        let f1 = (&f.a1d + a2.dot_current(&z)) * dt;
        let z_next = &z + self.model.drift(f, &z, &zd) * dt;
        let block = |s: &DMatrix<f64>, i: usize, j: usize| -> MatrixOf<D, D> {
            s.generic_view((i * n, j * n), (nd, nd)).into_owned()
        };
        let corner = {
            let (s00, s0d, sdd) = (
                block(&self.sigma, c, c),
                block(&self.sigma, c, cn),
                block(&self.sigma, cn, cn),
            );
            let cross = &f0 * s0d * f1.transpose();
            &f0 * s00 * f0.transpose()
                + &cross
                + cross.transpose()
                + &f1 * sdd * f1.transpose()
                + &f.q * dt
        };
        for b in 0..l {
            if b == cn {
                continue;
            }
            let new = &f0 * block(&self.sigma, c, b) + &f1 * block(&self.sigma, cn, b);
            self.sigma
                .generic_view_mut((cn * n, b * n), (nd, nd))
                .copy_from(&new);
            self.sigma
                .generic_view_mut((b * n, cn * n), (nd, nd))
                .copy_from(&new.transpose());
        }
        let corner = (&corner + corner.transpose()) * 0.5;
        self.sigma
            .generic_view_mut((cn * n, cn * n), (nd, nd))
            .copy_from(&corner);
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
        if !crate::filter::nonnegative_diagonal(&corner) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "P has a negative variance",
            });
        }
        self.mean[cn] = z_next;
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
        (0..self.dims().0.value())
            .filter(|&k| {
                a1d.column(k).iter().any(|v| *v != 0.0)
                    || self.a2().terms().iter().any(|t| t.k == k)
            })
            .collect()
    }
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
