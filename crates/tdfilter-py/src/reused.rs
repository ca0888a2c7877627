//! The reuse cache of a scenario's estimators: the estimator of the last `filter` call,
//! restarted or copied by the next that asks for the same one.

use super::*;

/// The estimator a call built, kept for the next call with the same spec and grid: a
/// Theorem 1 filter is restarted instead of rebuilt
/// ([`tdfilter::estimators::RuntimeFilter::restart`]); the others (the EKF, the chain, the
/// particle filter) are kept as a copy made when they were new and copied again
/// ([`tdfilter::estimators::RuntimeFilter::boxed_clone`]). Either is bit for bit the
/// estimator built anew, without building the model's coefficients, prior and storage
/// again, which was most of a short call's cost. One is kept; a call on another thread that
/// finds it taken builds its own. A copy of the scenario starts with none.
#[derive(Default)]
pub(crate) struct Reused(std::sync::Mutex<Option<Kept>>);

/// A kept estimator: the spec and grid it was built for, the estimator, and whether it is
/// a copy never stepped (to be copied again) rather than a used one (to be restarted).
type Kept = (
    EstimatorSpec,
    tdfilter::Grid,
    Box<dyn tdfilter::estimators::RuntimeFilter>,
    bool,
);

impl Clone for Reused {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl Reused {
    /// An estimator for `spec` on `grid` as a new one would start from `prior`: the kept
    /// one restarted or copied when it matches, else `build()`'s (a copy of it kept when it
    /// cannot restart).
    pub(crate) fn estimator(
        &self,
        spec: EstimatorSpec,
        grid: tdfilter::Grid,
        prior: &tdfilter::model::Prior<tdfilter::Dyn>,
        build: impl FnOnce() -> tdfilter::Result<Box<dyn tdfilter::estimators::RuntimeFilter>>,
    ) -> tdfilter::Result<Box<dyn tdfilter::estimators::RuntimeFilter>> {
        if let Ok(mut slot) = self.0.try_lock() {
            match slot.take() {
                Some((s, g, kept, true)) if s == spec && g == grid => {
                    let copy = kept.boxed_clone();
                    *slot = Some((s, g, kept, true));
                    if let Some(copy) = copy {
                        return Ok(copy);
                    }
                }
                Some((s, g, mut used, false)) if s == spec && g == grid => {
                    if used.restart(prior).is_ok() {
                        return Ok(used);
                    }
                }
                other => *slot = other,
            }
        }
        let built = build()?;
        if let Some(copy) = built.boxed_clone()
            && let Ok(mut slot) = self.0.try_lock()
        {
            *slot = Some((spec, grid, copy, true));
        }
        Ok(built)
    }

    /// Keep `used`, built for `spec` on `grid`, for the next call to restart, unless a
    /// copy of a new one is kept for them.
    pub(crate) fn keep(
        &self,
        spec: EstimatorSpec,
        grid: tdfilter::Grid,
        used: Box<dyn tdfilter::estimators::RuntimeFilter>,
    ) {
        if let Ok(mut slot) = self.0.try_lock()
            && !matches!(&*slot, Some((s, g, _, true)) if *s == spec && *g == grid)
        {
            *slot = Some((spec, grid, used, false));
        }
    }
}
