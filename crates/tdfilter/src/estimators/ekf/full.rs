//! The full recursion of the EKF: the packed lower triangle of the augmented covariance,
//! its measurement correction and its prediction through the shift and the transition.

use super::*;

/// `v ← F v` for a vector of the augmented state with the lags oldest first
/// (`[z; w_{k-d}, .., w_{k-1}]`), for a linear model: `z ← F0 z + Σ F1_j w_{k-a_j}` over
/// the ring's reads `(a_j, F1_j)` (one, `a = d`, for the paper's single delay of whole
/// steps), the lags move one place older and the newest takes `z`'s delayed components
/// (the old `z`).
pub(super) fn transition<D: Dim>(
    v: &mut [f64],
    n: usize,
    delayed: &[usize],
    f0: &MatrixOf<D, D>,
    reads: &[LagRead<D>],
) where
    DefaultAllocator: nalgebra::allocator::Allocator<D, D>,
{
    let r = delayed.len();
    let d = (v.len() - n).checked_div(r).unwrap_or(0);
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
        for read in reads.iter().filter(|_| r > 0) {
            let base = n + (d - read.age) * r;
            for (c, &comp) in delayed.iter().enumerate() {
                acc += read.f1[(i, comp)] * v[base + c];
            }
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
pub(super) fn add_aged_gain<D: Dim, O: Dim>(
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

impl<D: Dim, O: Dim> DelayEkf<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// `U = Σ[:, z] Aᵀ`, `S = A Σzz Aᵀ + R/dt` and `W = U S⁻¹` from the triangle at step
    /// `k`: `S⁻¹` and `log det S`.
    pub(super) fn gain_from_sigma(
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
    pub(super) fn correct_sigma(&mut self) {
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

    /// The covariance's prediction with `F0` on `z_k` and each read's `F1_j` on
    /// `z_{k-a_j}` (the oldest slot `slot` holds `z_{k-d}`, the slot of age `a` is `slot +
    /// d - a` mod `d`): `Σ_{k+1}` in the triangle; the new covariance of `z_{k+1}` in
    /// [`DelayEkf::out_p`].
    pub(super) fn predict_sigma(
        &mut self,
        slot: usize,
        f0: &MatrixOf<D, D>,
        reads: &[LagRead<D>],
        k: usize,
    ) -> Result<()> {
        let nd = self.model.dims().0;
        let (n, r, len, d) = (nd.value(), self.delayed.len(), self.len(), self.d);
        let first = n + slot * r; // the oldest slot's first index in X
        let base = |read: &LagRead<D>| n + ((slot + d - read.age) % d) * r;
        let (sigma, rows, q_step) = (&mut self.sigma, &mut self.rows, &self.q_step);
        let at = |s: &[f64], i: usize, j: usize| s[packed(len, i, j)];
        // rows[:, b] = Cov(z_{k+1}, X_b) = F0 Σ[z, b] + Σ_j F1_j Σ[w_{k-a_j}, b], for every b.
        for b in 0..len {
            let out = &mut rows[b * n..(b + 1) * n];
            for (i, o) in out.iter_mut().enumerate() {
                let mut acc = 0.0;
                for j in 0..n {
                    acc += f0[(i, j)] * at(sigma, j, b);
                }
                for read in reads {
                    let lag = base(read);
                    for (c, &comp) in self.delayed.iter().enumerate() {
                        acc += read.f1[(i, comp)] * at(sigma, lag + c, b);
                    }
                }
                *o = acc;
            }
        }
        // Cov(z_{k+1}, z_{k+1}) = rows[:, z] F0ᵀ + Σ_j rows[:, w_{k-a_j}] F1_jᵀ + Q dt (or Q_δ).
        let corner = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| {
            let mut acc = q_step[(i, j)];
            for l in 0..n {
                acc += rows[l * n + i] * f0[(j, l)];
            }
            for read in reads {
                let lag = base(read);
                for (c, &comp) in self.delayed.iter().enumerate() {
                    acc += rows[(lag + c) * n + i] * read.f1[(j, comp)];
                }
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
    pub(super) fn full_step(&mut self, y: &VectorOf<O>, complete: bool) -> Result<()> {
        let observed = y.iter().filter(|v| !v.is_nan()).count();
        if complete {
            self.p_sample.copy_from(&self.out_p);
        }
        let update = match observed {
            0 => None,
            _ => Some(self.full_update(y, complete, observed)?),
        };
        self.full_predict(update.filter(|_| complete), observed == 0)?;
        self.blind_run = if observed == 0 { self.blind_run + 1 } else { 0 };
        Ok(())
    }

    /// The full step's measurement update (model.md §8, §10): `S`, the gain, `ℓ`, `X += W
    /// ν`, `Σ -= W Uᵀ`. A sample with nothing observed has `W = 0`, `S = R̃`, a term of
    /// `ℓ` of exactly 0: it changes nothing and is skipped (the steps between samples of
    /// the integration grid, model.md §4).
    fn full_update(
        &mut self,
        y: &VectorOf<O>,
        complete: bool,
        observed: usize,
    ) -> Result<(MatrixOf<O, O>, f64)> {
        let k = self.k;
        let no = self.model.dims().1;
        let m = no.value();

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
        Ok((s_inv, s_logdet))
    }

    /// The full step's prediction (model.md §8); with the `S⁻¹`, `log det S` of a
    /// complete sample's update, the gain watched for convergence — across the steps with
    /// `nothing` observed between the samples of the integration grid, so that the steady
    /// state is periodic there.
    fn full_predict(
        &mut self,
        complete: Option<(MatrixOf<O, O>, f64)>,
        nothing: bool,
    ) -> Result<()> {
        let (k, dt) = (self.k, self.grid.dt());
        let t = self.grid.time(k);
        let nd = self.model.dims().0;
        let (r, d) = (self.delayed.len(), self.d);

        // Predict: z_{k+1} = z_k + f(z_k, z(t_k - h_i)..) dt; the oldest slot (z_{k-d}) then
        // takes the delayed components of z_k.
        let slot = (k + self.offset) % d;
        let z = self.z.clone();
        self.delayed_means(slot);
        let a2 = self.model.a2();
        let mut j0 = &self.frame.a1 + a2.dot_delayed(&self.zd[0]);
        for (term, zd) in self.model.extra_delays().iter().zip(&self.zd[1..]) {
            if !term.a2.terms().is_empty() {
                j0 += term.a2.dot_delayed(zd);
            }
        }
        if let Some(j) = self.model.current_jacobian(&z) {
            j0 += j; // a name in `a`: θ x(t) linearised at the estimate (model.md §8)
        }
        let f0 = match &self.exact {
            Some(exact) => exact.f.clone(), // linear: j0 = a1
            None => MatrixOf::<D, D>::identity_generic(nd, nd) + j0 * dt,
        };
        // F1_i = (a1d_i + a2_i ∘ z) dt of each delayed term (only the delayed columns are
        // non-zero), weighted into the reads of its lags
        let mut reads = std::mem::take(&mut self.step_reads);
        for read in &mut reads {
            let f1 = match read.term {
                0 => (&self.frame.a1d + a2.dot_current(&z)) * dt,
                t => {
                    let term = &self.model.extra_delays()[t - 1];
                    (&term.a1d + term.a2.dot_current(&z)) * dt
                }
            };
            read.f1 = if read.weight == 1.0 {
                f1
            } else {
                f1 * read.weight
            };
        }
        let z_next = self.mean_transition(&z);
        if !all_finite(z_next.as_slice()) {
            return Err(Error::Diverged {
                step: k,
                time: t,
                quantity: "m is not finite",
            });
        }
        let predicted = self.predict_sigma(slot, &f0, &reads, k);
        self.step_reads = reads;
        predicted?;
        let between_samples = nothing && k % self.every != 0;
        if let (true, Some((s_inv, s_logdet))) = (self.steady_allowed(), complete) {
            let p_next = self.out_p.clone();
            if self.watch(&s_inv, &p_next, false) {
                self.phase = Phase::Steady {
                    since: k + 1,
                    sigma_at: k + 1,
                    period: self.every - 1,
                };
                self.p_after.copy_from(&p_next);
                self.s_inv = s_inv;
                self.s_logdet = s_logdet;
            }
        } else if !between_samples {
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
