//! The fit façade (docs/identification.md): a [`FitRequest`] — what is profiled, what is
//! fitted, the tests asked for — prepared on a validated case and a record into a [`Fit`],
//! whose run gives the [`Fitted`] result and its JSON (`tdfilter fit --json`, Python's
//! `FitResult.to_dict()`). The command line and Python only map their arguments onto the
//! request and show the result.

use super::*;

/// What a fit is asked to do. Candidate delays are values in the record's time unit,
/// already checked against its step ([`parse_delays`], [`candidate_list`],
/// [`dead_time_candidate_list`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FitRequest {
    /// The constants fitted by maximum likelihood ([`FittedConstant`]).
    pub constants: Vec<FittedConstant>,
    /// The candidate state delays `h` profiled; `None`: the case's delay alone.
    pub delays: Option<Vec<f64>>,
    /// The candidate dead times `τ` of the known input profiled (model.md §12); with
    /// `delays` too, the joint profile over `(h, τ)`.
    pub input_delays: Option<Vec<f64>>,
    /// The checks of the one-step residuals at the best delay (model.md §11): a
    /// misspecification warning for a component whose Ljung–Box p-value is below 0.05.
    pub residuals: bool,
    /// The likelihood-ratio test against the model without the delayed term (model.md §9,
    /// "Model choice").
    pub without_delay: bool,
    /// Whether the caller named the estimator (else a fit takes the exact `ekf` where it
    /// can, [`fit_spec`]).
    pub estimator_named: bool,
}

/// A request prepared on a case and a record: the [`Problem`] and its candidates, ready to
/// run (and to be watched: [`Fit::candidates_done`] of [`Fit::total`]).
#[derive(Debug)]
pub struct Fit {
    problem: Problem,
    delays: Vec<f64>,
    input_delays: Option<Vec<f64>>,
    residuals: bool,
    without_delay: bool,
}

/// What a fit found: a profile with its report and the tests asked for, or a joint profile.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum Fitted {
    /// A profile over one delay (or the case's delay alone).
    Profile {
        /// The report.
        report: Report,
        /// Each candidate with its optimum or why the estimator failed there.
        points: Vec<(f64, Result<Mle>)>,
        /// The residuals' checks at the best candidate, if asked for, with that delay.
        residuals: Option<(f64, crate::studies::predictive::Residuals)>,
        /// The test of the delayed term, if asked for.
        without_delay: Option<DelayTest>,
    },
    /// The joint profile over `(h, τ)`.
    Joint(JointProfile),
}

impl FitRequest {
    /// The fit of this request on `record` under `case`, with the estimator `spec` (taken
    /// as it is where [`FitRequest::estimator_named`], else [`fit_spec`]'s choice). Refuses
    /// a joint profile with the residuals or the test of the delayed term (not available
    /// for it yet) and a joint grid over [`MAX_CANDIDATES`].
    pub fn prepare(&self, case: &Validated, record: Record, spec: EstimatorSpec) -> Result<Fit> {
        let joint = self.delays.is_some() && self.input_delays.is_some();
        if joint {
            for (given, what) in [
                (self.residuals, "the residuals' checks (--residuals)"),
                (
                    self.without_delay,
                    "the test of the delayed term (--without-delay)",
                ),
            ] {
                if given {
                    return Err(Error::Invalid {
                        what: "fit".into(),
                        message: format!(
                            "{what} is not available with a joint (h, τ) profile yet: profile one delay at a time for it"
                        ),
                    });
                }
            }
        }
        if let (Some(h), Some(tau)) = (&self.delays, &self.input_delays) {
            check_joint_grid(h.len(), tau.len())?;
        }
        // the estimator's memory is checked at the longest state delay it will run with
        let longest = self.delays.as_deref().map_or(case.model.delays.state, |h| {
            h.iter().copied().fold(0.0, f64::max)
        });
        let spec = fit_spec(
            spec,
            self.estimator_named,
            &case.system,
            &self.constants,
            record.dt(),
            longest,
        )?;
        let mut problem = Problem::from_case(case, record, spec, self.constants.clone())?;
        let (delays, input_delays) = match (&self.delays, &self.input_delays) {
            (Some(h), tau) => (h.clone(), tau.clone()),
            (None, Some(tau)) => {
                problem = problem.profiling_input_delay()?;
                (tau.clone(), None)
            }
            (None, None) => (vec![case.model.delays.state], None),
        };
        Ok(Fit {
            problem,
            delays,
            input_delays,
            residuals: self.residuals,
            without_delay: self.without_delay,
        })
    }
}

impl Fit {
    /// Stop (with [`Error::Cancelled`]) soon after `flag` is set.
    pub fn cancel_on(self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        Self {
            problem: self.problem.cancel_on(flag),
            ..self
        }
    }

    /// The problem it runs.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The candidates (or candidate pairs) it profiles.
    pub fn total(&self) -> usize {
        self.delays
            .len()
            .saturating_mul(self.input_delays.as_ref().map_or(1, Vec::len))
    }

    /// The candidates finished so far (of [`Fit::total`]; from another thread while it runs).
    pub fn candidates_done(&self) -> usize {
        self.problem.candidates_done().min(self.total())
    }

    /// The candidate delays of the profile (`h`, or `τ` when the dead time alone is
    /// profiled; `h` of a joint profile).
    pub fn delays(&self) -> &[f64] {
        &self.delays
    }

    /// The candidate dead times of a joint profile.
    pub fn input_delays(&self) -> Option<&[f64]> {
        self.input_delays.as_deref()
    }

    /// Which delay the profile is over.
    pub fn kind(&self) -> DelayKind {
        if self.problem.profiles_input_delay() {
            DelayKind::Input
        } else {
            DelayKind::State
        }
    }

    /// Run it: the profile (or the joint profile), its report, and the tests asked for.
    pub fn run(&self) -> Result<Fitted> {
        if let Some(taus) = &self.input_delays {
            return Ok(Fitted::Joint(
                self.problem.joint_profile(&self.delays, taus)?,
            ));
        }
        let points = self.problem.profile(&self.delays)?;
        let mut report = self.problem.report(&self.delays, &points)?;
        let residuals = if self.residuals {
            let at = report
                .delay
                .as_ref()
                .map_or(self.delays[0], |d| d.grid_best.0);
            let r = self.problem.residuals(at, &report.mle.values, None)?;
            for (c, check) in r.components.iter().enumerate() {
                if check.p_value < 0.05 {
                    report.warnings.push(Warning::new(WarningKind::Misspecification, format!(
                        "the normalised innovations of y{} are autocorrelated (Ljung–Box Q = {:.2} on {} lags, p = {:.3}): the model misses structure the record has",
                        c + 1,
                        check.ljung_box,
                        r.lags,
                        check.p_value
                    )));
                }
            }
            Some((at, r))
        } else {
            None
        };
        let without_delay = if self.without_delay {
            Some(report.test_delay(&self.problem.without_delayed_term()?)?)
        } else {
            None
        };
        Ok(Fitted::Profile {
            report,
            points,
            residuals,
            without_delay,
        })
    }
}

/// The model a fit found (model.md §9, "The fitted model"): the delays and the constants
/// at the fit's optimum, to write into the scenario ([`crate::io::fitted`]) so that every
/// command runs on it. The delays are the best candidates, whose constants and `ℓ` the
/// fit reports, not the parabola's refinement between candidates (a value the constants
/// were not maximised at): the fitted model's `ℓ` is the fit's.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedModel {
    /// The estimator of the fit's likelihood.
    pub estimator: Estimator,
    /// The state delay `h`, where the fit set it (profiled, or held at a candidate given).
    pub delay: Option<f64>,
    /// The input's dead time `τ`, where the fit profiled it.
    pub input_delay: Option<f64>,
    /// Each fitted constant with its estimate.
    pub constants: Vec<(FittedConstant, f64)>,
    /// The components of the scenario's extended state `z = [x, θ]` that leave it: the
    /// parameters fitted as constants (their rows and columns of the prior go).
    pub leaving: Vec<usize>,
}

impl Fit {
    /// The model `fitted` (this fit's result) found: [`FittedModel`].
    pub fn model(&self, fitted: &Fitted) -> FittedModel {
        let report = fitted.report();
        let best = |d: &Option<DelayEstimate>| d.as_ref().map(|d| d.grid_best.0);
        let profiled = best(&report.delay).or_else(|| self.delays.first().copied());
        let (delay, input_delay) = match fitted {
            Fitted::Joint(joint) => (profiled, best(&joint.input_delay)),
            Fitted::Profile { .. } if self.problem.profiles_input_delay() => (None, profiled),
            Fitted::Profile { .. } => (profiled, None),
        };
        let p = &self.problem;
        let leaving = p
            .constants
            .iter()
            .filter_map(|c| match c {
                FittedConstant::Parameter(name) => {
                    p.parameters.iter().position(|q| q == name).map(|j| p.n + j)
                }
                _ => None,
            })
            .collect();
        FittedModel {
            estimator: p.spec.estimator,
            delay,
            input_delay,
            constants: p
                .constants
                .iter()
                .cloned()
                .zip(report.mle.values.iter().copied())
                .collect(),
            leaving,
        }
    }
}

impl Fitted {
    /// The report (of a joint profile: at the best pair).
    pub fn report(&self) -> &Report {
        match self {
            Fitted::Profile { report, .. } => report,
            Fitted::Joint(joint) => &joint.report,
        }
    }

    /// The JSON object of `tdfilter fit --json` (Python's `FitResult.to_dict()`): the
    /// serialised [`FitJson`].
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        FitJson::of(self, evaluations, seconds).to_value()
    }
}
