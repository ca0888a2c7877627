//! The profile likelihood over candidate delays, each warm-started from a neighbour.

use super::*;

/// A profile: each candidate delay with its optimum, or why the estimator failed there
/// (one row of a joint profile).
pub type ProfileRow = Vec<(f64, Result<Mle>)>;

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

/// How much more likely (in `ℓ`) a neighbour's optimum must be at a candidate than the
/// candidate's own for [`Problem::profile`] to maximise it again from there: far below
/// what moves an interval (`χ²₁(0.95)/2 = 1.92`), above the optimiser's tolerance.
const MODE_TOLERANCE: f64 = 1e-3;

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
        if self.constants.is_empty()
            && self.spec.estimator.variant().is_some()
            && self.profiled == DelayKind::State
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
        self.profile_consistent(points)
    }

    /// The profile over `delays` with each candidate's optimiser started from the optimum
    /// at the same candidate of `previous` (the neighbouring row of a joint profile, at
    /// the next candidate of the other delay) by [`Problem::maximise_near`], in parallel
    /// with the `parallel` feature; a candidate with no optimum there, or whose start
    /// fails, is started from [`Problem::start`]; with constants to fit, the first
    /// candidate is also started from there, and keeps the better of its two optima. Then made consistent along the
    /// row as [`Problem::profile`] is. The result does not depend on the number of threads.
    pub fn profile_from(
        &self,
        delays: &[f64],
        previous: &[(f64, Result<Mle>)],
    ) -> Result<Vec<(f64, Result<Mle>)>> {
        let optimum = |k: usize| previous.get(k).and_then(|(_, r)| r.as_ref().ok());
        let one = |(j, &d): (usize, &f64)| {
            let near = optimum(j);
            // the curvature of the nearest candidate of that row that has a full one
            let curvature = (0..previous.len())
                .filter_map(|k| optimum(k).map(|m| (k, m)))
                .filter(|(_, m)| self.has_full_covariance(m))
                .min_by_key(|(k, _)| k.abs_diff(j))
                .map(|(_, m)| m);
            let mut mle = match near {
                Some(m) => self.maximise_near(d, m, curvature),
                None => self.maximise_from(d, None),
            };
            if near.is_some() && matches!(&mle, Err(e) if !matches!(e, Error::Cancelled)) {
                mle = self.maximise_from(d, None);
            } else if j == 0 && near.is_some() && !self.constants.is_empty() {
                // every row also starts one cell afresh, as a profile does: a mode the row
                // before did not reach (the better of the two is kept)
                match self.maximise_from(d, None) {
                    Ok(cold)
                        if mle
                            .as_ref()
                            .is_ok_and(|m| cold.evaluation.loglik > m.evaluation.loglik) =>
                    {
                        mle = Ok(cold);
                    }
                    Err(Error::Cancelled) => mle = Err(Error::Cancelled),
                    _ => {}
                }
            }
            self.counters.candidates.fetch_add(1, Ordering::Relaxed);
            (d, mle)
        };
        #[cfg(feature = "parallel")]
        let points = {
            use rayon::prelude::*;
            delays.par_iter().enumerate().map(one).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let points = delays.iter().enumerate().map(one).collect();
        self.profile_consistent(points)
    }

    /// The profile made the maximum over the modes its candidates found (model.md §9,
    /// "The profile over several modes"): a profile is `ℓ_p(h_i) = max_θ ℓ(h_i, θ)`, so
    /// it holds `ℓ_p(h_i) ≥ ℓ(h_i, θ̂(h_j))` for every other candidate `j`. Where a
    /// neighbour's optimum is more likely at `h_i` than `h_i`'s own (the optimiser there
    /// stayed in another mode of the constants' likelihood, or the start of a
    /// [`WARM_RUN`] began in one), `h_i` is maximised again from that optimum and keeps
    /// the better of the two; the passes repeat over the candidates changed, so that a
    /// mode found at one candidate spreads along the profile as far as it is the higher.
    /// A check costs one evaluation per pair of neighbours; a profile whose candidates
    /// agree costs nothing more. Each pass runs from the previous pass's optima (in
    /// parallel with the `parallel` feature), so the result does not depend on the number
    /// of threads. A Monte Carlo objective ([`Mle::noisy`]) is left as it is.
    pub(super) fn profile_consistent(
        &self,
        mut points: Vec<(f64, Result<Mle>)>,
    ) -> Result<Vec<(f64, Result<Mle>)>> {
        let noisy = points
            .iter()
            .any(|(_, r)| r.as_ref().is_ok_and(|m| m.noisy));
        if self.constants.is_empty() || noisy {
            return Ok(points);
        }
        let n = points.len();
        let mut dirty = vec![true; n];
        // each pass raises some ℓ_p(h_i) strictly; the bound only guards a cycle of
        // refits that a tolerance of the optimiser could make
        for _ in 0..2 * n {
            let values = |j: usize| -> Option<&[f64]> {
                points[j].1.as_ref().ok().map(|m| m.values.as_slice())
            };
            // the candidates next to a changed one, with the neighbours' optima to try
            let work: Vec<(usize, Vec<&[f64]>)> = (0..n)
                .filter_map(|i| {
                    let near = [i.checked_sub(1), (i + 1 < n).then_some(i + 1)];
                    let starts: Vec<&[f64]> = near
                        .into_iter()
                        .flatten()
                        .filter(|&j| dirty[j])
                        .filter_map(values)
                        .collect();
                    (!starts.is_empty()).then_some((i, starts))
                })
                .collect();
            if work.is_empty() {
                break;
            }
            let better = |(i, starts): &(usize, Vec<&[f64]>)| -> Result<Option<(usize, Mle)>> {
                let (h, own) = (&points[*i].0, &points[*i].1);
                let mut best = own.as_ref().ok().map(|m| m.evaluation.loglik);
                let mut found = None;
                for start in starts {
                    let at = match self.loglik(*h, start) {
                        Ok(e) => e.loglik,
                        Err(Error::Cancelled) => return Err(Error::Cancelled),
                        Err(_) => continue,
                    };
                    if best.is_some_and(|b| at <= b + MODE_TOLERANCE) {
                        continue;
                    }
                    match self.maximise_from(*h, Some(start)) {
                        Ok(m) if best.is_none_or(|b| m.evaluation.loglik > b) => {
                            best = Some(m.evaluation.loglik);
                            found = Some(m);
                        }
                        Err(Error::Cancelled) => return Err(Error::Cancelled),
                        _ => {}
                    }
                }
                Ok(found.map(|m| (*i, m)))
            };
            #[cfg(feature = "parallel")]
            let found: Vec<Option<(usize, Mle)>> = {
                use rayon::prelude::*;
                work.par_iter().map(better).collect::<Result<_>>()?
            };
            #[cfg(not(feature = "parallel"))]
            let found: Vec<Option<(usize, Mle)>> =
                work.iter().map(better).collect::<Result<_>>()?;
            dirty.fill(false);
            for (i, m) in found.into_iter().flatten() {
                points[i].1 = Ok(m);
                dirty[i] = true;
            }
        }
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
