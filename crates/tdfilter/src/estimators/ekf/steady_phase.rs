//! The steady phase of the linear EKF (model.md §8): once the gain has converged, the mean
//! alone with the frozen gain, and the watch that decides when it has.

use super::*;

impl<D: Dim, O: Dim> DelayEkf<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The steady-state step (model.md §8): `ν`, `X += W ν` with the frozen gain, `ℓ` with
    /// the frozen `S`, then the mean's prediction.
    pub(super) fn steady_step(&mut self, y: &VectorOf<O>) -> Result<()> {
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
        self.blind_run = 0;
        if let Phase::Steady { period: 1.., .. } = self.phase {
            self.out_p.copy_from(&self.p_after);
        }
        Ok(())
    }

    /// A step of a periodic steady state with nothing observed (the integration grid's
    /// steps between samples, model.md §4, §8): the mean's prediction alone; the last one
    /// before a sample leaves `Cov(z)` at the sample's.
    pub(super) fn steady_blind_step(&mut self) -> Result<()> {
        self.predict_mean()?;
        self.k += 1;
        self.blind_run += 1;
        if let Phase::Steady { period, .. } = self.phase
            && self.blind_run == period
        {
            self.out_p.copy_from(&self.p_sample);
        }
        Ok(())
    }

    /// `W` (in [`DelayEkf::w`]; in the slots' layout unless `aged`) into
    /// [`DelayEkf::gain`] with the lags oldest first, and whether it, `S⁻¹` and the
    /// covariance of `z_{k+1}` have converged.
    pub(super) fn watch(
        &mut self,
        s_inv: &MatrixOf<O, O>,
        p_next: &MatrixOf<D, D>,
        aged: bool,
    ) -> bool {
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
}
