//! When a Kalman filter's gain has converged (model.md §8, "The steady-state phase").
//!
//! For a time-invariant linear model the Riccati recursion of the `ekf` and of the
//! `erlang-chain` converges: the gain, the innovation covariance and the predicted
//! covariance stop changing, and the filter can step its mean alone with them frozen.
//! [`Convergence`] decides when, from the quantities the step would freeze.

/// The relative distance to the limit admitted when the filter freezes: the change per
/// step, extrapolated geometrically to the limit, of the gain, the innovation covariance
/// and the predicted covariance of `z`, relative to their largest entry (model.md §8).
pub const STEADY_TOLERANCE: f64 = 1e-12;

/// Steps whose changes estimate the rate of convergence.
const WINDOW: usize = 8;

/// A change per step this small is rounding (a few units in the last place of the
/// largest entry): the recursion has reached its fixed point in floating point, whatever
/// the estimated rate.
const ROUNDING: f64 = 4.0 * f64::EPSILON;

/// Watches the quantities a steady-state filter freezes, one step after another.
///
/// [`Convergence::converged`] is true once the relative change per step `δ_k` (the
/// largest entry-wise change over the largest entry) and its geometric rate
/// `ρ = (δ_k / δ_{k-W})^{1/W}` over the last `W = 8` steps put the limit within
/// [`STEADY_TOLERANCE`]: `δ_k ρ / (1 − ρ) <= tol`, or when `δ_k` is at rounding level.
#[derive(Debug, Clone, Default)]
pub(crate) struct Convergence {
    previous: Vec<f64>,
    /// The last `WINDOW + 1` relative changes, oldest first once full.
    changes: Vec<f64>,
}

impl Convergence {
    /// A watcher of `len` quantities, its storage allocated here (not in the steps).
    pub(crate) fn with_capacity(len: usize) -> Self {
        Self {
            previous: Vec::with_capacity(len),
            changes: Vec::with_capacity(WINDOW + 1),
        }
    }

    /// Forget the history (a missing sample, a restart): convergence is judged afresh.
    pub(crate) fn reset(&mut self) {
        self.previous.clear();
        self.changes.clear();
    }

    /// Record this step's quantities; whether they have converged.
    pub(crate) fn converged(&mut self, current: impl Iterator<Item = f64> + Clone) -> bool {
        let scale = current.clone().fold(0.0_f64, |s, v| s.max(v.abs()));
        if self.previous.is_empty() {
            self.previous.extend(current);
            return false;
        }
        let mut change = 0.0_f64;
        let mut count = 0;
        for (p, v) in self.previous.iter_mut().zip(current) {
            change = change.max((v - *p).abs());
            *p = v;
            count += 1;
        }
        if count != self.previous.len() || scale.is_nan() || scale <= 0.0 || !change.is_finite() {
            // a different size (cannot happen in one filter) or nothing finite: start over
            self.reset();
            return false;
        }
        let delta = change / scale;
        if self.changes.len() == WINDOW + 1 {
            self.changes.remove(0);
        }
        self.changes.push(delta);
        if delta <= ROUNDING {
            return true;
        }
        if self.changes.len() < WINDOW + 1 {
            return false;
        }
        let rate = (delta / self.changes[0]).powf(1.0 / WINDOW as f64);
        rate < 1.0 && delta * rate / (1.0 - rate) <= STEADY_TOLERANCE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_geometric_sequence_converges_when_its_limit_is_within_the_tolerance() {
        // x_k = 1 + 0.5^k: the distance to the limit is 0.5^k, the change 0.5^k too.
        let mut c = Convergence::default();
        let mut first = None;
        for k in 0..200 {
            let x = 1.0 + 0.5f64.powi(k);
            if c.converged([x, 2.0].into_iter()) {
                first = Some(k);
                break;
            }
        }
        let k = first.expect("converges");
        // at k the remaining distance 0.5^k / 2 (relative to 2) is within the tolerance,
        // at k - 1 it was not
        assert!(0.5f64.powi(k) / 2.0 <= STEADY_TOLERANCE * 1.01, "k = {k}");
        assert!(0.5f64.powi(k - 1) / 2.0 > STEADY_TOLERANCE, "k = {k}");
    }

    #[test]
    fn a_slow_sequence_is_not_frozen_on_a_small_change_alone() {
        // rate 0.999: a change of 1e-13 per step still leaves 1e-10 to go
        let mut c = Convergence::default();
        for k in 0..10_000 {
            let rest = 0.999f64.powi(k);
            if c.converged([1.0 + rest].into_iter()) {
                assert!(rest <= 2e-12, "frozen with {rest} to go at k = {k}");
                return;
            }
        }
    }

    #[test]
    fn a_reset_starts_over() {
        let mut c = Convergence::default();
        assert!(!c.converged([1.0].into_iter()));
        assert!(c.converged([1.0].into_iter()));
        c.reset();
        assert!(!c.converged([1.0].into_iter()));
    }
}
