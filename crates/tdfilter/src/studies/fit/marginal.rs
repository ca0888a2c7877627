//! The constants' uncertainty with the delay's (model.md §9, "The constants' intervals
//! with a profiled delay").
//!
//! The observed information at the best candidate is that of the constants *with the
//! delay held there*: its intervals condition on `ĥ`. Where the constants move with the
//! delay (a delayed gain with its delay, a time constant with a dead time) the marginal
//! law is wider. For the Gaussian approximation of `ℓ` in `(θ, h)`, with `I` its
//! information, the profile's maximiser moves as `∂θ̂/∂h = −I_θθ⁻¹ I_θh` and the profile's
//! curvature is `c = −ℓ_p''(ĥ) = I_hh − I_hθ I_θθ⁻¹ I_θh`, so the block of `I⁻¹`
//! (Schur's complement) is
//!
//! ```text
//! Cov(θ̂) = I_θθ⁻¹ + (∂θ̂/∂h) (∂θ̂/∂h)ᵀ / c
//! ```
//!
//! — the conditional covariance plus what the delay's uncertainty carries into the
//! constants. Both new terms come from the profile already computed: `θ̂` and `ℓ` at the
//! best candidate and its two neighbours, through the parabola in each (its slope at `ĥ`,
//! its curvature). Where the profile has no curvature there (`c <= 0`: flat or convex) the
//! delay does not bound the constants that move with it: they get no interval, and a
//! warning says so.

use super::*;

/// The three candidates the profile's local shape is read from: the best and its two
/// neighbours, or the three nearest the best at an end of the range.
fn around(best: usize, n: usize) -> Option<[usize; 3]> {
    match (best, n) {
        (_, 0..=2) => None,
        (0, _) => Some([0, 1, 2]),
        (b, n) if b + 1 == n => Some([b - 2, b - 1, b]),
        (b, _) => Some([b - 1, b, b + 1]),
    }
}

/// The derivative at `x` of the parabola through `(xs[k], ys[k])` (Lagrange's form).
fn parabola_slope(xs: [f64; 3], ys: [f64; 3], x: f64) -> f64 {
    let [x0, x1, x2] = xs;
    let [y0, y1, y2] = ys;
    y0 * ((x - x1) + (x - x2)) / ((x0 - x1) * (x0 - x2))
        + y1 * ((x - x0) + (x - x2)) / ((x1 - x0) * (x1 - x2))
        + y2 * ((x - x0) + (x - x1)) / ((x2 - x0) * (x2 - x1))
}

/// The second derivative of the same parabola.
fn parabola_curvature(xs: [f64; 3], ys: [f64; 3]) -> f64 {
    let [x0, x1, x2] = xs;
    let [y0, y1, y2] = ys;
    2.0 * (y0 / ((x0 - x1) * (x0 - x2))
        + y1 / ((x1 - x0) * (x1 - x2))
        + y2 / ((x2 - x0) * (x2 - x1)))
}

impl Problem {
    /// `mle` (at the best candidate `best` of the profile `points` over `delays`) with
    /// the delay's uncertainty in its standard errors, intervals and correlations (module
    /// docs); a warning where the profile cannot bound them.
    pub(super) fn marginal_over_delay(
        &self,
        mut mle: Mle,
        delay: &DelayEstimate,
        points: &[(f64, Result<Mle>)],
        best: usize,
        warnings: &mut Vec<Warning>,
    ) -> Mle {
        let p = mle.values.len();
        if p == 0 || mle.noisy {
            return mle;
        }
        // the optimiser's coordinates: the value, or its logarithm for a scale
        let work = |i: usize, v: f64| if self.positive[i] { v.ln() } else { v };
        let triple = around(best, points.len()).and_then(|idx| {
            let at = idx.map(|k| (points[k].0, points[k].1.as_ref().ok()));
            match at {
                [(h0, Some(m0)), (h1, Some(m1)), (h2, Some(m2))] => {
                    Some(([h0, h1, h2], [m0, m1, m2]))
                }
                _ => None,
            }
        });
        let what = if self.input_delay {
            "dead time τ"
        } else {
            "delay h"
        };
        let Some((hs, ms)) = triple else {
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "the constants' intervals are conditional on the {what} (too few candidates around the best to carry its uncertainty into them, model.md §9): profile a range with neighbours on both sides"
            )));
            return mle;
        };
        let ls = ms.map(|m| m.evaluation.loglik);
        let curvature = -parabola_curvature(hs, ls);
        let slope: Vec<f64> = (0..p)
            .map(|i| parabola_slope(hs, ms.map(|m| work(i, m.values[i])), delay.estimate))
            .collect();
        let with_se: Vec<usize> = (0..p).filter(|&i| mle.se[i].is_some()).collect();
        let moves = |i: usize| slope[i].is_finite() && slope[i] != 0.0;
        if !(curvature.is_finite() && curvature > 0.0) {
            let names: Vec<String> = with_se
                .iter()
                .filter(|&&i| moves(i))
                .map(|&i| self.constants[i].to_string())
                .collect();
            for &i in with_se.iter().filter(|&&i| moves(i)) {
                mle.se[i] = None;
                mle.ci95[i] = None;
            }
            if let Some(c) = &mut mle.correlation {
                for i in (0..p).filter(|&i| moves(i)) {
                    c.row_mut(i).fill(f64::NAN);
                    c.column_mut(i).fill(f64::NAN);
                }
            }
            if !names.is_empty() {
                warnings.push(Warning::new(WarningKind::Identification, format!(
                    "{} move{} with the {what}, whose profile has no curvature at its best candidate: the record does not bound {} together with the {what}, so no interval is given (one conditional on the {what} would be too narrow, model.md §9)",
                    names.join(", "),
                    if names.len() == 1 { "s" } else { "" },
                    if names.len() == 1 { "it" } else { "them" }
                )));
            }
            return mle;
        }
        // the conditional covariance in the optimiser's coordinates, from se and the
        // correlations
        let se_work = |i: usize| {
            mle.se[i].map(|s| {
                if self.positive[i] {
                    s / mle.values[i]
                } else {
                    s
                }
            })
        };
        let corr = mle.correlation.clone();
        let mut new_corr = DMatrix::from_element(p, p, f64::NAN);
        let cov = |i: usize, j: usize| -> f64 {
            let (Some(si), Some(sj)) = (se_work(i), se_work(j)) else {
                return f64::NAN;
            };
            let r = if i == j {
                1.0
            } else {
                corr.as_ref().map_or(f64::NAN, |c| c[(i, j)])
            };
            r * si * sj + slope[i] * slope[j] / curvature
        };
        let full = DMatrix::from_fn(p, p, cov);
        let marginal: Vec<Option<f64>> = (0..p)
            .map(|i| {
                Some(full[(i, i)])
                    .filter(|v| v.is_finite() && *v >= 0.0)
                    .map(f64::sqrt)
            })
            .collect();
        for &i in &with_se {
            let Some(su) = marginal[i] else { continue };
            let u = work(i, mle.values[i]);
            let (lo, hi) = (u - 1.96 * su, u + 1.96 * su);
            if self.positive[i] {
                mle.se[i] = Some(mle.values[i] * su);
                mle.ci95[i] = Some((lo.exp(), hi.exp()));
            } else {
                mle.se[i] = Some(su);
                mle.ci95[i] = Some((lo, hi));
            }
            for &j in &with_se {
                if let Some(sj) = marginal[j] {
                    new_corr[(i, j)] = full[(i, j)] / (su * sj);
                }
            }
        }
        if mle.correlation.is_some() {
            mle.correlation = Some(new_corr);
        }
        mle
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parabola_through_three_points_has_their_slope_and_curvature() {
        // y = 3 − 2 (x − 1.2)²: slope at 1.5 is −1.2, curvature −4
        let f = |x: f64| 3.0 - 2.0 * (x - 1.2) * (x - 1.2);
        let xs = [1.0, 1.1, 1.3];
        let ys = xs.map(f);
        assert!((parabola_slope(xs, ys, 1.5) + 1.2).abs() < 1e-12);
        assert!((parabola_curvature(xs, ys) + 4.0).abs() < 1e-12);
        assert_eq!(around(0, 5), Some([0, 1, 2]));
        assert_eq!(around(4, 5), Some([2, 3, 4]));
        assert_eq!(around(2, 5), Some([1, 2, 3]));
        assert_eq!(around(1, 2), None);
    }
}
