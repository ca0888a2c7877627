//! Maximum likelihood for the constants at a delay: Nelder–Mead (argmin) on an unbounded
//! reparametrisation, the result `Mle` with its standard errors and intervals.

use super::*;

/// The maximum-likelihood estimate of the constants at one delay.
#[derive(Debug, Clone, PartialEq)]
pub struct Mle {
    /// The estimates, in the order of [`Problem::constants`].
    pub values: Vec<f64>,
    /// `ℓ` there.
    pub evaluation: Evaluation,
    /// Per constant, its standard error from the observed information (the inverse of
    /// `−∇²ℓ` in the optimiser's coordinates: the value, or its logarithm for a scale or
    /// an intensity, mapped back by the delta method); `None` where it has none: the
    /// constant is at a [`Mle::boundary`], the likelihood is flat in it, the Hessian of the
    /// others is not positive definite, or the objective is a Monte Carlo estimate
    /// ([`Mle::noisy`]).
    pub se: Vec<Option<f64>>,
    /// Per constant, its 95 % Wald interval, on the optimiser's coordinates (so a scale's
    /// interval is `exp(ln s ± 1.96 se)`, always positive); `None` with [`Mle::se`].
    pub ci95: Vec<Option<(f64, f64)>>,
    /// The correlations of the constants that have a standard error (NaN elsewhere).
    pub correlation: Option<DMatrix<f64>>,
    /// Per constant, the constraint it stands against where the optimum lies on the edge
    /// of the region the estimator accepts (a perturbation of it is refused or diverges),
    /// or where a scale or an intensity runs to its bound `0`.
    pub boundary: Vec<Option<String>>,
    /// Whether the likelihood is a Monte Carlo estimate (the particle filter), whose
    /// curvature says nothing about the uncertainty: no standard errors.
    pub noisy: bool,
    /// The likelihood evaluations refused or diverged during the optimisation, and the
    /// first refusal's message.
    pub refused: (usize, Option<String>),
}

impl Mle {
    /// The "estimate" when nothing is fitted: the one evaluation.
    pub(super) fn without_constants(evaluation: Evaluation) -> Self {
        Self {
            values: vec![],
            evaluation,
            se: vec![],
            ci95: vec![],
            correlation: Some(DMatrix::zeros(0, 0)),
            boundary: vec![],
            noisy: false,
            refused: (0, None),
        }
    }
}

#[cfg(feature = "optimise")]
pub(super) struct Cost<'a> {
    problem: &'a Problem,
    delay: f64,
    /// Evaluations refused or diverged, and the first one's message.
    refused: AtomicUsize,
    first_refusal: std::sync::Mutex<Option<String>>,
}

#[cfg(feature = "optimise")]
impl argmin::core::CostFunction for &Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        // A point where the estimator fails (diverges, or a scale makes R singular) is
        // infinitely unlikely: the simplex moves away from it. It is counted, and an
        // optimum next to such points is reported as on their boundary. Once cancelled,
        // every point is infinitely unlikely without a run (argmin's Nelder–Mead unwraps
        // the cost of its first simplex, so an error there would be a panic): the simplex
        // stops at once, and `nelder_mead` reports the cancellation.
        let refusal = match self.problem.neg_loglik(self.delay, u) {
            Ok(cost) => return Ok(cost),
            Err(Error::Cancelled) => return Ok(f64::INFINITY),
            Err(e) => e.to_string(),
        };
        self.refused.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut first) = self.first_refusal.lock() {
            first.get_or_insert(refusal);
        }
        Ok(f64::INFINITY)
    }
}

#[cfg(feature = "optimise")]
pub(super) fn optimiser(e: impl std::fmt::Display) -> Error {
    Error::Invalid {
        what: "fit (the optimiser)".into(),
        message: e.to_string(),
    }
}

impl Problem {
    /// The maximum-likelihood estimate of the constants at `delay` (Nelder–Mead from
    /// [`Problem::start`], scales and intensities on the log scale), with standard errors
    /// from the numerical Hessian of `−ℓ` in those coordinates (central differences, step
    /// `1e-4 max(|u|, 1)` in each coordinate `u`). With no constants, the one evaluation
    /// at `delay`.
    pub fn maximise(&self, delay: f64) -> Result<Mle> {
        self.maximise_from(delay, None)
    }

    /// [`Problem::maximise`] with the optimiser started at `start` (the constants' values,
    /// a neighbouring delay's optimum) instead of [`Problem::start`].
    pub fn maximise_from(&self, delay: f64, start: Option<&[f64]>) -> Result<Mle> {
        if self.constants.is_empty() {
            return Ok(Mle::without_constants(self.loglik(delay, &[])?));
        }
        #[cfg(not(feature = "optimise"))]
        {
            let _ = start; // where the optimiser would start
            Err(Error::Invalid {
                what: "fit".into(),
                message: "estimating constants needs the `optimise` feature of tdfilter".into(),
            })
        }
        #[cfg(feature = "optimise")]
        {
            // from a neighbour's optimum the simplex starts a tenth the size
            let (start, scale) = match start {
                Some(v) if v.len() == self.constants.len() => (v.to_vec(), 0.1),
                _ => (self.start(), 1.0),
            };
            self.nelder_mead(delay, &self.to_internal(&start), scale)
        }
    }

    /// The optimiser's coordinates `u` of constants `x`: `ln x` for a scale or an intensity.
    #[cfg(feature = "optimise")]
    pub(super) fn to_internal(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.positive)
            .map(|(v, &positive)| if positive { v.ln() } else { *v })
            .collect()
    }

    /// The constants at the optimiser's coordinates `u`.
    #[cfg(feature = "optimise")]
    pub(super) fn to_values(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(&self.positive)
            .map(|(v, &positive)| if positive { v.exp() } else { *v })
            .collect()
    }

    /// `−ℓ` at the optimiser's coordinates `u`, or why the estimator refused the point (a
    /// divergence, an infinite `ℓ` included, or a refused scale): the optimiser's
    /// objective and the Hessian's.
    #[cfg(feature = "optimise")]
    pub(super) fn neg_loglik(&self, delay: f64, u: &[f64]) -> Result<f64> {
        self.loglik(delay, &self.to_values(u)).map(|e| -e.loglik)
    }

    /// Nelder–Mead from `u0` (internal coordinates), its first simplex's edges `scale`
    /// times the default, then the observed information.
    #[cfg(feature = "optimise")]
    pub(super) fn nelder_mead(&self, delay: f64, u0: &[f64], scale: f64) -> Result<Mle> {
        let u0 = u0.to_vec();
        let cost = Cost {
            problem: self,
            delay,
            refused: AtomicUsize::new(0),
            first_refusal: std::sync::Mutex::new(None),
        };
        let p = u0.len();
        let mut simplex = vec![u0.clone()];
        for i in 0..p {
            let mut v = u0.clone();
            v[i] += scale
                * if self.positive[i] {
                    0.3
                } else {
                    0.5 * v[i].abs().max(0.2)
                };
            simplex.push(v);
        }
        let solver = argmin::solver::neldermead::NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(optimiser)?;
        let result = argmin::core::Executor::new(&cost, solver)
            .configure(|state| state.max_iters(400 * p as u64))
            .run()
            .map_err(|e| {
                if self.check_cancel().is_err() {
                    Error::Cancelled
                } else {
                    optimiser(e)
                }
            })?;
        let best = result
            .state()
            .best_param
            .clone()
            .ok_or_else(|| optimiser("no point was evaluated"))?;
        let values = self.to_values(&best);
        let evaluation = self.loglik(delay, &values)?;
        let refused = (
            cost.refused.load(Ordering::Relaxed),
            cost.first_refusal.lock().ok().and_then(|g| g.clone()),
        );
        let mle = self.observed_information(delay, &best, values, evaluation, refused);
        // an interrupt during the Hessian's evaluations is not a boundary
        self.check_cancel()?;
        Ok(mle)
    }
}
