//! Where a constant's information comes from (model.md §9, "Information that rests on one
//! sample"): the log-density of each sample, and the share of the observed information
//! that the most informative one carries.

use super::*;
use crate::run::{Cancellable, Row, Sink};

/// The share of a constant's observed information above which it is said to rest on one
/// sample: with more than three quarters in one sample, the record without it would give
/// a standard error more than twice as large (`1/√(1 − 3/4) = 2`, the other constants held: the share is of the diagonal of the information).
pub const ONE_SAMPLE_SHARE: f64 = 0.75;

/// The step of the second differences of the samples' log-densities along a constant, in
/// its own standard errors (of the optimiser's coordinate): a tenth, local on the scale the
/// record measures it on, and far above the rounding of the running `ℓ`.
#[cfg(feature = "optimise")]
const SHARE_STEP_IN_SE: f64 = 0.1;

/// The sample that carries the largest share of one constant's observed information.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InformationShare {
    /// The sample's row in the record and its time.
    pub row: usize,
    /// `t_row`.
    pub time: f64,
    /// Its curvature `−∂²ℓ_row/∂u²` over the record's `−∂²ℓ/∂u²` (`u` the optimiser's
    /// coordinate: the value, or its logarithm for a scale or an intensity), the others
    /// held; above 1 where the rest of the record curves the other way.
    pub share: f64,
    /// Whether it is the first sample that enters `ℓ` (after a diffuse start's burn-in):
    /// the one the prior's `p0` alone predicts.
    pub first: bool,
}

/// A run's `ℓ` before each row: the estimator's running log-likelihood as the run layer
/// hands it row by row (the row's sample not yet consumed), cancellable.
struct RunningLoglik<'a> {
    cancel: Cancellable<'a>,
    before: Vec<f64>,
}

impl Sink for RunningLoglik<'_> {
    type Error = Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        self.cancel.check()?;
        self.before
            .push(row.estimate(0).map_or(f64::NAN, |e| e.loglik()));
        Ok(())
    }
}

impl Problem {
    /// The log-density `ℓ_k` of each sample of the record at `delay` and the constants
    /// `values` (model.md §9): the estimator's term of sample `k` plus its no-signal
    /// density, so that `Σ_k ℓ_k` is [`Problem::loglik`]'s value; 0 for a row with nothing
    /// observed and for the rows of a diffuse start's burn-in.
    pub fn sample_logliks(&self, delay: f64, values: &[f64]) -> Result<Vec<f64>> {
        let (ext, mut est) = self.evaluation_at(delay, values)?;
        let steps = self.record.steps();
        let mut sink = RunningLoglik {
            cancel: Cancellable::new(self.cancel.as_deref()),
            before: Vec::with_capacity(steps + 1),
        };
        let outcome =
            crate::run::run::<_, _, Error>(&mut &self.record, &mut est, steps, &mut sink)?;
        if let Some(Some(failure)) = outcome.failures.into_iter().next() {
            return Err(failure.error);
        }
        let [est] = &est;
        let burn = est.loglik_burn_rows();
        let no_signal = self.no_signal_terms(&ext.obs_b, self.record.dt(), burn)?;
        Ok(no_signal
            .iter()
            .enumerate()
            .map(
                |(k, ns)| match (sink.before.get(k), sink.before.get(k + 1)) {
                    (Some(a), Some(b)) => b - a + ns,
                    _ => f64::NAN,
                },
            )
            .collect())
    }

    /// Per constant, the sample that carries the largest share of its observed
    /// information at `delay` and the optimum `mle` (model.md §9, "Information that rests
    /// on one sample"): the second differences of every `ℓ_k` along the constant's
    /// coordinate, a tenth of its standard error either side, two runs of the estimator a
    /// constant and one at the optimum. `None` for a constant without a standard error or
    /// whose curvature over the record is not positive there, and for every constant if
    /// the estimator refuses a run or the likelihood is a Monte Carlo estimate; an
    /// interrupt is an error ([`Error::Cancelled`]).
    #[cfg(feature = "optimise")]
    pub(super) fn information_shares(
        &self,
        delay: f64,
        mle: &Mle,
    ) -> Result<Vec<Option<InformationShare>>> {
        let p = mle.values.len();
        let noisy = self.spec.estimator.descriptor().likelihood() == Likelihood::MonteCarlo;
        // a refusal leaves the shares unknown; an interrupt stops the fit
        let known = |r: Result<Vec<f64>>| match r {
            Err(Error::Cancelled) => Err(Error::Cancelled),
            other => Ok(other.ok()),
        };
        let centre = match noisy {
            true => None,
            false => known(self.sample_logliks(delay, &mle.values))?,
        };
        let Some(centre) = centre else {
            return Ok(vec![None; p]);
        };
        let first = centre.iter().position(|l| *l != 0.0);
        let u = self.to_internal(&mle.values);
        let mut shares = vec![None; p];
        for (i, share) in shares.iter_mut().enumerate() {
            // the standard error of u_i: se / value for a scale or an intensity
            let Some(se_u) = mle.se[i]
                .map(|se| {
                    if self.positive[i] {
                        se / mle.values[i]
                    } else {
                        se
                    }
                })
                .filter(|s| s.is_finite() && *s > 0.0)
            else {
                continue;
            };
            let h = SHARE_STEP_IN_SE * se_u;
            // −(ℓ_k(u + h) − 2 ℓ_k(u) + ℓ_k(u − h)) / h², one run at a time
            let mut curvature: Vec<f64> = centre.iter().map(|c| 2.0 * c).collect();
            let mut refused = false;
            for step in [h, -h] {
                let mut v = u.clone();
                v[i] += step;
                match known(self.sample_logliks(delay, &self.to_values(&v)))? {
                    Some(terms) => curvature.iter_mut().zip(terms).for_each(|(c, t)| *c -= t),
                    None => refused = true,
                }
            }
            if refused {
                continue;
            }
            curvature.iter_mut().for_each(|c| *c /= h * h);
            let total: f64 = curvature.iter().filter(|c| c.is_finite()).sum();
            let most = curvature
                .iter()
                .enumerate()
                .filter(|(_, c)| c.is_finite())
                .max_by(|a, b| a.1.total_cmp(b.1));
            if let Some((row, &c)) = most.filter(|_| total > 0.0) {
                *share = Some(InformationShare {
                    row,
                    time: self.record.grid().time(row),
                    share: c / total,
                    first: Some(row) == first,
                });
            }
        }
        Ok(shares)
    }
}
