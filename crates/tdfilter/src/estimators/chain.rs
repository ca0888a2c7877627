//! The linear chain trick (model.md §8): the delay replaced by `k` first-order stages.

use super::steady::Convergence;
use crate::error::{Error, Result};
use crate::model::{Alloc, Coefficients, DelayModel, Frame, MatrixOf, VectorOf};
use crate::model::{Grid, Prior};
use crate::validate::all_finite;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim, U1};

/// The approximation users of ODE-only tools (pomp, Data2Dynamics) are told to use for a
/// hard delay: each delayed component `x_c(t-h)` replaced by the last of `k` stages
/// `ds_1 = (k/h)(x_c - s_1) dt`, `ds_j = (k/h)(s_{j-1} - s_j) dt` (an Erlang-distributed
/// delay of mean `h` and variance `h²/k`, exact only as `k → ∞`), and an ordinary extended
/// Kalman filter on the augmented state `[z, s]` of `N + r k` entries, discretised as the
/// delay-augmented EKF is (model.md §8): update with `y_k`, then one Euler step — or, for
/// point samples of a linear model, the exact transition of the chain's linear system
/// ([`ErlangChain::with_transition`], model.md §4 "Exact between samples").
///
/// Its estimates, likelihood and cost are those of the chain, so the price of
/// approximating the delay is measured against the exact `ekf` on the same records.
///
/// For a linear model its gain converges, and from then on (as the `ekf`'s, model.md §8,
/// [`super::STEADY_TOLERANCE`]) a step updates and predicts the mean alone with the gain,
/// the innovation covariance and the covariance frozen, back to the full recursion at a
/// missing sample until the gain has converged again.
#[derive(Debug, Clone)]
pub struct ErlangChain<D: Dim, O: Dim>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The known input (model.md §12): `c0` and `A0` of the frame, step by step.
    input: Option<crate::model::KnownInput<D, O>>,
    model: DelayModel<D, O>,
    frame: Frame<D, O>,
    grid: Grid,
    k: usize,
    stages: usize,
    /// One chain of stages per delayed term and component it reads: the term (0 the
    /// first, `i` the model's `extra_delays()[i - 1]`), the component, the stages' rate
    /// `k / h_term` (model.md §3, "Several delays").
    chains: Vec<(usize, usize, f64)>,
    x: DVector<f64>,
    sigma: DMatrix<f64>,
    r_dt: DMatrix<f64>,
    loglik: f64,
    mean: VectorOf<D>,
    cov: MatrixOf<D, D>,
    /// Whether the steady state may be entered (a linear model, not turned off).
    steady_allowed: bool,
    /// The frozen gain `W` (`len x M`), `S⁻¹`, `log det S` in the steady state.
    steady: Option<(DMatrix<f64>, DMatrix<f64>, f64)>,
    steady_from: usize,
    /// `(R/dt)⁻¹` and `log det(R/dt)` of a complete sample.
    r_dt_inv: DMatrix<f64>,
    r_dt_logdet: f64,
    convergence: Convergence,
    /// The exact transition of the chain's linear system between samples, where the
    /// filter was built for it (model.md §4, "Exact between samples").
    exact: Option<crate::model::ExactTransition<nalgebra::Dyn>>,
}

impl<D: Dim, O: Dim> ErlangChain<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// The chain of `stages` stages for `model` on `grid` (constant coefficients).
    pub fn new(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        stages: usize,
    ) -> Result<Self> {
        Self::with_horizon(model, prior, grid, stages, None)
    }

    /// As [`ErlangChain::new`], for a run of at most `horizon` steps when one is given (the
    /// known input's dead-time history then holds no more than the run).
    pub fn with_horizon(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        stages: usize,
        horizon: Option<usize>,
    ) -> Result<Self> {
        Self::with_transition(model, prior, grid, stages, horizon, false)
    }

    /// As [`ErlangChain::with_horizon`], with the exact transition of the chain's linear
    /// system between samples when `exact` (model.md §4, "Exact between samples": for a
    /// linear model, the stages included): `e^{J dt}`, the held input's integral with its
    /// dead time's switch inside the step, and Van Loan's noise integral, in place of one
    /// Euler step. An error for a model that is not linear.
    pub fn with_transition(
        model: DelayModel<D, O>,
        prior: &Prior<D>,
        grid: Grid,
        stages: usize,
        horizon: Option<usize>,
        exact: bool,
    ) -> Result<Self> {
        super::EstimatorOption::Stages.check(stages)?;
        let (nd, _) = model.dims();
        let n = nd.value();
        prior.check_dim(n)?;
        let t0 = grid.t0();
        let frame = Frame::new(&model, t0)?;
        let chains: Vec<(usize, usize, f64)> = model
            .delayed_components_of_terms(t0)
            .into_iter()
            .enumerate()
            .flat_map(|(term, (h, comps))| {
                comps.into_iter().map(move |c| (term, c, stages as f64 / h))
            })
            .collect();
        let len = n + chains.len() * stages;
        // The stages start on the initial function (its prior mean), with z(t0) and the
        // initial function sharing one random offset, as the EKF's prior (model.md §8).
        let component = |i: usize| if i < n { i } else { chains[(i - n) / stages].1 };
        let x = DVector::from_fn(len, |i, _| {
            if i < n {
                prior.m0()[i]
            } else {
                prior.m_hist()[component(i)]
            }
        });
        let sigma = DMatrix::from_fn(len, len, |i, j| {
            prior.initial_covariance((i >= n, component(i)), (j >= n, component(j)))
        });
        let b = model.coefficients().obs_b(t0);
        let r = &b * b.transpose() / grid.dt();
        let r_dt = DMatrix::from_column_slice(r.nrows(), r.ncols(), r.as_slice());
        let r_chol = r_dt
            .clone()
            .cholesky()
            .ok_or_else(|| Error::NotPositiveDefinite {
                what: "R/dt".into(),
            })?;
        let r_dt_logdet = super::gaussian::cholesky_logdet(&r_chol);
        let r_dt_inv = r_chol.inverse();
        let steady_allowed = model.is_linear();
        let input = model.known_input(&frame, &grid, horizon)?;
        if exact && !model.is_linear() {
            return Err(Error::Invalid {
                what: "erlang-chain".into(),
                message: "the exact transition needs a linear model (model.md §4)".into(),
            });
        }
        let mut chain = Self {
            exact: None,
            input,
            steady_allowed,
            steady: None,
            steady_from: 0,
            r_dt_inv,
            r_dt_logdet,
            convergence: Convergence::default(),
            frame,
            grid,
            k: 0,
            stages,
            chains,
            x,
            sigma,
            r_dt,
            loglik: 0.0,
            mean: prior.m0().clone(),
            cov: prior.p0().clone(),
            model,
        };
        if exact {
            let (_, frac) = crate::model::dead_time_steps(chain.model.delays().input, grid.dt())?;
            let j0 = chain.frame.a1.clone();
            let j1: Vec<MatrixOf<D, D>> = std::iter::once(chain.frame.a1d.clone())
                .chain(chain.model.extra_delays().iter().map(|t| t.a1d.clone()))
                .collect();
            let jac = chain.augmented_jacobian(&j0, &j1);
            let len = jac.nrows();
            let q = DMatrix::from_fn(len, len, |i, l| {
                if i < n && l < n {
                    chain.frame.q[(i, l)]
                } else {
                    0.0
                }
            });
            chain.exact = Some(crate::model::ExactTransition::new(
                &jac,
                &q,
                grid.dt(),
                frac,
            )?);
        }
        Ok(chain)
    }

    /// The chain's drift matrix `J` on `[z, s]` (model.md §8): `j0` on `z`, each delayed
    /// term's `j1[term]` on the last stages of its chains (the delayed components), each
    /// stage relaxing towards the one before at its chain's rate `k / h_term`.
    fn augmented_jacobian(&self, j0: &MatrixOf<D, D>, j1: &[MatrixOf<D, D>]) -> DMatrix<f64> {
        let n = self.model.dims().0.value();
        let len = self.x.len();
        let last = |c: usize| n + c * self.stages + self.stages - 1;
        let mut jac = DMatrix::zeros(len, len);
        for i in 0..n {
            for l in 0..n {
                jac[(i, l)] = j0[(i, l)];
            }
            for (c, &(term, comp, _)) in self.chains.iter().enumerate() {
                jac[(i, last(c))] = j1[term][(i, comp)];
            }
        }
        for (c, &(_, comp, rate)) in self.chains.iter().enumerate() {
            for j in 0..self.stages {
                let row = n + c * self.stages + j;
                let from = if j == 0 { comp } else { row - 1 };
                jac[(row, from)] += rate;
                jac[(row, row)] -= rate;
            }
        }
        jac
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        let frozen = self
            .steady
            .as_ref()
            .map_or(0, |(g, s, _)| g.len() + s.len());
        let exact = self
            .exact
            .as_ref()
            .map_or(0, |e| e.f.len() + e.gamma.len() + e.jump.len() + e.q.len());
        8 * (self.sigma.len()
            + self.x.len()
            + self.r_dt.len()
            + self.r_dt_inv.len()
            + frozen
            + exact)
    }

    /// The same filter without the steady-state phase when `allowed` is false.
    pub fn with_steady_state(mut self, allowed: bool) -> Self {
        self.steady_allowed = allowed && self.model.is_linear();
        self
    }

    /// The step from which the gain is frozen, while the filter is in its steady state.
    pub fn steady_since(&self) -> Option<usize> {
        self.steady.as_ref().map(|_| self.steady_from)
    }

    /// Give the known input `u_k` of the next step (model.md §12).
    pub fn set_input(&mut self, u: &[f64]) -> Result<()> {
        match &mut self.input {
            Some(input) => input.apply(u, &mut self.frame),
            None => Err(crate::estimators::no_input()),
        }
    }

    /// Consume `y_k`: measurement update, then the chain's step, Euler's or exact (of its
    /// mean alone in the steady state).
    pub fn step(&mut self, y: &VectorOf<O>) -> Result<()> {
        if let Some(input) = &mut self.input {
            input.take(self.k)?;
        }
        if self.steady.is_some() {
            if crate::estimators::is_complete(y.as_slice()) {
                return self.steady_step(y);
            }
            self.steady = None;
            self.convergence.reset();
        }
        self.full_step(y)
    }

    /// The steady-state step: `ν`, `x += W ν`, `ℓ` with the frozen `S`, the mean's step.
    fn steady_step(&mut self, y: &VectorOf<O>) -> Result<()> {
        let Some((gain, s_inv, s_logdet)) = &self.steady else {
            return self.full_step(y);
        };
        let n = self.model.dims().0.value();
        let f = &self.frame;
        let yv = DVector::from_column_slice(y.as_slice());
        let hx = DVector::from_fn(yv.len(), |i, _| {
            (0..n).map(|j| f.obs_a[(i, j)] * self.x[j]).sum::<f64>()
        });
        let a0 = DVector::from_column_slice(f.obs_a0.as_slice());
        let nu = &yv - a0 - hx;
        self.loglik += super::gaussian::loglik_term(
            &yv,
            (&self.r_dt_inv, self.r_dt_logdet),
            &nu,
            (s_inv, *s_logdet),
        );
        self.x += gain * nu;
        let next = self.predicted_mean();
        if !all_finite(next.as_slice()) {
            return Err(Error::Diverged {
                step: self.k,
                time: self.grid.time(self.k),
                quantity: "m is not finite",
            });
        }
        self.x = next;
        let nd = self.model.dims().0;
        self.mean = VectorOf::<D>::from_fn_generic(nd, U1, |i, _| self.x[i]);
        self.k += 1;
        Ok(())
    }

    /// `z(t - h_term)` as the chain reads it: the last stages of the term's chains (zero
    /// in the components it does not read).
    fn stage_means(&self, term: usize) -> VectorOf<D> {
        let n = self.model.dims().0.value();
        let mut zd = VectorOf::<D>::zeros_generic(self.model.dims().0, U1);
        for (c, &(t, comp, _)) in self.chains.iter().enumerate() {
            if t == term {
                zd[comp] = self.x[n + c * self.stages + self.stages - 1];
            }
        }
        zd
    }

    /// The step of the mean: Euler's `z' = z + f(z, ŝ) dt` with `ŝ` the last stages, the
    /// stages relaxing towards `z`; or the exact `F x + Γ [c̄; 0] + jump [bu_delay (u_old −
    /// u_new); 0]` (model.md §4, "Exact between samples").
    fn predicted_mean(&self) -> DVector<f64> {
        let (nd, _) = self.model.dims();
        let (n, dt) = (nd.value(), self.grid.dt());
        if let Some(exact) = &self.exact {
            // F x + Γ [c̄; 0] + jump [bu_delay (u_old − u_new); 0] (model.md §4)
            let mut c = DVector::zeros(self.x.len());
            for i in 0..n {
                c[i] = self.frame.c0[i];
            }
            let mut next = &exact.f * &self.x + &exact.gamma * &c;
            if let Some(input) = &self.input {
                let jump = input.delayed_jump();
                let mut j = DVector::zeros(self.x.len());
                for i in 0..n {
                    j[i] = jump[i];
                }
                next += &exact.jump * j;
            }
            return next;
        }
        let z = VectorOf::<D>::from_fn_generic(nd, U1, |i, _| self.x[i]);
        let mut drift = self.model.drift(&self.frame, &z, &self.stage_means(0));
        for t in 1..=self.model.extra_delays().len() {
            self.model
                .add_extra_term(t - 1, &mut drift, &z, &self.stage_means(t));
        }
        let mut next = self.x.clone();
        for i in 0..n {
            next[i] += drift[i] * dt;
        }
        for (c, &(_, comp, rate)) in self.chains.iter().enumerate() {
            for j in 0..self.stages {
                let row = n + c * self.stages + j;
                let from_value = if j == 0 {
                    self.x[comp]
                } else {
                    self.x[row - 1]
                };
                next[row] += rate * (from_value - self.x[row]) * dt;
            }
        }
        next
    }

    /// The full step: the covariance's update and prediction with the mean's.
    fn full_step(&mut self, y: &VectorOf<O>) -> Result<()> {
        let (k, dt, t) = (self.k, self.grid.dt(), self.grid.time(self.k));
        let (nd, _) = self.model.dims();
        let n = nd.value();
        let len = self.x.len();
        let m = y.len();
        let f = &self.frame;
        let observed: Vec<bool> = y.iter().map(|v| !v.is_nan()).collect();
        // Update with the observed components (model.md §10: zero rows, decoupled R/dt).
        let h = DMatrix::from_fn(m, len, |i, j| {
            if j < n && observed[i] {
                f.obs_a[(i, j)]
            } else {
                0.0
            }
        });
        let r = crate::estimators::decoupled(&self.r_dt, |i| observed[i]);
        let yv = DVector::from_fn(m, |i, _| if observed[i] { y[i] } else { 0.0 });
        let a0 = DVector::from_fn(m, |i, _| if observed[i] { f.obs_a0[i] } else { 0.0 });
        let s = &h * &self.sigma * h.transpose() + &r;
        let diverged = |quantity| Error::Diverged {
            step: k,
            time: t,
            quantity,
        };
        let s_chol = s
            .cholesky()
            .ok_or_else(|| diverged("the innovation covariance is not positive definite"))?;
        let r_chol = r
            .clone()
            .cholesky()
            .ok_or_else(|| Error::NotPositiveDefinite {
                what: "R/dt".into(),
            })?;
        let logdet = super::gaussian::cholesky_logdet::<nalgebra::Dyn>;
        let nu = &yv - &a0 - &h * &self.x;
        self.loglik += 0.5
            * (yv.dot(&r_chol.solve(&yv)) + logdet(&r_chol)
                - nu.dot(&s_chol.solve(&nu))
                - logdet(&s_chol));
        let u = &self.sigma * h.transpose(); // Σ Hᵀ
        let gain = s_chol.solve(&u.transpose()).transpose(); // Σ Hᵀ S⁻¹
        self.x += &gain * nu;
        self.sigma -= &gain * u.transpose();

        // Predict: z' = z + f(z, ŝ) dt with ŝ the last stages (or the exact transition); the
        // chains relax towards z.
        let next = self.predicted_mean();
        let f = &self.frame;
        let z = VectorOf::<D>::from_fn_generic(nd, U1, |i, _| self.x[i]);
        let zd = self.stage_means(0);
        let sigma = match &self.exact {
            Some(exact) => &exact.f * &self.sigma * exact.f.transpose() + &exact.q,
            None => {
                let a2 = self.model.a2();
                let mut j0 = &f.a1 + a2.dot_delayed(&zd);
                if let Some(j) = self.model.current_jacobian(&z) {
                    j0 += j; // a name in `a` (model.md §8)
                }
                // each further term: its bilinear part at its own stages' means
                let mut j1 = vec![&f.a1d + a2.dot_current(&z)];
                for (t, term) in self.model.extra_delays().iter().enumerate() {
                    if !term.a2.terms().is_empty() {
                        j0 += term.a2.dot_delayed(&self.stage_means(t + 1));
                    }
                    j1.push(&term.a1d + term.a2.dot_current(&z));
                }
                let phi = DMatrix::identity(len, len) + self.augmented_jacobian(&j0, &j1) * dt;
                let mut q = DMatrix::zeros(len, len);
                for i in 0..n {
                    for l in 0..n {
                        q[(i, l)] = f.q[(i, l)] * dt;
                    }
                }
                &phi * &self.sigma * phi.transpose() + q
            }
        };
        self.sigma = (&sigma + sigma.transpose()) * 0.5;
        if !all_finite(next.as_slice()) {
            return Err(diverged("m is not finite"));
        }
        if !all_finite(self.sigma.as_slice()) {
            return Err(diverged("P is not finite"));
        }
        if (0..len).any(|i| self.sigma[(i, i)] < 0.0) {
            return Err(diverged("P has a negative variance"));
        }
        self.x = next;
        self.mean = VectorOf::<D>::from_fn_generic(nd, U1, |i, _| self.x[i]);
        self.cov = MatrixOf::<D, D>::from_fn_generic(nd, nd, |i, j| self.sigma[(i, j)]);
        if self.steady_allowed && observed.iter().all(|&o| o) {
            let s_inv = s_chol.inverse();
            let watched = gain
                .iter()
                .chain(s_inv.iter())
                .chain(self.cov.iter())
                .copied();
            if self.convergence.converged(watched) {
                self.steady = Some((gain, s_inv, logdet(&s_chol)));
                self.steady_from = k + 1;
            }
        } else {
            self.convergence.reset();
        }
        self.k += 1;
        Ok(())
    }
}

impl<D: Dim, O: Dim> ErlangChain<D, O>
where
    DefaultAllocator: Alloc<D, O>,
{
    /// No burn-in: the diffuse start is the `ekf`'s (model.md §2, "The start").
    pub fn loglik_burn_rows(&self) -> usize {
        0
    }
}

super::runtime::reference_estimator!(ErlangChain {
    mean: mean,
    cov: cov
});

/// The `erlang-chain`'s [`Descriptor`](super::Descriptor).
pub(crate) struct ChainDescriptor;

/// The one [`ChainDescriptor`].
pub(crate) const DESCRIPTOR: ChainDescriptor = ChainDescriptor;

impl super::Descriptor for ChainDescriptor {
    fn options(&self) -> &'static [super::EstimatorOption] {
        &[super::EstimatorOption::Stages]
    }

    fn likelihood(&self) -> super::Likelihood {
        super::Likelihood::Approximate
    }

    fn approximation(&self, spec: &super::EstimatorSpec) -> Option<String> {
        Some(format!(
            "the erlang-chain likelihood is approximate: its {} stages spread the delay over an Erlang law (model.md §8); the ekf is exact for this model (--estimator ekf)",
            spec.stages()
        ))
    }

    fn supports(&self) -> super::Supports {
        super::Supports {
            every_start: false,
            names_in_a: true,
            exact_transition: super::ExactBetweenSamples::Linear,
            several_delays: true,
        }
    }

    /// Three `(N + r k)²` matrices of the augmented state, and the exact transition's
    /// four (`F`, `Γ`, the jump's, `Q_δ`) with its construction's `(2 (N + r k))²` blocks.
    fn memory_bytes(&self, spec: &super::EstimatorSpec, s: super::Sizes) -> u128 {
        let len = s.n as u128 + s.r as u128 * spec.stages() as u128;
        len.saturating_mul(len).saturating_mul((3 + 4 + 2 * 4) * 8)
    }

    /// The augmented covariance's update, `(N + r k)²/2` multiply-adds.
    fn work_per_step(&self, spec: &super::EstimatorSpec, s: super::Sizes) -> f64 {
        let len = (s.n + s.r * spec.stages()) as f64;
        len * len / 2.0
    }

    fn build(&self, b: &super::Build<'_>) -> Result<Box<dyn super::RuntimeFilter>> {
        super::runtime::build_in_dims!(b, ErlangChain, |model, prior, b| {
            ErlangChain::with_transition(
                model,
                &prior,
                b.grid,
                b.spec.stages(),
                b.spec.horizon,
                b.exact,
            )?
        })
    }
}
