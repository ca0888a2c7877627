//! The constants' uncertainty with the delay's (model.md §9, "The constants' intervals
//! with a profiled delay").
//!
//! The observed information at the best candidate is that of the constants *with the
//! delay held there*: its intervals condition on `ĥ`. Where the constants move with the
//! delay (a delayed gain with its delay, a time constant with a dead time) the honest
//! interval is the profile-likelihood one in `(θ_j, h)` jointly,
//!
//! ```text
//! { θ_j : max_h max_{θ_-j} ℓ(h, θ) >= ℓ_ref − χ²₁(0.95)/2 }.
//! ```
//!
//! At each candidate `h_k` the fit has already maximised `ℓ` over `θ` and measured its
//! information, so the inner maximum is known in its Gaussian form,
//! `ℓ_k − (θ_j − θ̂_j(h_k))² / (2 V_jj(h_k))` with `V(h_k)` the conditional covariance
//! there; between candidates `ℓ`, `θ̂_j` and `ln √V_jj` are interpolated (`ℓ` by the
//! parabola through the neighbouring candidates, the others linearly). The interval is
//! the hull over `h` of `θ̂_j(h) ± √(2 V_jj(h) (ℓ(h) − ℓ_ref + χ²₁/2))`: it costs no
//! likelihood evaluation beyond the profile's. Where `ℓ` is Gaussian in `(θ, h)` it is the
//! Wald interval of the marginal variance `I_θθ⁻¹ + (∂θ̂/∂h)(∂θ̂/∂h)ᵀ / c` (Schur's
//! complement, `c` the profile's curvature); where the record barely locates the delay it
//! follows the constants wherever the likelihood still admits the delay. Its standard error
//! is the half-width over 1.96 (in the optimiser's coordinates), and the correlations are
//! those of the Schur form, from the parabola through the best candidate and its
//! neighbours, where the profile has curvature there.
//!
//! The hull reaches only as far as the profiled range: where the delay's interval is open,
//! a warning says the constants' intervals are bounded by the range too.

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

/// The value at `x` of the parabola through `(xs[k], ys[k])` (Lagrange's form).
fn parabola_value(xs: [f64; 3], ys: [f64; 3], x: f64) -> f64 {
    let [x0, x1, x2] = xs;
    let [y0, y1, y2] = ys;
    y0 * (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2))
        + y1 * (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2))
        + y2 * (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1))
}

/// The second derivative of the same parabola.
fn parabola_curvature(xs: [f64; 3], ys: [f64; 3]) -> f64 {
    let [x0, x1, x2] = xs;
    let [y0, y1, y2] = ys;
    2.0 * (y0 / ((x0 - x1) * (x0 - x2))
        + y1 / ((x1 - x0) * (x1 - x2))
        + y2 / ((x2 - x0) * (x2 - x1)))
}

/// A candidate of the profile as the envelope reads it: `h`, `ℓ`, and per constant its
/// estimate and conditional standard error in the optimiser's coordinates.
struct Slice {
    /// The candidate's index in the profile: the envelope interpolates only between
    /// neighbours.
    index: usize,
    h: f64,
    loglik: f64,
    u: Vec<f64>,
    su: Vec<Option<f64>>,
    /// Per constant, whether it stands on an edge there ([`Mle::boundary`]): no interval
    /// of its own, so none with the delay's uncertainty either. A constant without a
    /// standard error that is not on an edge (the Hessian failed there) leaves the
    /// candidate out of its envelope instead.
    edge: Vec<bool>,
}

/// Whether slices `i` and `i + 1` are neighbouring candidates of the profile, in
/// increasing order.
fn adjacent(slices: &[Slice], i: usize) -> bool {
    slices
        .get(i + 1)
        .is_some_and(|n| n.index == slices[i].index + 1 && n.h > slices[i].h)
}

/// `ℓ` at `x` between candidates `k` and `k + 1` of `slices`: the parabola through them
/// and a neighbouring candidate, the mean of the two such parabolas where both neighbours
/// exist, the straight line where neither does.
fn loglik_between(slices: &[Slice], k: usize, x: f64) -> f64 {
    let through = |i: usize| {
        let xs = [slices[i].h, slices[i + 1].h, slices[i + 2].h];
        let ys = [slices[i].loglik, slices[i + 1].loglik, slices[i + 2].loglik];
        parabola_value(xs, ys, x)
    };
    let left = k
        .checked_sub(1)
        .filter(|&i| adjacent(slices, i))
        .map(through);
    let right = adjacent(slices, k + 1).then(|| through(k));
    match (left, right) {
        (Some(l), Some(r)) => 0.5 * (l + r),
        (Some(v), None) | (None, Some(v)) => v,
        (None, None) => {
            let t = (x - slices[k].h) / (slices[k + 1].h - slices[k].h);
            slices[k].loglik + t * (slices[k + 1].loglik - slices[k].loglik)
        }
    }
}

/// Points between neighbouring candidates at which the envelope is evaluated.
const ENVELOPE_POINTS: usize = 16;

/// The envelope interval of constant `j` (module docs) in the optimiser's coordinates at
/// the level `cut`, over `slices` (the usable candidates, in order), or the delay of the
/// first candidate within the threshold where `j` stands on an edge.
fn envelope(slices: &[Slice], j: usize, cut: f64) -> std::result::Result<Option<(f64, f64)>, f64> {
    let mut hull: Option<(f64, f64)> = None;
    let mut take = |loglik: f64, u: f64, su: f64| {
        if loglik.is_finite() && loglik >= cut && u.is_finite() && su.is_finite() {
            let w = su * (2.0 * (loglik - cut)).sqrt();
            let (lo, hi) = hull.get_or_insert((u - w, u + w));
            *lo = lo.min(u - w);
            *hi = hi.max(u + w);
        }
    };
    for (k, s) in slices.iter().enumerate() {
        let Some(su) = s.su[j] else {
            if s.edge[j] && s.loglik >= cut {
                return Err(s.h);
            }
            continue;
        };
        take(s.loglik, s.u[j], su);
        if !adjacent(slices, k) {
            continue;
        }
        let next = &slices[k + 1];
        let Some(su_next) = next.su[j] else { continue };
        for m in 1..ENVELOPE_POINTS {
            let t = m as f64 / ENVELOPE_POINTS as f64;
            let x = s.h + t * (next.h - s.h);
            let loglik = loglik_between(slices, k, x);
            let u = s.u[j] + t * (next.u[j] - s.u[j]);
            let su = (su.ln() + t * (su_next.ln() - su.ln())).exp();
            take(loglik, u, su);
        }
    }
    Ok(hull)
}

/// The warning that the constants' envelope reaches the profiled range's end: a first or
/// last candidate of a row of `rows` within the threshold of `loglik` (`what` the delay's
/// name). Wherever the delay's own interval is, a second mode at an end bounds them too.
pub(super) fn range_bound(
    rows: &[&[(f64, Result<Mle>)]],
    loglik: f64,
    what: &str,
) -> Option<Warning> {
    let cut = loglik - HALF_CHI2_95;
    let within = |c: Option<&(f64, Result<Mle>)>| {
        c.and_then(|(_, r)| r.as_ref().ok())
            .is_some_and(|m| m.evaluation.loglik >= cut)
    };
    let at_end = rows.iter().any(|r| within(r.first()) || within(r.last()));
    let (lo, hi) = rows
        .iter()
        .filter_map(|r| Some((r.first()?.0, r.last()?.0)))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (l, h)| {
            (a.min(l), b.max(h))
        });
    at_end.then(|| Warning::new(WarningKind::Identification, format!(
        "the constants' intervals take the {what} over the profiled range only ({}..{}): the profile is within the 95 % threshold of its peak at an end of it, so with a wider range they may be wider (model.md §9)",
        Time(lo),
        Time(hi)
    )))
}

impl Problem {
    /// Constant `i`'s value `v` in the optimiser's coordinates: `v`, or `ln v` for a scale
    /// or an intensity.
    fn work_value(&self, i: usize, v: f64) -> f64 {
        if self.positive[i] { v.ln() } else { v }
    }

    /// Constant `i`'s standard error in `m` in the optimiser's coordinates (the delta
    /// method's `se / v` for a scale or an intensity).
    pub(super) fn work_se(&self, m: &Mle, i: usize) -> Option<f64> {
        m.se[i].map(|s| if self.positive[i] { s / m.values[i] } else { s })
    }

    /// The envelope intervals (module docs) of the constants of `mle` that have a
    /// conditional one, over the candidates of every profile in `rows` (a joint grid's
    /// rows: the envelope interpolates along each, not between them) at the level
    /// `loglik − χ²₁(0.95)/2`: `mle`'s standard errors and intervals replaced, a warning
    /// for a constant without an interval at a delay inside the region (`what` the delay's
    /// name). The half-widths in the optimiser's coordinates.
    pub(super) fn envelope_over(
        &self,
        mle: &mut Mle,
        loglik: f64,
        rows: &[&[(f64, Result<Mle>)]],
        what: &str,
        warnings: &mut Vec<Warning>,
    ) -> Vec<Option<f64>> {
        let p = mle.values.len();
        // the conditional interval at the best candidate, at full width: the peak (refined
        // between candidates, where the interpolated ℓ may not reach) holds at least it
        let conditional = mle.ci95.clone();
        // the optimiser's coordinates: the value, or its logarithm for a scale
        let work = |i: usize, v: f64| self.work_value(i, v);
        let with_se: Vec<usize> = (0..p).filter(|&i| mle.se[i].is_some()).collect();
        // each row's candidates where the fit succeeded, in order
        let slices: Vec<Vec<Slice>> = rows
            .iter()
            .map(|points| {
                points
                    .iter()
                    .enumerate()
                    .filter_map(|(k, (h, r))| r.as_ref().ok().map(|m| (k, *h, m)))
                    .filter(|(_, _, m)| m.evaluation.loglik.is_finite() && m.values.len() == p)
                    .map(|(index, h, m)| Slice {
                        index,
                        h,
                        loglik: m.evaluation.loglik,
                        u: (0..p).map(|i| work(i, m.values[i])).collect(),
                        su: (0..p).map(|i| self.work_se(m, i)).collect(),
                        edge: m.boundary.iter().map(Option::is_some).collect(),
                    })
                    .collect()
            })
            .collect();
        let cut = loglik - HALF_CHI2_95;
        let mut unbounded: Vec<(String, f64)> = Vec::new();
        let mut half_width = vec![None; p];
        for &i in &with_se {
            let mut hull: Option<(f64, f64)> = None;
            let mut open_at = None;
            for row in &slices {
                match envelope(row, i, cut) {
                    Ok(Some((lo, hi))) => {
                        let (l, h) = hull.get_or_insert((lo, hi));
                        *l = l.min(lo);
                        *h = h.max(hi);
                    }
                    Ok(None) => {}
                    Err(h) => {
                        open_at.get_or_insert(h);
                    }
                }
            }
            if let Some(h) = open_at {
                unbounded.push((self.constants[i].to_string(), h));
                mle.se[i] = None;
                mle.ci95[i] = None;
                continue;
            }
            let Some((mut lo, mut hi)) = hull else {
                continue;
            };
            if let Some((a, b)) = conditional[i] {
                lo = lo.min(work(i, a));
                hi = hi.max(work(i, b));
            }
            let u = work(i, mle.values[i]);
            // the estimate is inside its interval (the conditional one holds it)
            let (lo, hi) = (lo.min(u), hi.max(u));
            let su = 0.5 * (hi - lo) / 1.96;
            half_width[i] = Some(su);
            if self.positive[i] {
                mle.se[i] = Some(mle.values[i] * su);
                mle.ci95[i] = Some((lo.exp(), hi.exp()));
            } else {
                mle.se[i] = Some(su);
                mle.ci95[i] = Some((lo, hi));
            }
        }
        if let Some((_, h)) = unbounded.first() {
            let names: Vec<&str> = unbounded.iter().map(|(n, _)| n.as_str()).collect();
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "{} ha{} no interval: at the {what} = {}, where the profile is within the 95 % threshold of its peak, {} on an edge, so no interval is given with the delay's uncertainty either (model.md §9)",
                names.join(", "),
                if names.len() == 1 { "s" } else { "ve" },
                Time(*h),
                if names.len() == 1 { "it stands" } else { "they stand" }
            )));
        }
        half_width
    }

    /// `mle` (at the best candidate `best` of the profile `points` over `delays`) with
    /// the delay's uncertainty in its standard errors, intervals and correlations: the
    /// profile-likelihood envelope of the module docs; a warning where the profile cannot
    /// bound them, or bounds them only by its range.
    pub(super) fn over_delay(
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
        let what = self.profiled.short_noun();
        if points.len() < 3 {
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "the constants' intervals are conditional on the {what} (too few candidates around the best to carry its uncertainty into them, model.md §9): profile a range with neighbours on both sides"
            )));
            return mle;
        }
        if delay.coarse {
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "the constants' intervals are conditional on the {what}: the grid does not resolve its peak, so they do not carry its uncertainty (model.md §9); profile a finer grid around it"
            )));
            return mle;
        }
        let half_width = self.envelope_over(&mut mle, delay.loglik, &[points], &what, warnings);
        if let Some(w) = range_bound(&[points], delay.loglik, &what) {
            warnings.push(w);
        }
        mle.correlation = self.correlation_over_delay(&mle, delay, points, best, &half_width);
        mle
    }

    /// The correlations of the constants with the delay's uncertainty: those of the Schur
    /// form `I_θθ⁻¹ + (∂θ̂/∂h)(∂θ̂/∂h)ᵀ / c` (module docs) from the parabola through the best
    /// candidate and its neighbours; NaN for a constant that moves with the delay where the
    /// profile has no curvature there, or that has no interval.
    fn correlation_over_delay(
        &self,
        mle: &Mle,
        delay: &DelayEstimate,
        points: &[(f64, Result<Mle>)],
        best: usize,
        half_width: &[Option<f64>],
    ) -> Option<DMatrix<f64>> {
        let conditional = mle.correlation.as_ref()?;
        let p = mle.values.len();
        let work = |i: usize, v: f64| self.work_value(i, v);
        let triple = around(best, points.len()).and_then(|idx| {
            let at = idx.map(|k| (points[k].0, points[k].1.as_ref().ok()));
            match at {
                [(h0, Some(m0)), (h1, Some(m1)), (h2, Some(m2))] => {
                    Some(([h0, h1, h2], [m0, m1, m2]))
                }
                _ => None,
            }
        });
        let mut out = DMatrix::from_element(p, p, f64::NAN);
        let Some((hs, ms)) = triple else {
            return Some(out);
        };
        let curvature = -parabola_curvature(hs, ms.map(|m| m.evaluation.loglik));
        let slope: Vec<f64> = (0..p)
            .map(|i| parabola_slope(hs, ms.map(|m| work(i, m.values[i])), delay.estimate))
            .collect();
        // the conditional standard errors at the best candidate, in the optimiser's
        // coordinates
        let best_mle = points[best].1.as_ref().ok()?;
        let su: Vec<Option<f64>> = (0..p).map(|i| self.work_se(best_mle, i)).collect();
        let curved = curvature.is_finite() && curvature > 0.0;
        let cov = |i: usize, j: usize| -> Option<f64> {
            let (si, sj) = (su[i]?, su[j]?);
            let r = if i == j { 1.0 } else { conditional[(i, j)] };
            let shift = if curved {
                slope[i] * slope[j] / curvature
            } else if slope[i] == 0.0 || slope[j] == 0.0 {
                0.0
            } else {
                return None;
            };
            Some(r * si * sj + shift).filter(|v| v.is_finite())
        };
        for i in 0..p {
            for j in 0..p {
                if half_width[i].is_none() || half_width[j].is_none() {
                    continue;
                }
                if let (Some(c), Some(vi), Some(vj)) = (cov(i, j), cov(i, i), cov(j, j))
                    && vi > 0.0
                    && vj > 0.0
                {
                    out[(i, j)] = c / (vi * vj).sqrt();
                }
            }
        }
        Some(out)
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

    #[test]
    fn the_envelope_of_a_gaussian_likelihood_is_the_marginal_wald_interval() {
        // ℓ(h, θ) = −½ [(θ − θ0 − g (h − h0))² / V + c (h − h0)²]: at each h the
        // conditional estimate θ0 + g (h − h0) with variance V; the marginal variance of θ
        // is V + g² / c
        let (theta0, h0, g, v, c) = (0.7, 2.43, -0.8, 0.01_f64, 20.0);
        // candidates a quarter apart, about one sd of h: the hull of the candidates alone
        // misses the extremes, which lie between them
        let slices: Vec<Slice> = (0..13)
            .map(|k| {
                let h = 1.0 + 0.25 * k as f64;
                Slice {
                    index: k,
                    h,
                    loglik: -0.5 * c * (h - h0) * (h - h0),
                    u: vec![theta0 + g * (h - h0)],
                    su: vec![Some(v.sqrt())],
                    edge: vec![false],
                }
            })
            .collect();
        let (lo, hi) = envelope(&slices, 0, -HALF_CHI2_95).unwrap().unwrap();
        let half = 1.959_963_984_540_054 * (v + g * g / c).sqrt();
        approx::assert_relative_eq!(lo, theta0 - half, max_relative = 1e-3);
        approx::assert_relative_eq!(hi, theta0 + half, max_relative = 1e-3);
        // twice as wide as the interval conditional on h0
        assert!(hi - theta0 > 1.96 * v.sqrt() * 2.0);
        // a candidate without a standard error (its Hessian failed) is left out...
        let mut holed = slices;
        holed[6].su[0] = None;
        assert!(envelope(&holed, 0, -HALF_CHI2_95).unwrap().is_some());
        // ...one on an edge within the threshold leaves no interval
        holed[6].edge[0] = true;
        let at = holed[6].h;
        assert_eq!(envelope(&holed, 0, -HALF_CHI2_95), Err(at));
    }
}
