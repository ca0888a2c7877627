//! The profile likelihood over candidate delays, each warm-started from a neighbour.

use super::*;

/// `ℓ` at each candidate of a profile (−∞ where the estimator failed).
pub(super) fn profile_loglik(points: &[(f64, Result<Mle>)]) -> Vec<f64> {
    points
        .iter()
        .map(|(_, r)| {
            r.as_ref()
                .map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)
        })
        .collect()
}

/// Consecutive candidate delays whose optimisers start from their neighbour's optimum
/// ([`Problem::profile`]): the unit of parallel work.
pub const WARM_RUN: usize = 8;

impl Problem {
    /// The profile over `delays`: at each, the maximum over the constants (or the one
    /// evaluation without constants); a delay whose estimator fails has `ℓ = −∞` and its
    /// error. Runs of [`WARM_RUN`] consecutive candidates run in parallel (rayon) with the
    /// `parallel` feature; within a run, each candidate's optimiser starts from its
    /// neighbour's optimum (the first from [`Problem::start`]), so the result does not
    /// depend on the number of threads. A candidate whose warm start fails (a neighbour's
    /// optimum where this delay's model is refused, e.g. not stationary) is started again
    /// from [`Problem::start`]; only what fails from there too is a failed candidate.
    pub fn profile(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        if self.constants.is_empty() && self.spec.estimator.variant().is_some() && !self.input_delay
        {
            return self.profile_restarting(delays);
        }
        let run = |run: &[f64]| {
            let mut start: Option<Vec<f64>> = None;
            run.iter()
                .map(|&d| {
                    let mut mle = self.maximise_from(d, start.as_deref());
                    if start.is_some() && matches!(&mle, Err(e) if !matches!(e, Error::Cancelled)) {
                        mle = self.maximise_from(d, None);
                    }
                    if let Ok(m) = &mle {
                        start = Some(m.values.clone()).filter(|v| !v.is_empty());
                    }
                    self.counters.candidates.fetch_add(1, Ordering::Relaxed);
                    (d, mle)
                })
                .collect::<Vec<_>>()
        };
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_chunks(WARM_RUN).flat_map_iter(run).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = delays.chunks(WARM_RUN).flat_map(run).collect();
        Ok(points)
    }

    /// [`Problem::profile`] without constants for a Theorem 1 filter: one filter per
    /// worker, built for the longest candidate and restarted for each
    /// ([`crate::estimators::RuntimeFilter::restart_with_delay`]), so that a candidate allocates
    /// no filter storage. Bit-identical to building one per candidate (tested).
    pub(super) fn profile_restarting(&self, delays: &[f64]) -> Result<Vec<(f64, Result<Mle>)>> {
        let longest = delays.iter().copied().fold(0.0, f64::max);
        let ext = extend(&self.system_with(longest.max(self.delay()), &[]))?;
        let (grid, dt) = (self.record.grid(), self.record.dt());
        let spec = self.spec.horizon(self.record.steps());
        let one = |slot: &mut Option<Box<dyn RuntimeFilter>>, &h: &f64| {
            let run = |slot: &mut Option<Box<dyn RuntimeFilter>>| -> Result<Mle> {
                self.check_cancel()?;
                let d = crate::model::delay_steps(h, dt)?;
                let est = match slot {
                    Some(est) => est,
                    None => slot.insert(runtime_estimator(&ext, &self.prior, grid, spec)?),
                };
                est.restart_with_delay(&self.prior, d)?;
                self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
                let evaluation = self.consume(slot.as_mut_slice(), &ext)?;
                Ok(Mle::without_constants(evaluation))
            };
            let point = (h, run(slot));
            self.counters.candidates.fetch_add(1, Ordering::Relaxed);
            point
        };
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_iter().map_init(|| None, one).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = {
            let mut slot = None;
            delays.iter().map(|h| one(&mut slot, h)).collect()
        };
        Ok(points)
    }
}
