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

/// What [`Problem::maximise_near`] knows at a point: `−ℓ`, the gradient of `ℓ`, and `−ℓ`
/// at the gradient's points `u ± h_i e_i`.
#[cfg(feature = "optimise")]
type Ascent = (f64, nalgebra::DVector<f64>, Vec<(f64, f64)>);

/// [`Problem::maximise_near`]'s convergence: the predicted gain in `ℓ` of the next
/// Newton step, far below the simplex's tolerance.
const NEWTON_GAIN: f64 = 1e-9;

/// [`Problem::maximise_near`]'s most Newton steps before the simplex takes over.
const NEWTON_STEPS: usize = 12;

/// [`Problem::maximise_near`]'s halvings of a step that does not raise `ℓ` (down to
/// `2^-12` of it, for a neighbour's curvature far from this candidate's).
const NEWTON_HALVINGS: usize = 12;

/// A predicted gain in `ℓ` below which a step that cannot raise `ℓ` means the optimum is
/// reached to the rounding of the gradient's differences (`ℓ` within it of the optimum,
/// far below what moves an interval).
const NEWTON_FLAT: f64 = 1e-5;

#[cfg(feature = "optimise")]
pub(super) struct Cost<'a> {
    problem: &'a Problem,
    delay: f64,
    /// Evaluations refused or diverged, and the first one's message.
    refused: AtomicUsize,
    first_refusal: std::sync::Mutex<Option<String>>,
    /// The calls so far, the vertices of the first simplex, and whether any point was
    /// accepted: once every vertex of the first simplex is refused (a neighbour's optimum
    /// where this delay's model is not stationary, say), the simplex only shrinks about
    /// refused points, and its further points are taken as refused without a run.
    calls: AtomicUsize,
    vertices: usize,
    accepted: std::sync::atomic::AtomicBool,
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
        if self.calls.fetch_add(1, Ordering::Relaxed) >= self.vertices
            && !self.accepted.load(Ordering::Relaxed)
        {
            return Ok(f64::INFINITY);
        }
        let refusal = match self.problem.neg_loglik(self.delay, u) {
            Ok(cost) => {
                self.accepted.store(true, Ordering::Relaxed);
                return Ok(cost);
            }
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

    /// [`Problem::maximise`] at `delay` from a neighbouring candidate's optimum
    /// `neighbour` (a joint profile's cell from the cell next to it): Newton's ascent in
    /// the optimiser's coordinates with the covariance `V` of `curvature` (the inverse of
    /// its observed information: the neighbour's, or the nearest candidate's with a full
    /// one, [`Problem::has_full_covariance`]) for the inverse Hessian's, `u ← u + V ∇ℓ(u)`,
    /// `V` updated by BFGS from each step's change of the gradient (central differences,
    /// the steps of the observed information's), until the step's predicted gain
    /// `½ ∇ℓᵀ V ∇ℓ` is below `1e-9`; then the observed information there, its diagonal
    /// the last gradient's points, as [`Problem::maximise`] ends. Where the likelihood is
    /// nearly Gaussian in the constants (a long record) a handful of gradients replace the
    /// simplex's hundred or more evaluations. Where it cannot go on — no curvature given,
    /// a gradient's point refused, a step not raising `ℓ` after 12 halvings (unless its
    /// predicted gain is below `1e-5`: the optimum is reached to the rounding of the
    /// gradient's differences), or 12 steps passed — the simplex takes over from the best
    /// point reached ([`Problem::maximise_from`]).
    pub fn maximise_near(
        &self,
        delay: f64,
        neighbour: &Mle,
        curvature: Option<&Mle>,
    ) -> Result<Mle> {
        #[cfg(feature = "optimise")]
        if let Some((mut u, c)) = self.newton_start(neighbour).zip(curvature) {
            let mut v = self.work_covariance(c);
            let mut at = self.ascent_at(delay, u.as_slice(), None)?;
            for _ in 0..NEWTON_STEPS {
                let Some((f0, g, sides)) = at.clone() else {
                    break;
                };
                let step = &v * &g;
                let gain = 0.5 * g.dot(&step);
                if !gain.is_finite() || gain < 0.0 {
                    break;
                }
                if gain < NEWTON_GAIN {
                    return self.newton_optimum(delay, &u, &sides);
                }
                // the step, halved until it raises ℓ; none does where the optimum is
                // already reached to the gradient's rounding (the gain below
                // [`NEWTON_FLAT`])
                let Some((y, fy)) = self.raising_step(delay, &u, &step, f0)? else {
                    if gain < NEWTON_FLAT {
                        return self.newton_optimum(delay, &u, &sides);
                    }
                    break;
                };
                let next = self.ascent_at(delay, y.as_slice(), Some(fy))?;
                let Some((_, g_next, _)) = &next else {
                    // the simplex goes on from the better point
                    u = y;
                    break;
                };
                // BFGS's update of the inverse Hessian of −ℓ from the step s and the
                // change of its gradient −(g_next − g)
                let s = &y - &u;
                let dg = &g - g_next;
                let sy = s.dot(&dg);
                if sy > 0.0 {
                    let rho = 1.0 / sy;
                    let i = DMatrix::<f64>::identity(s.len(), s.len());
                    let left = &i - (&s * dg.transpose()) * rho;
                    v = &left * &v * left.transpose() + (&s * s.transpose()) * rho;
                }
                u = y;
                at = next;
            }
            if at.is_some() {
                return self.maximise_from(delay, Some(&self.to_values(u.as_slice())));
            }
        }
        self.maximise_from(delay, Some(&neighbour.values))
    }

    /// [`Problem::maximise_near`]'s end at its optimum `u`: the evaluation there and the
    /// observed information, its diagonal `sides` (`−ℓ` at `u ± h_i e_i`, the last
    /// gradient's points).
    #[cfg(feature = "optimise")]
    fn newton_optimum(
        &self,
        delay: f64,
        u: &nalgebra::DVector<f64>,
        sides: &[(f64, f64)],
    ) -> Result<Mle> {
        let values = self.to_values(u.as_slice());
        let evaluation = self.loglik(delay, &values)?;
        let mle = self.observed_information(
            delay,
            u.as_slice(),
            (values, evaluation),
            (0, None),
            Some(sides),
        );
        self.check_cancel()?;
        Ok(mle)
    }

    /// The first of `u + step`, `u + step / 2`, .. ([`NEWTON_HALVINGS`] halvings) whose
    /// `−ℓ` is below `f0`, and that value; `None` if none is.
    #[cfg(feature = "optimise")]
    fn raising_step(
        &self,
        delay: f64,
        u: &nalgebra::DVector<f64>,
        step: &nalgebra::DVector<f64>,
        f0: f64,
    ) -> Result<Option<(nalgebra::DVector<f64>, f64)>> {
        let mut t = 1.0;
        for _ in 0..=NEWTON_HALVINGS {
            let y = u + step * t;
            match self.neg_loglik(delay, y.as_slice()) {
                Ok(fy) if fy < f0 => return Ok(Some((y, fy))),
                Err(Error::Cancelled) => return Err(Error::Cancelled),
                _ => t *= 0.5,
            }
        }
        Ok(None)
    }

    /// `−ℓ` at `u` (the optimiser's coordinates; `known` where it was taken), the gradient
    /// of `ℓ` there by central differences (the steps of
    /// [`Problem::observed_information`]) and the values of `−ℓ` it took, at `u ± h_i e_i`;
    /// `None` where the estimator refuses one of the points.
    #[cfg(feature = "optimise")]
    fn ascent_at(&self, delay: f64, u: &[f64], known: Option<f64>) -> Result<Option<Ascent>> {
        let refused = |r: Result<f64>| match r {
            Ok(v) => Ok(Some(v)),
            Err(Error::Cancelled) => Err(Error::Cancelled),
            Err(_) => Ok(None),
        };
        let f0 = match known {
            Some(f0) => f0,
            None => match refused(self.neg_loglik(delay, u))? {
                Some(f0) => f0,
                None => return Ok(None),
            },
        };
        let mut g = nalgebra::DVector::zeros(u.len());
        let mut sides = Vec::with_capacity(u.len());
        let mut y = u.to_vec();
        for i in 0..u.len() {
            let h = 1e-4 * u[i].abs().max(1.0);
            y[i] = u[i] + h;
            let a = refused(self.neg_loglik(delay, &y))?;
            y[i] = u[i] - h;
            let b = refused(self.neg_loglik(delay, &y))?;
            y[i] = u[i];
            let (Some(a), Some(b)) = (a, b) else {
                return Ok(None);
            };
            g[i] = -(a - b) / (2.0 * h);
            sides.push((a, b));
        }
        Ok(Some((f0, g, sides)))
    }

    /// Where [`Problem::maximise_near`] starts: the neighbour's optimum in the optimiser's
    /// coordinates, if it is one of these constants (finite there, not a Monte Carlo
    /// estimate).
    #[cfg(feature = "optimise")]
    fn newton_start(&self, m: &Mle) -> Option<nalgebra::DVector<f64>> {
        let u = self.to_internal(&m.values);
        (m.values.len() == self.constants.len() && !m.noisy && u.iter().all(|v| v.is_finite()))
            .then(|| nalgebra::DVector::from_vec(u))
    }

    /// Whether `m` has a full covariance, as [`Problem::maximise_near`]'s curvature needs:
    /// every constant a standard error, none on an edge, finite correlations.
    pub fn has_full_covariance(&self, m: &Mle) -> bool {
        m.values.len() == self.constants.len()
            && !m.noisy
            && m.se.iter().all(Option::is_some)
            && m.boundary.iter().all(Option::is_none)
            && m.correlation
                .as_ref()
                .is_some_and(|c| c.iter().all(|v| v.is_finite()))
    }

    /// The covariance of `m`'s constants in the optimiser's coordinates, from its
    /// standard errors (the delta method undone) and correlations.
    #[cfg(feature = "optimise")]
    fn work_covariance(&self, m: &Mle) -> DMatrix<f64> {
        let p = m.values.len();
        let su: Vec<f64> = (0..p)
            .map(|i| self.work_se(m, i).unwrap_or(f64::NAN))
            .collect();
        let corr = m
            .correlation
            .clone()
            .unwrap_or_else(|| DMatrix::identity(p, p));
        DMatrix::from_fn(p, p, |i, j| corr[(i, j)] * su[i] * su[j])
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
            calls: AtomicUsize::new(0),
            vertices: u0.len() + 1,
            accepted: std::sync::atomic::AtomicBool::new(false),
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
        let mle = self.observed_information(delay, &best, (values, evaluation), refused, None);
        // an interrupt during the Hessian's evaluations is not a boundary
        self.check_cancel()?;
        Ok(mle)
    }
}
