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
    /// The candidates of each delay profiled: the state delay `h`
    /// ([`DelayKind::State`]), the known input's dead time `τ` ([`DelayKind::Input`],
    /// model.md §12), a further state delay ([`DelayKind::Further`], model.md §3). None:
    /// the case's delays held; one: its profile; two: the joint profile over the pair
    /// (model.md §9, "Several delays").
    pub delays: Vec<(DelayKind, Vec<f64>)>,
    /// The checks of the one-step residuals at the best delay (model.md §11): a
    /// misspecification warning for a component whose Ljung–Box p-value is below 0.05.
    pub residuals: bool,
    /// The likelihood-ratio test against the model without the delayed term of this
    /// state delay (model.md §9, "Model choice"): [`DelayKind::State`] the first term,
    /// [`DelayKind::Further`] a `[[model.delayed]]` one.
    pub without_delay: Option<DelayKind>,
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
    second: Option<(DelayKind, Vec<f64>)>,
    residuals: bool,
    without_delay: Option<DelayKind>,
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
    /// The joint profile over two delays.
    Joint(JointProfile),
}

impl FitRequest {
    /// The fit of this request on `record` under `case`, with the estimator `spec` (taken
    /// as it is where [`FitRequest::estimator_named`], else [`fit_spec`]'s choice). Refuses
    /// a delay the model does not have or named twice, more than two profiled delays, a
    /// joint profile with the residuals or the test of the delayed term (not available
    /// for it yet) and a joint grid over [`MAX_CANDIDATES`].
    pub fn prepare(&self, case: &Validated, record: Record, spec: EstimatorSpec) -> Result<Fit> {
        let mut axes = self.delays.clone();
        for (i, (kind, _)) in axes.iter().enumerate() {
            check_has_delay(&case.system, *kind)?;
            if axes[..i].iter().any(|(k, _)| k == kind) {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!("{} is profiled twice", kind.noun()),
                });
            }
        }
        if axes.len() > 2 {
            return Err(Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "{} delays profiled: a joint profile takes two; hold the others at candidates of one value each",
                    axes.len()
                ),
            });
        }
        if let Some(term) = self.without_delay {
            check_has_delay(&case.system, term)?;
        }
        // the joint grid's rows are the second delay's: the state delay h first, then the
        // further ones, the dead time last
        axes.sort_by_key(|(k, _)| match k {
            DelayKind::State => 0,
            DelayKind::Further(i) => 1 + i,
            _ => usize::MAX,
        });
        let joint = axes.len() == 2;
        if joint && self.residuals {
            return Err(Error::Invalid {
                what: "fit".into(),
                message: "the residuals' checks (--residuals) are not available with a joint profile of two delays yet: profile one delay at a time for them".into(),
            });
        }
        if let (true, Some(term)) = (joint, self.without_delay)
            && !axes.iter().any(|(k, _)| *k == term)
        {
            return Err(Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "the test of the delayed term of {} with a joint profile of two other delays is not available yet: profile one of them",
                    term.noun()
                ),
            });
        }
        if let [(k1, first), (k2, second)] = axes.as_slice() {
            check_joint_grid((*k1, first.len()), (*k2, second.len()))?;
        }
        // the estimator's memory is checked at the longest state delay it will run with
        let longest = case
            .model
            .state_delays()
            .into_iter()
            .chain(
                axes.iter()
                    .filter(|(k, _)| k.is_state())
                    .flat_map(|(_, c)| c.iter().copied()),
            )
            .fold(0.0, f64::max);
        let spec = fit_spec(
            spec,
            self.estimator_named,
            &case.system,
            &self.constants,
            record.dt(),
            longest,
        )?;
        let mut problem = Problem::from_case(case, record, spec, self.constants.clone())?;
        let mut axes = axes.into_iter();
        let (delays, second) = match axes.next() {
            Some((kind, candidates)) => {
                problem = problem.profiling(kind)?;
                (candidates, axes.next())
            }
            None => (vec![case.model.delays.state], None),
        };
        Ok(Fit {
            problem,
            delays,
            second,
            residuals: self.residuals,
            without_delay: self.without_delay,
        })
    }
}

impl Fit {
    /// The test of the delayed term of `term`, one of a joint profile's two delays: the
    /// model without it profiled over the other's candidates (the null has one delay
    /// less, and the term's delay is not identified there: the χ² law is approximate).
    #[cfg(feature = "optimise")]
    fn joint_test(&self, joint: &JointProfile, term: DelayKind) -> Result<DelayTest> {
        let (first, second) = (self.kind(), joint.second);
        if term == first {
            // the null profiles the second delay alone
            let without = self
                .problem
                .without_delayed_term(term)?
                .at_delay(first, self.delays[0])?
                .profiling(second)?;
            let report = Report {
                profiled: second,
                delays: joint.second_delays.clone(),
                delay: joint.second_delay.clone(),
                ..joint.report.clone()
            };
            let mut test = report.test_delay(&without, term)?;
            // the removed term's delay is not identified under the null where it was profiled
            test.approximate = self.delays.len() > 1;
            return Ok(test);
        }
        let mut test = joint
            .report
            .test_delay(&self.problem.without_delayed_term(term)?, term)?;
        test.approximate = joint.second_delays.len() > 1;
        Ok(test)
    }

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
            .saturating_mul(self.second.as_ref().map_or(1, |s| s.1.len()))
    }

    /// The candidates finished so far (of [`Fit::total`]; from another thread while it runs).
    pub fn candidates_done(&self) -> usize {
        self.problem.candidates_done().min(self.total())
    }

    /// The candidates of the delay the profile is over ([`Fit::kind`]; the first of a
    /// joint profile's two).
    pub fn delays(&self) -> &[f64] {
        &self.delays
    }

    /// A joint profile's second delay and its candidates (its grid's rows).
    pub fn second(&self) -> Option<(DelayKind, &[f64])> {
        self.second.as_ref().map(|(k, c)| (*k, c.as_slice()))
    }

    /// Which delay the profile is over (the first of a joint profile's two).
    pub fn kind(&self) -> DelayKind {
        self.problem.profiled()
    }

    /// A joint profile's rows `block` (indices of the second delay's candidates,
    /// [`Fit::second`]) computed here, a worker's share of the grid: the first row of the
    /// block a warm-started profile, the others started from the row before
    /// ([`Problem::joint_rows`]). [`Fit::run_from_rows`] assembles the blocks. An error for
    /// a fit that is not a joint profile or a block outside the grid.
    pub fn run_rows(&self, block: std::ops::Range<usize>) -> Result<JointRows> {
        let (kind, candidates) = self.joint_grid()?;
        let second = candidates
            .get(block.clone())
            .filter(|b| !b.is_empty())
            .ok_or_else(|| Error::Invalid {
                what: "fit (a block of the joint profile's rows)".into(),
                message: format!(
                    "rows {}..{} of the {} candidates of {}",
                    block.start,
                    block.end,
                    candidates.len(),
                    kind.symbol()
                ),
            })?;
        let before = self.problem.evaluations();
        let rows = self.problem.joint_rows(&self.delays, kind, second)?;
        Ok(JointRows {
            first: block.start,
            second: second.to_vec(),
            delays: self.delays.clone(),
            rows,
            evaluations: self.problem.evaluations() - before,
        })
    }

    /// The joint profile assembled from the blocks of its rows ([`Fit::run_rows`], from
    /// workers), in any order, and the test asked for (run here): what [`Fit::run`] gives
    /// but for the cells at a block's first row, each started afresh rather than from the
    /// row before (the optimum to the optimisers' tolerance). An error unless the blocks
    /// are this fit's grid — its candidates bit for bit — covering every row once.
    pub fn run_from_rows(&self, mut blocks: Vec<JointRows>) -> Result<Fitted> {
        let (kind, candidates) = self.joint_grid()?;
        blocks.sort_by_key(|b| b.first);
        let mut rows = Vec::with_capacity(candidates.len());
        for b in blocks {
            let expected = candidates.get(rows.len()..rows.len() + b.second.len());
            let same = |a: &[f64], b: &[f64]| {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            };
            if b.first != rows.len()
                || !expected.is_some_and(|e| same(e, &b.second))
                || !same(&b.delays, &self.delays)
            {
                return Err(Error::Invalid {
                    what: "fit (the joint profile's blocks)".into(),
                    message: format!(
                        "a block of rows from {} ({} candidates of {}) that is not the next of this fit's grid (row {} of {}): blocks of another grid, or missing or repeated rows",
                        b.first,
                        b.second.len(),
                        kind.symbol(),
                        rows.len(),
                        candidates.len()
                    ),
                });
            }
            rows.extend(b.rows);
            // the workers' evaluations and cells count in this fit's totals
            let counters = &self.problem.counters;
            counters
                .evaluations
                .fetch_add(b.evaluations, Ordering::Relaxed);
            counters
                .candidates
                .fetch_add(b.second.len() * b.delays.len(), Ordering::Relaxed);
        }
        if rows.len() != candidates.len() {
            return Err(Error::Invalid {
                what: "fit (the joint profile's blocks)".into(),
                message: format!(
                    "{} rows of {}: a block is missing",
                    rows.len(),
                    candidates.len()
                ),
            });
        }
        let joint = self
            .problem
            .joint_from_rows(&self.delays, kind, candidates, rows)?;
        self.finish_joint(joint)
    }

    /// The second delay and its candidates, or an error for a fit over one delay.
    fn joint_grid(&self) -> Result<(DelayKind, &[f64])> {
        self.second().ok_or_else(|| Error::Invalid {
            what: "fit".into(),
            message: "blocks of rows are a joint profile's (two delays profiled)".into(),
        })
    }

    /// A joint profile with the test of a delayed term, if asked for.
    fn finish_joint(&self, mut joint: JointProfile) -> Result<Fitted> {
        if let Some(term) = self.without_delay {
            joint.without_delay = Some(self.joint_test(&joint, term)?);
        }
        Ok(Fitted::Joint(joint))
    }

    /// Run it: the profile (or the joint profile), its report, and the tests asked for.
    pub fn run(&self) -> Result<Fitted> {
        if let Some((kind, candidates)) = &self.second {
            let joint = self
                .problem
                .joint_profile(&self.delays, *kind, candidates)?;
            return self.finish_joint(joint);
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
        let without_delay = match self.without_delay {
            Some(term) => Some(report.test_delay(&self.problem.without_delayed_term(term)?, term)?),
            None => None,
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
    /// The further state delays the fit profiled, by `[[model.delayed]]` index.
    pub further_delays: Vec<(usize, f64)>,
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
        let mut found: Vec<(DelayKind, f64)> =
            profiled.map(|v| (self.kind(), v)).into_iter().collect();
        // a joint profile's second delay: its best candidate, or the one candidate it held
        if let Fitted::Joint(joint) = fitted
            && let Some(v) =
                best(&joint.second_delay).or_else(|| joint.second_delays.first().copied())
        {
            found.push((joint.second, v));
        }
        let of = |kind: DelayKind| found.iter().find(|f| f.0 == kind).map(|f| f.1);
        let (delay, input_delay) = (of(DelayKind::State), of(DelayKind::Input));
        let further_delays = found
            .iter()
            .filter_map(|&(k, v)| match k {
                DelayKind::Further(i) => Some((i, v)),
                _ => None,
            })
            .collect();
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
            further_delays,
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
