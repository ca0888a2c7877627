//! The Chandrasekhar recursions of the linear EKF (model.md §8): the gain propagated
//! through the low-rank change of the covariance, from the prior or the stationary law.

use super::*;

/// The factors of `Σ_{k+1} − Σ_k = L M Lᵀ` and their scratch (column-major).
#[derive(Debug, Clone, Default)]
pub(super) struct Chandrasekhar {
    /// `α` columns of `len`.
    pub(super) l: Vec<f64>,
    /// `α x α`.
    pub(super) m: Vec<f64>,
    /// `H L` (`M x α`), `T = M (H L)ᵀ` (`α x M`), the next `M`.
    pub(super) hl: Vec<f64>,
    pub(super) t: Vec<f64>,
    pub(super) next_m: Vec<f64>,
    pub(super) alpha: usize,
}

impl<D: Dim, O: Dim> DelayEkf<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The Chandrasekhar step of a linear model (model.md §8): the update and the mean's
    /// prediction with `W_k = Ū_k S_k⁻¹`, then the gain's recursion, in the lags' ages
    /// (oldest first: there the transition `F` is the same at every step)
    /// `Ū_{k+1} = Ū_k + L M (H L)ᵀ`, `S_{k+1} = S_k + H L M (H L)ᵀ`,
    /// `M_{k+1} = M + M (H L)ᵀ S_k⁻¹ H L M`, `L_{k+1} = F_{k+1} (L − W_{k+1} H L)`.
    pub(super) fn chandrasekhar_step(&mut self, y: &VectorOf<O>) -> Result<()> {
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
                period: 0,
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
            transition(lb, n, &self.delayed, &self.f0, &self.reads);
        }
        self.out_p = p_next;
        self.k += 1;
        Ok(())
    }

    /// `W = Ū S⁻¹` into [`DelayEkf::w`].
    pub(super) fn w_from_u(&mut self, s_inv: &MatrixOf<O, O>) {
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
    pub(super) fn chandrasekhar_start(&mut self) -> Result<()> {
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
                    transition(l, n, &self.delayed, &self.f0, &self.reads);
                }
            }
            c.l[(n + j) * len + j] = 1.0;
            for i in 0..n {
                c.m[j * alpha + i] = filtered[(i, j)];
                c.m[(n + j) * alpha + n + i] = self.q_step[(i, j)];
                c.m[(2 * n + j) * alpha + 2 * n + i] = -p0[(i, j)];
            }
        }
        self.w_from_u(&s_inv);
        self.s_inv = s_inv;
        self.s_logdet = s_logdet;
        Ok(())
    }

    /// [`DelayEkf::chandrasekhar_start`] from the stationary law held in the triangle.
    pub(super) fn chandrasekhar_start_stationary(&mut self) -> Result<()> {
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
            transition(l, n, &self.delayed, &self.f0, &self.reads);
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
    pub(super) fn return_to_full_recursion(&mut self) -> Result<()> {
        let (target, since) = match self.phase {
            Phase::Full => return Ok(()),
            Phase::Chandrasekhar => (self.k, None),
            Phase::Steady { since, .. } => (since, Some(since)),
        };
        // the reads are taken out for the replay and put back (no allocation)
        let (f0, reads) = (self.f0.clone(), std::mem::take(&mut self.reads));
        let replayed = self.replay_sigma(target, since, &f0, &reads);
        self.reads = reads;
        let since = replayed?;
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

    /// The covariance recursion of [`DelayEkf::return_to_full_recursion`] replayed from
    /// the step the triangle holds to `target` (and the steps with nothing observed
    /// after a periodic steady state's `since`): the step the lags are relabelled from.
    fn replay_sigma(
        &mut self,
        target: usize,
        since: Option<usize>,
        f0: &MatrixOf<D, D>,
        reads: &[LagRead<D>],
    ) -> Result<Option<usize>> {
        if let Some(from) = self.phase.sigma_at() {
            let a = self.frame.obs_a.clone();
            let r_dt = self.r_dt.clone();
            for j in from..target {
                self.gain_from_sigma(&a, &r_dt, j)?;
                self.correct_sigma();
                let slot = (j + self.offset) % self.d;
                self.predict_sigma(slot, f0, reads, j)?;
            }
        }
        // a periodic steady state: the frozen triangle is the step after a sample's;
        // the steps with nothing observed since that sample, replayed (predictions alone)
        let since = since.map(|since| since + self.blind_run);
        if let (Phase::Steady { since: from, .. }, Some(to)) = (self.phase, since) {
            for j in from..to {
                let slot = (j + self.offset) % self.d;
                self.predict_sigma(slot, f0, reads, j)?;
            }
        }
        Ok(since)
    }
}
