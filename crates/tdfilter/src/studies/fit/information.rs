//! The observed information at an optimum (model.md §9): central differences of the
//! log-likelihood, in the reparametrisation and back.

use super::*;

impl Problem {
    /// The standard errors, intervals, correlations and boundaries at the optimum `u`
    /// (internal coordinates) from the Hessian of `−ℓ` there; `diagonal`, where given,
    /// the values of `−ℓ` at `u ± h_i e_i` already taken (at these steps `h_i`, by
    /// [`Problem::maximise_near`]'s last gradient).
    #[cfg(feature = "optimise")]
    pub(super) fn observed_information(
        &self,
        delay: f64,
        u: &[f64],
        (values, evaluation): (Vec<f64>, Evaluation),
        refused: (usize, Option<String>),
        diagonal: Option<&[(f64, f64)]>,
    ) -> Mle {
        let p = u.len();
        let l0 = evaluation.loglik;
        let h: Vec<f64> = u.iter().map(|v| 1e-4 * v.abs().max(1.0)).collect();
        // −ℓ at u + Σ dx, or the estimator's refusal.
        let f = |dx: &[(usize, f64)]| -> Result<f64> {
            let mut y = u.to_vec();
            for &(i, d) in dx {
                y[i] += d;
            }
            self.neg_loglik(delay, &y)
        };
        let start = self.start();
        let mut boundary: Vec<Option<String>> = vec![None; p];
        let mut hess = DMatrix::from_element(p, p, f64::NAN);
        for i in 0..p {
            if self.positive[i] && values[i] < 1e-8 * start[i].abs().max(1e-300) {
                boundary[i] = Some(format!(
                    "its lower bound 0 (the estimate {} is effectively zero)",
                    Num(values[i])
                ));
                continue;
            }
            let sides = match diagonal.and_then(|d| d.get(i)) {
                Some(&(a, b)) => (Ok(a), Ok(b)),
                None => (f(&[(i, h[i])]), f(&[(i, -h[i])])),
            };
            match sides {
                (Ok(a), Ok(b)) => hess[(i, i)] = (a - 2.0 * -l0 + b) / (h[i] * h[i]),
                (Err(e), _) | (_, Err(e)) => {
                    boundary[i] = Some(format!(
                        "the edge of what the estimator accepts, which refuses a small step from it: {e} (change the prior, dt or the estimator to move the edge)"
                    ))
                }
            }
        }
        // The constants with an interior curvature.
        let free: Vec<usize> = (0..p)
            .filter(|&i| boundary[i].is_none() && hess[(i, i)] > 0.0)
            .collect();
        let mut complete = true;
        for (a, &i) in free.iter().enumerate() {
            for &j in &free[..a] {
                let q = [
                    f(&[(i, h[i]), (j, h[j])]),
                    f(&[(i, h[i]), (j, -h[j])]),
                    f(&[(i, -h[i]), (j, h[j])]),
                    f(&[(i, -h[i]), (j, -h[j])]),
                ];
                if let [Ok(pp), Ok(pm), Ok(mp), Ok(mm)] = q {
                    let v = (pp - pm - mp + mm) / (4.0 * h[i] * h[j]);
                    hess[(i, j)] = v;
                    hess[(j, i)] = v;
                } else {
                    complete = false;
                }
            }
        }
        let noisy = self.spec.estimator.descriptor().likelihood() == Likelihood::MonteCarlo;
        let mut se = vec![None; p];
        let mut ci95 = vec![None; p];
        let mut correlation = None;
        let mut free = free;
        // Twice at most: a scale or an intensity whose log-scale error is beyond
        // `MAX_LOG_SE` (its interval would span more than a factor e^{±9.8}) runs to a
        // bound of its own, 0 or ∞; it is moved to the boundaries and the others' errors
        // are taken without it.
        for _ in 0..2 {
            let sub = DMatrix::from_fn(free.len(), free.len(), |a, b| hess[(free[a], free[b])]);
            let Some(chol) = sub.cholesky().filter(|_| !noisy && complete) else {
                break;
            };
            let cov = chol.inverse();
            let unbounded: Vec<usize> = free
                .iter()
                .enumerate()
                .filter(|&(a, &i)| {
                    let su = cov[(a, a)].sqrt();
                    self.positive[i] && (su > MAX_LOG_SE || su.is_nan())
                })
                .map(|(_, &i)| i)
                .collect();
            if !unbounded.is_empty() {
                for &i in &unbounded {
                    boundary[i] = Some(if values[i] < start[i] {
                        format!(
                            "its lower bound 0: the likelihood is flat as it goes to 0 (the estimate {}; its log-scale standard error would be beyond {MAX_LOG_SE})",
                            Num(values[i])
                        )
                    } else {
                        format!(
                            "no upper bound: the likelihood is flat as it grows (the estimate {}; its log-scale standard error would be beyond {MAX_LOG_SE})",
                            Num(values[i])
                        )
                    });
                }
                free.retain(|i| !unbounded.contains(i));
                continue;
            }
            let mut corr = DMatrix::from_element(p, p, f64::NAN);
            for (a, &i) in free.iter().enumerate() {
                let su = cov[(a, a)].sqrt();
                let (lo, hi) = (u[i] - 1.96 * su, u[i] + 1.96 * su);
                if self.positive[i] {
                    se[i] = Some(values[i] * su);
                    ci95[i] = Some((lo.exp(), hi.exp()));
                } else {
                    se[i] = Some(su);
                    ci95[i] = Some((lo, hi));
                }
                for (b, &j) in free.iter().enumerate() {
                    corr[(i, j)] = cov[(a, b)] / (su * cov[(b, b)].sqrt());
                }
            }
            correlation = Some(corr);
            break;
        }
        Mle {
            values,
            evaluation,
            se,
            ci95,
            correlation,
            boundary,
            noisy,
            refused,
        }
    }
}
