//! The log-likelihood of a record at a delay and constants (model.md §9): one run of the
//! estimator, against the no-signal model.

use super::*;

/// One evaluation of the log-likelihood.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The log-density of the record's samples: the estimator's `ℓ` (model.md §9) plus the
    /// no-signal density it is relative to, so that values with different noise scales
    /// compare.
    pub loglik: f64,
    /// The unknown parameters left in the extended state: `(name, m(T), var(T))`.
    pub online: Vec<(String, f64, f64)>,
    /// The samples, from the first, whose log-density is left out (the diffuse start's
    /// burn-in, model.md §2); 0 otherwise.
    pub burn_in: usize,
    /// For a filter with a cross-covariance `P(t, t-h)` (Theorem 1's): the largest
    /// `|Ptd_ij| / sqrt(P_ii P_jj(t-h))` at the end of the record, which no Gaussian law
    /// puts above 1 ([`crate::estimators::diagnostics::covariance_diagnostics`]).
    pub ptd_bound_ratio: Option<f64>,
}

impl Problem {
    /// `ℓ` of the record with the delay `delay` and the constants at `values`.
    pub fn loglik(&self, delay: f64, values: &[f64]) -> Result<Evaluation> {
        let (ext, mut est) = self.evaluation_at(delay, values)?;
        self.consume(&mut est, &ext)
    }

    /// One evaluation's model and estimator (at step 0) at `delay` and `values`, counted,
    /// unless the fit was cancelled.
    pub(super) fn evaluation_at(
        &self,
        delay: f64,
        values: &[f64],
    ) -> Result<(ExtendedModel, [Box<dyn RuntimeFilter>; 1])> {
        self.check_cancel()?;
        self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
        let ext = self.extended(delay, values)?;
        let spec = self.spec.horizon(self.record.steps());
        let est = [runtime_estimator(
            &ext,
            &self.online_prior,
            self.record.grid(),
            spec,
        )?];
        Ok((ext, est))
    }

    /// Run `est` (at step 0) over the record through the run layer, checking the cancel
    /// flag at every row: its `ℓ` plus `no_signal`, and the online estimates of `ext`'s
    /// unknown parameters.
    pub(super) fn consume(
        &self,
        estimator: &mut [Box<dyn RuntimeFilter>],
        ext: &ExtendedModel,
    ) -> Result<Evaluation> {
        let mut sink = crate::run::Cancellable::new(self.cancel.as_deref());
        let outcome = crate::run::run::<_, _, Error>(
            &mut &self.record,
            estimator,
            self.record.steps(),
            &mut sink,
        )?;
        if let Some(Some(failure)) = outcome.failures.into_iter().next() {
            return Err(failure.error);
        }
        let est = estimator.first().ok_or_else(|| Error::Invalid {
            what: "fit".into(),
            message: "no estimator to run".into(),
        })?;
        let burn = est.loglik_burn_rows();
        let no_signal = self.no_signal(&ext.obs_b, self.record.dt(), burn)?;
        let n_all = ext.dim();
        let online = ext
            .parameters
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let i = ext.n + j;
                (name.clone(), est.m()[i], est.p()[i * n_all + i])
            })
            .collect();
        let ptd_bound_ratio = est.ptd().map(|ptd| {
            crate::estimators::diagnostics::covariance_diagnostics(
                n_all,
                est.p(),
                Some(ptd),
                est.p_delayed(),
            )
            .ptd_bound_ratio
        });
        let evaluation = Evaluation {
            loglik: est.loglik() + no_signal,
            burn_in: burn,
            online,
            ptd_bound_ratio,
        };
        Ok(evaluation)
    }

    /// `Σ_k log N(y_k,O; 0, R_OO / dt)` over the observed components of `y_0 .. y_{R-1}`:
    /// the no-signal density the estimators' `ℓ` is relative to (model.md §9). Added to
    /// it, `ℓ` is the log-density of the samples themselves, comparable between noise
    /// scales (docs/identification.md).
    /// The total is remembered by `obs_b` and `burn` (the record and `dt` are the
    /// problem's), so that an optimiser that leaves the noise alone sums the record once.
    pub(super) fn no_signal(&self, obs_b: &DMatrix<f64>, dt: f64, burn: usize) -> Result<f64> {
        let key = |total| NoSignalKey {
            obs_b: obs_b.iter().map(|v| v.to_bits()).collect(),
            shape: obs_b.shape(),
            dt: dt.to_bits(),
            burn,
            total,
        };
        let probe = key(0.0);
        let known = |memo: &[NoSignalKey]| memo.iter().find(|k| k.same_as(&probe)).map(|k| k.total);
        if let Some(total) = self.no_signal_memo.lock().ok().and_then(|m| known(&m)) {
            return Ok(total);
        }
        let no_signal = NoSignal::new(obs_b, dt)?;
        let m = obs_b.nrows();
        let mut scratch = [nalgebra::DVector::zeros(m), nalgebra::DVector::zeros(m)];
        let mut total = 0.0;
        for y in self.record.samples().skip(burn) {
            total += no_signal.density_with(y, &mut scratch)?;
        }
        if let Ok(mut memo) = self.no_signal_memo.lock() {
            // a fit of the noise makes a new key at every evaluation: keep the last few
            if memo.len() >= NO_SIGNAL_MEMO {
                memo.remove(0);
            }
            memo.push(key(total));
        }
        Ok(total)
    }

    /// The terms of [`Problem::no_signal`], row by row: `log N(y_k,O; 0, R_OO / dt)`, 0 for
    /// a row with nothing observed and for the first `burn` rows.
    pub(super) fn no_signal_terms(
        &self,
        obs_b: &DMatrix<f64>,
        dt: f64,
        burn: usize,
    ) -> Result<Vec<f64>> {
        let no_signal = NoSignal::new(obs_b, dt)?;
        let mut terms = vec![0.0; self.record.steps()];
        for (term, y) in terms.iter_mut().zip(self.record.samples()).skip(burn) {
            *term = no_signal.density(y)?;
        }
        Ok(terms)
    }
}

/// How many of [`Problem::no_signal`]'s totals a problem remembers.
const NO_SIGNAL_MEMO: usize = 4;

/// One remembered [`Problem::no_signal`] total and what it was taken at (bit for bit).
#[derive(Debug, Clone)]
pub(super) struct NoSignalKey {
    obs_b: Vec<u64>,
    shape: (usize, usize),
    dt: u64,
    burn: usize,
    total: f64,
}

impl NoSignalKey {
    fn same_as(&self, other: &Self) -> bool {
        (self.shape, self.dt, self.burn) == (other.shape, other.dt, other.burn)
            && self.obs_b == other.obs_b
    }
}

/// One sample's no-signal density `log N(y_O; 0, R_OO / dt)` over its observed components
/// `O` (model.md §9), 0 when nothing is observed; the factor of the whole `R / dt` is taken
/// once, for the complete samples.
struct NoSignal {
    r_dt: DMatrix<f64>,
    complete: Gaussian,
}

/// A zero-mean Gaussian's Cholesky factor and log-determinant.
struct Gaussian {
    chol: nalgebra::Cholesky<f64, Dyn>,
    logdet: f64,
}

impl Gaussian {
    fn new(cov: DMatrix<f64>) -> Result<Self> {
        let chol = cov.cholesky().ok_or_else(|| Error::NotPositiveDefinite {
            what: "observation.b bᵀ (R)".into(),
        })?;
        let logdet = chol.l_dirty().diagonal().iter().map(|v| 2.0 * v.ln()).sum();
        Ok(Self { chol, logdet })
    }

    fn log_density(&self, y: &nalgebra::DVector<f64>) -> f64 {
        let mut solved = y.clone();
        self.log_density_with(y, &mut solved)
    }

    /// [`Gaussian::log_density`] solving in `solved` (of `y`'s length), which it
    /// overwrites: the same arithmetic without an allocation.
    fn log_density_with(
        &self,
        y: &nalgebra::DVector<f64>,
        solved: &mut nalgebra::DVector<f64>,
    ) -> f64 {
        solved.copy_from(y);
        self.chol.solve_mut(solved);
        let quad = y.dot(solved);
        -0.5 * (quad + self.logdet + y.len() as f64 * (2.0 * std::f64::consts::PI).ln())
    }
}

impl NoSignal {
    fn new(obs_b: &DMatrix<f64>, dt: f64) -> Result<Self> {
        let r_dt = obs_b * obs_b.transpose() / dt;
        let complete = Gaussian::new(r_dt.clone())?;
        Ok(Self { r_dt, complete })
    }

    fn density(&self, y: &[f64]) -> Result<f64> {
        let mut scratch = [
            nalgebra::DVector::zeros(y.len()),
            nalgebra::DVector::zeros(y.len()),
        ];
        self.density_with(y, &mut scratch)
    }

    /// [`NoSignal::density`] with `scratch` (two vectors of `y`'s length: its copy and
    /// the solve's), so that a complete sample allocates nothing.
    fn density_with(
        &self,
        y: &[f64],
        [copy, solved]: &mut [nalgebra::DVector<f64>; 2],
    ) -> Result<f64> {
        if crate::estimators::is_complete(y) {
            copy.copy_from_slice(y);
            return Ok(self.complete.log_density_with(copy, solved));
        }
        let observed: Vec<usize> = (0..y.len()).filter(|&i| !y[i].is_nan()).collect();
        if observed.is_empty() {
            return Ok(0.0);
        }
        let r = DMatrix::from_fn(observed.len(), observed.len(), |i, j| {
            self.r_dt[(observed[i], observed[j])]
        });
        let yo = nalgebra::DVector::from_fn(observed.len(), |i, _| y[observed[i]]);
        Ok(Gaussian::new(r)?.log_density(&yo))
    }
}
