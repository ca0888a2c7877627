//! A delay's estimate from its profile: the best candidate, the refined maximum and the
//! likelihood-ratio interval (docs/identification.md).

use super::*;

/// What the profile over delays says about the delay.
///
/// By construction `ci95` contains `estimate` (an open end stands for the end of the
/// range) and `estimate` lies on `[grid_best − step, grid_best + step]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayEstimate {
    /// `ĥ`: the best grid point, refined to the vertex of the parabola through it and its
    /// two neighbours only where the grid resolves the peak (both neighbours within the
    /// threshold of the vertex, [`DelayEstimate::refined`]); otherwise the best grid point.
    pub estimate: f64,
    /// The reference level of the interval: `ℓ` of the vertex where refined, else of the
    /// best grid point.
    pub loglik: f64,
    /// The best evaluated candidate and its `ℓ`.
    pub grid_best: (f64, f64),
    /// Whether `estimate` is the parabola's vertex rather than a grid point.
    pub refined: bool,
    /// The 95 % likelihood-ratio interval `{h : 2 (ℓ_ref − ℓ(h)) <= 3.84}` (`ℓ_ref` =
    /// [`DelayEstimate::loglik`]), each end where the parabola through the last candidate
    /// inside, the first outside and the inside one's other neighbour crosses the cut
    /// (linearly between the two where there is no such neighbour or the parabola is not
    /// concave); `None` where it reaches the end of the range.
    pub ci95: (Option<f64>, Option<f64>),
    /// Whether the whole range lies within the threshold: the record does not identify
    /// the delay there.
    pub flat: bool,
    /// Whether the grid is too coarse to locate the peak: no neighbour of the best
    /// candidate lies within the threshold, so the interval holds one candidate only (a
    /// dead time's then reaches the neighbours, [`dead_time_estimate`]).
    pub coarse: bool,
}

/// The warning of a dead-time profile on a record whose input never changes.
pub(super) const CONSTANT_INPUT: &str = "the input is constant over the record: it does not excite the system, so its dead time is not identified; whatever the profile shows comes only from the input's switch-on at t0 (the model holds it at zero before t0, model.md §12), which a system already driven at that level does not have; drive the experiment with a step, pulses or a PRBS";

/// The dead time's estimate from its profile (model.md §12): [`delay_estimate`], except
/// that on a grid too coarse for the peak the interval reaches the neighbouring candidates
/// — a dead time may lie between them, where the profile was not evaluated, so the ends
/// interpolated between candidates would claim more than the grid shows.
pub fn dead_time_estimate(delays: &[f64], loglik: &[f64]) -> Option<DelayEstimate> {
    dead_time_estimate_at(delays, loglik, HALF_CHI2_95)
}

/// [`dead_time_estimate`] with the interval cut `half` below the peak (`χ²₁(1 − α)/2`).
fn dead_time_estimate_at(delays: &[f64], loglik: &[f64], half: f64) -> Option<DelayEstimate> {
    let mut d = delay_estimate_at(delays, loglik, half)?;
    if d.coarse
        && let Some(i) = delays.iter().position(|&h| h == d.grid_best.0)
    {
        d.ci95 = (
            i.checked_sub(1).map(|j| delays[j]),
            delays.get(i + 1).copied(),
        );
    }
    Some(d)
}

/// The delay estimate from a profile `ℓ(delays)` on a strictly increasing grid (see
/// [`DelayEstimate`]); `None` unless some `ℓ` is finite. A candidate whose `ℓ` is not
/// finite (the estimator failed there) counts as outside every interval.
pub fn delay_estimate(delays: &[f64], loglik: &[f64]) -> Option<DelayEstimate> {
    delay_estimate_at(delays, loglik, HALF_CHI2_95)
}

/// The likelihood-ratio interval `{h : 2 (ℓ_ref − ℓ(h)) <= χ²₁(level)}` of a profile at
/// another `level` than 95 % (`0 < level < 1`): the same estimate, peak and rules as
/// [`delay_estimate`] (or [`dead_time_estimate`] for a dead time's), cut `χ²₁(level)/2`
/// below the peak; `None` at an open end. What Python's `conf_int(alpha)` gives a delay.
#[cfg(feature = "optimise")]
pub fn lr_interval(
    delays: &[f64],
    loglik: &[f64],
    level: f64,
    kind: DelayKind,
) -> Result<(Option<f64>, Option<f64>)> {
    use statrs::distribution::{ContinuousCDF, Normal};
    if !(level > 0.0 && level < 1.0) {
        return Err(Error::Invalid {
            what: "level".into(),
            message: format!("{level}: expected 0 < level < 1"),
        });
    }
    let z = Normal::standard().inverse_cdf(0.5 + level / 2.0);
    let half = z * z / 2.0;
    let at = |half: f64| match kind {
        DelayKind::Input => dead_time_estimate_at(delays, loglik, half),
        _ => delay_estimate_at(delays, loglik, half),
    };
    let (Some(d), Some(d95)) = (at(half), at(HALF_CHI2_95)) else {
        return Err(Error::Invalid {
            what: "profile".into(),
            message: "no candidate has a finite log-likelihood".into(),
        });
    };
    // nested in the 95 % interval as the levels are: a grid too coarse for the narrower
    // cut reaches the neighbouring candidates, which must not make it the wider
    let ((lo, hi), (lo95, hi95)) = (d.ci95, d95.ci95);
    Ok(if half < HALF_CHI2_95 {
        (
            lo.map(|l| lo95.map_or(l, |b| l.max(b))),
            hi.map(|h| hi95.map_or(h, |b| h.min(b))),
        )
    } else {
        (
            lo95.and(lo).map(|l| lo95.map_or(l, |b| l.min(b))),
            hi95.and(hi).map(|h| hi95.map_or(h, |b| h.max(b))),
        )
    })
}

fn delay_estimate_at(delays: &[f64], loglik: &[f64], half: f64) -> Option<DelayEstimate> {
    let n = loglik.len().min(delays.len());
    let best = (0..n)
        .filter(|&i| loglik[i].is_finite())
        .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))?;
    let grid_best = (delays[best], loglik[best]);
    let (mut estimate, mut top, mut refined) = (grid_best.0, grid_best.1, false);
    if best > 0 && best + 1 < n {
        let (x0, x1, x2) = (delays[best - 1], delays[best], delays[best + 1]);
        let (y0, y1, y2) = (loglik[best - 1], loglik[best], loglik[best + 1]);
        if y0.is_finite() && y2.is_finite() {
            // The vertex of the parabola through the three points (it lies in [x0, x2]).
            let d01 = (y1 - y0) / (x1 - x0);
            let d12 = (y2 - y1) / (x2 - x1);
            let a = (d12 - d01) / (x2 - x0);
            if a < 0.0 {
                let b = d01 - a * (x0 + x1);
                let x = (-b / (2.0 * a)).clamp(x0, x2);
                let vertex = y0 + d01 * (x - x0) + a * (x - x0) * (x - x1);
                // Only where both neighbours lie within the threshold of the vertex does
                // the grid resolve the peak: then the interval, cut against the vertex,
                // still holds both neighbours and so the vertex between them.
                if vertex >= y1 && y0 >= vertex - HALF_CHI2_95 && y2 >= vertex - HALF_CHI2_95 {
                    (estimate, top, refined) = (x, vertex, true);
                }
            }
        }
    }
    let cut = top - half;
    let below = |i: usize| loglik[i] < cut || loglik[i].is_nan();
    let cross = |i: usize, j: usize| {
        // between candidates i (inside) and j (outside)
        if !loglik[j].is_finite() {
            return delays[i];
        }
        let t = (loglik[i] - cut) / (loglik[i] - loglik[j]);
        let linear = delays[i] + t * (delays[j] - delays[i]);
        // the parabola through i, j and i's other neighbour, where it is concave and
        // falls through the cut between them: the chord of a concave profile lies below
        // it and would put the end inside the interval
        let k = if j > i { i.checked_sub(1) } else { Some(i + 1) };
        let Some(k) = k.filter(|&k| k < n && loglik[k].is_finite()) else {
            return linear;
        };
        parabola_crossing(
            [delays[k], delays[i], delays[j]],
            [loglik[k], loglik[i], loglik[j]],
            cut,
        )
        .filter(|x| (x - delays[i]) * (x - delays[j]) <= 0.0)
        .unwrap_or(linear)
    };
    let lo = (0..best).rev().find(|&i| below(i)).map(|i| cross(i + 1, i));
    let hi = (best + 1..n).find(|&i| below(i)).map(|i| cross(i - 1, i));
    let flat = (0..n).all(|i| !below(i));
    let inside = |i: Option<usize>| i.is_some_and(|i| i < n && !below(i));
    let coarse = n > 1 && !inside(best.checked_sub(1)) && !inside(Some(best + 1));
    Some(DelayEstimate {
        estimate,
        loglik: top,
        grid_best,
        refined,
        ci95: (lo, hi),
        flat,
        coarse,
    })
}

/// Where the parabola through `(xs[k], ys[k])` crosses `level` between `xs[1]` (above the
/// level) and `xs[2]` (below): the root of the concave parabola on that side, or `None`
/// where it is not concave or has no such root.
fn parabola_crossing(xs: [f64; 3], ys: [f64; 3], level: f64) -> Option<f64> {
    let [x0, x1, x2] = xs;
    let [y0, y1, y2] = ys;
    // y = y1 + b (x − x1) + a (x − x1)²
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let a = (d12 - d01) / (x2 - x0);
    if a.is_nan() || a >= 0.0 {
        return None;
    }
    let b = d01 + a * (x1 - x0);
    // a t² + b t + (y1 − level) = 0 with t = x − x1; y1 > level and a < 0: one root each side
    let c = y1 - level;
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let t = if x2 > x1 {
        (-b - sq) / (2.0 * a)
    } else {
        (-b + sq) / (2.0 * a)
    };
    Some(x1 + t).filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parabolic_profiles_interval_ends_are_exact_between_candidates() {
        // ℓ(h) = −½ c (h − 1.23)²: the 95 % interval is 1.23 ± √(3.84 / c)
        let c = 400.0;
        let delays: Vec<f64> = (0..41).map(|k| 1.0 + 0.02 * k as f64).collect();
        let loglik: Vec<f64> = delays
            .iter()
            .map(|h| -0.5 * c * (h - 1.23) * (h - 1.23))
            .collect();
        let d = delay_estimate(&delays, &loglik).unwrap();
        let half = (2.0 * HALF_CHI2_95 / c).sqrt();
        let (lo, hi) = (d.ci95.0.unwrap(), d.ci95.1.unwrap());
        assert!((lo - (1.23 - half)).abs() < 1e-9, "{lo}");
        assert!((hi - (1.23 + half)).abs() < 1e-9, "{hi}");
        assert!((d.estimate - 1.23).abs() < 1e-9);
        // the chord would have put both ends inside
        let chord = |i: usize, j: usize| {
            let cut = d.loglik - HALF_CHI2_95;
            let t = (loglik[i] - cut) / (loglik[i] - loglik[j]);
            delays[i] + t * (delays[j] - delays[i])
        };
        let j = delays.iter().position(|&h| h > 1.23 + half).unwrap();
        assert!(chord(j - 1, j) < hi - 1e-4);
    }
}
