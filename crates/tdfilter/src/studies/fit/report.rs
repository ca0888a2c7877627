//! What `fit` reports: the profile, the constants at the best delay, the tests asked for and
//! the warnings, and its JSON form.

use super::*;

/// What `fit` reports (`tdfilter fit`, the Python `Scenario.fit`, the JSON schema of
/// `fit --json`): the profile, the best point's estimates and the warnings that name what
/// the record does not identify.
#[derive(Debug, Clone)]
pub struct Report {
    /// The estimator's name.
    pub estimator: &'static str,
    /// The candidate delays.
    pub delays: Vec<f64>,
    /// `ℓ` at each (`−∞` where the estimator failed).
    pub loglik: Vec<f64>,
    /// The delay estimate (when a range of delays was profiled).
    pub delay: Option<DelayEstimate>,
    /// The names of the fitted constants.
    pub names: Vec<String>,
    /// The estimates at the best candidate.
    pub mle: Mle,
    /// Sentences for what the record does not identify (and failed candidates).
    pub warnings: Vec<Warning>,
    /// The samples the log-likelihood counts: rows with at least one observed component,
    /// after the burn-in.
    pub nobs: usize,
    /// The quantities fitted: the constants, and the delay when a range was profiled
    /// (parameters left in the extended state are filtered, not counted).
    pub fitted: usize,
    /// The law of the initial data, and the samples the diffuse start leaves out.
    pub start: crate::model::Start,
    /// Leading samples whose log-density is left out (the diffuse start's burn-in).
    pub burn_in: usize,
    /// Which delay was profiled (the state delay `h`, the known input's dead time `τ` of
    /// model.md §12, a further state delay of model.md §3): the JSON's `profiled`.
    pub profiled: DelayKind,
    /// Per constant of `names`, whether it is fitted on the log scale (a scale, an
    /// intensity: its Wald interval is `exp(ln v ± z se_ln)`): the JSON's `scale`.
    pub log_scale: Vec<bool>,
}

/// The delayed model against the same model without the delayed term (`fit
/// --without-delay`, model.md §9 "Model choice").
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DelayTest {
    /// `ℓ` of the model without the delayed term, at its maximum.
    pub loglik: f64,
    /// Its fitted quantities (the constants left, and the input's dead time where it is
    /// profiled) and its criteria.
    pub fitted: usize,
    /// `2 k0 − 2 ℓ0`.
    pub aic: f64,
    /// `k0 ln(nobs) − 2 ℓ0`.
    pub bic: f64,
    /// The likelihood-ratio statistic `2 (ℓ − ℓ0)` (the JSON's `lr_statistic`).
    #[serde(rename = "lr_statistic")]
    pub statistic: f64,
    /// Its degrees of freedom: the quantities the delayed model has more (at least 1).
    pub df: usize,
    /// `P(χ²_df > statistic)`.
    pub p_value: f64,
    /// Whether the χ² law is only approximate: the delay of the removed term was
    /// profiled, and it is not identified without its term (the test's regularity fails;
    /// compare the criteria too). With that delay held fixed — another delay profiled in
    /// both models, or no delay profiled — the test is the regular one.
    pub approximate: bool,
    /// The profiled delay at the null model's maximum, where another delay than the
    /// removed term's is profiled (the JSON's `profiled_again`, under the column `again`).
    #[serde(rename = "profiled_again", skip_serializing_if = "Option::is_none")]
    pub null_delay: Option<f64>,
    /// Which delay that is (`input_delay`, `delay2`, ...).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub again: Option<String>,
    /// The same where it is the input's dead time `τ`.
    pub input_delay: Option<f64>,
    /// The term removed: `delay2`, ... for a `[[model.delayed]]` one; `None` (not in the
    /// JSON) for the first, `a_delay`'s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub term: Option<String>,
}

impl Report {
    /// The test of the delayed term of `term`: `without` is
    /// [`Problem::without_delayed_term`] of the problem this report is of. The null model
    /// is maximised over everything this one was maximised over that it still has: its
    /// constants and, where this report profiles another delay than the term's (the
    /// input's dead time `τ`, another state delay), that delay over the same candidates
    /// (so the statistic does not depend on the scenario's value, which is only a start).
    #[cfg(feature = "optimise")]
    pub fn test_delay(&self, without: &Problem, term: DelayKind) -> Result<DelayTest> {
        use statrs::distribution::{ChiSquared, ContinuousCDF};
        let profiles_other = self.profiled != term && self.delays.len() > 1;
        let (mle, null_delay) = if profiles_other {
            let points = without.profile(&self.delays)?;
            let best = points
                .iter()
                .filter_map(|(tau, r)| r.as_ref().ok().map(|m| (*tau, m)))
                .filter(|(_, m)| m.evaluation.loglik.is_finite())
                .max_by(|a, b| a.1.evaluation.loglik.total_cmp(&b.1.evaluation.loglik))
                .ok_or_else(|| Error::Invalid {
                    what: "fit (the model without the delayed term)".into(),
                    message: format!(
                        "the estimator failed at every candidate of {}: {}",
                        self.profiled.noun(),
                        points
                            .iter()
                            .find_map(|(_, r)| r.as_ref().err())
                            .map_or(String::new(), ToString::to_string)
                    ),
                })?;
            (best.1.clone(), Some(best.0))
        } else {
            let delay = self
                .delay
                .as_ref()
                .map_or(self.delays[0], |d| d.grid_best.0);
            (without.maximise(delay)?, None)
        };
        let loglik = mle.evaluation.loglik;
        let fitted = without.constants().len() + usize::from(profiles_other);
        let df = self.fitted.saturating_sub(fitted).max(1);
        let statistic = (2.0 * (self.mle.evaluation.loglik - loglik)).max(0.0);
        let chi2 = ChiSquared::new(df as f64).map_err(|e| Error::Invalid {
            what: "fit".into(),
            message: format!("the χ² law with {df} degrees of freedom: {e}"),
        })?;
        let k = fitted as f64;
        Ok(DelayTest {
            loglik,
            fitted,
            aic: 2.0 * k - 2.0 * loglik,
            bic: k * (self.nobs as f64).ln() - 2.0 * loglik,
            statistic,
            df,
            p_value: chi2.sf(statistic),
            approximate: self.profiled == term && self.delay.is_some(),
            // the dead time under its own key, as the JSON always had it; another delay
            // under `profiled_again`, named by `again`
            null_delay: null_delay.filter(|_| self.profiled != DelayKind::Input),
            again: null_delay
                .filter(|_| self.profiled != DelayKind::Input)
                .map(|_| self.profiled.column()),
            input_delay: null_delay.filter(|_| self.profiled == DelayKind::Input),
            term: (term != DelayKind::State).then(|| term.column()),
        })
    }
}

impl Report {
    /// Akaike's criterion, `2 k − 2 ℓ` (`k` = [`Report::fitted`]).
    pub fn aic(&self) -> f64 {
        2.0 * self.fitted as f64 - 2.0 * self.mle.evaluation.loglik
    }

    /// The Bayesian (Schwarz) criterion, `k ln(nobs) − 2 ℓ`.
    pub fn bic(&self) -> f64 {
        self.fitted as f64 * (self.nobs as f64).ln() - 2.0 * self.mle.evaluation.loglik
    }
}

impl Report {
    /// The JSON object of `fit --json`: `estimator`, `loglik`, `delay` (`estimate`,
    /// `ci95` with `null` for an open end, `grid`, `loglik` with `null` where the estimator
    /// failed) or `null`, `parameters` (`estimate`, `se`, `ci95`, `method`: `"mle"` with
    /// Wald intervals (with a delay profiled, the profile likelihood's over it, model.md
    /// §9) or `"online"` with the filtered mean and standard deviation at `T`;
    /// `scale`: `"log"` where the Wald interval is formed on the logarithm, else
    /// `"linear"`; `boundary`: the constraint an optimum on an edge stands against, or `null`),
    /// `nobs`, `fitted` (the quantities counted by the criteria), `aic`, `bic`, `start`,
    /// `burn_in`, `evaluations`, `seconds`, `warnings` (the sentences of
    /// [`Report::warnings`]) and `warning_kinds` (each one's [`WarningKind`], by name).
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        FitJson::of_report(self, evaluations, seconds).to_value()
    }
}

impl Problem {
    /// The report of a [`Problem::profile`] over `delays`: with more than one candidate
    /// the delay is estimated (and counts as a fitted quantity), with one it is held
    /// fixed; an error if the estimator failed everywhere.
    pub fn report(&self, delays: &[f64], points: &[(f64, Result<Mle>)]) -> Result<Report> {
        let profiled = delays.len() > 1;
        let mut warnings = Vec::new();
        let loglik = profile_loglik(points);
        if self.profiled == DelayKind::Input && self.constant_input() {
            warnings.push(Warning::new(WarningKind::Identification, CONSTANT_INPUT));
        }
        let failed: Vec<(f64, String)> = points
            .iter()
            .filter_map(|(h, r)| r.as_ref().err().map(|e| (*h, e.to_string())))
            .collect();
        if let Some((h, e)) = failed.first() {
            warnings.push(Warning::new(WarningKind::Grid, format!(
                "{} of {} candidate delays: the estimator failed (log-likelihood -inf), first at h = {h}: {e}",
                failed.len(),
                delays.len()
            )));
        }
        let best = (0..loglik.len())
            .filter(|&i| loglik[i].is_finite())
            .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))
            .ok_or_else(|| Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "the estimator failed at every candidate delay: {}",
                    failed.first().map_or("", |f| f.1.as_str())
                ),
            })?;
        let mle = points[best].1.as_ref().map_err(Clone::clone)?.clone();
        let delay = if profiled && self.profiled == DelayKind::Input {
            dead_time_estimate(delays, &loglik)
        } else if profiled {
            delay_estimate(delays, &loglik)
        } else {
            None
        };
        if let Some(d) = &delay {
            delay_warnings(d, delays, self.record.dt(), self.profiled, &mut warnings);
        }
        let mle = match &delay {
            Some(d) => self.over_delay(mle, d, points, best, &mut warnings),
            None => mle,
        };
        let names: Vec<String> = self.constants.iter().map(ToString::to_string).collect();
        if let Some(r) = mle.evaluation.ptd_bound_ratio.filter(|r| *r > 1.01) {
            warnings.push(Warning::new(WarningKind::Approximation, format!(
                "the {} filter's cross-covariance P(t,t-h) breaks the bound |Ptd_ij| <= sqrt(P_ii P_jj(t-h)) by a factor {} at the end of the record: no Gaussian law has these moments, so its likelihood and its online estimates' uncertainties are not to be believed (docs/reproduction.md §2; gaussian-closure or ekf are consistent)",
                self.spec.estimator.name(),
                Num(r)
            )));
        }
        if let Some(w) = self.approximate_likelihood() {
            warnings.push(w);
        }
        identifiability_warnings(&names, &mle, points, &delay, &mut warnings);
        // at the best candidate, with the delay held there (the conditional information)
        #[cfg(feature = "optimise")]
        if let (h, Ok(at_best)) = &points[best]
            && at_best.se.iter().any(Option::is_some)
        {
            let shares = self.information_shares(*h, at_best)?;
            one_sample_warnings(
                &names,
                &mle,
                &shares,
                self.first_sample_remedy(),
                &mut warnings,
            );
        }
        let burn_in = mle.evaluation.burn_in;
        let nobs = self
            .record
            .samples()
            .skip(burn_in)
            .filter(|y| y.iter().any(|v| !v.is_nan()))
            .count();
        let fitted = self.constants.len() + usize::from(delay.is_some());
        Ok(Report {
            estimator: self.spec.estimator.name(),
            delays: delays.to_vec(),
            loglik,
            delay,
            names,
            mle,
            warnings,
            nobs,
            fitted,
            start: self.prior.start(),
            burn_in,
            profiled: self.profiled,
            log_scale: self.positive.clone(),
        })
    }
}
