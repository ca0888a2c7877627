//! `fit`: the call to the core's delay and constant identification (candidates, the
//! estimator, the profile or the joint profile, progress) and its `FitResult`.

use super::*;

impl Scenario {
    /// The work of `Scenario.fit`: the record, the candidates and the constants mapped to
    /// the core's fit ([`Problem`]), run, and its report as a `FitResult`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fitted<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        delay: Option<&Bound<'py, PyAny>>,
        fit: Option<&Bound<'py, PyAny>>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        input_delay: Option<&Bound<'py, PyAny>>,
        time_unit: Option<&Bound<'py, PyAny>>,
        progress: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        use tdfilter::studies::fit::{FitRequest, Fitted};
        let options = options_from_keywords(options)?;
        if let Some(p) = progress
            && !p.is_callable()
        {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "progress: expected a callable progress(done, total), got {}",
                p.get_type().name()?
            )));
        }
        let started = std::time::Instant::now();
        let record = self.record(py, t, y, u, time_unit)?;
        let fit = names(fit, "fit")?;
        let dt = record.dt();
        let constants: Vec<FittedConstant> = fit
            .unwrap_or_default()
            .iter()
            .map(|s| s.parse())
            .collect::<tdfilter::Result<_>>()
            .map_err(scenario_error)?;

        let candidates = |d: &Bound<'py, PyAny>, kind: DelayKind| -> PyResult<Vec<f64>> {
            let what = match kind {
                DelayKind::Input => "input_delay",
                _ => "delay",
            };
            let boolean = d.is_instance_of::<pyo3::types::PyBool>()
                || d.getattr("dtype")
                    .and_then(|t| t.getattr("kind"))
                    .is_ok_and(|k| k.extract::<String>().is_ok_and(|k| k == "b"));
            if boolean {
                return Err(ScenarioError::new_err(format!(
                    "{what}: expected candidate delays (numbers or a range such as \"1.0:1.8:0.02\"), got booleans"
                )));
            }
            match d.cast::<pyo3::types::PyString>() {
                Ok(text) => tdfilter::studies::fit::parse_delays(&text.to_cow()?, dt, kind),
                Err(_) => {
                    let a = float_array(py, d, what)?;
                    if a.ndim() > 1 {
                        return Err(ScenarioError::new_err(format!(
                            "{what}: expected a 1-D list of candidate delays, got shape {:?}",
                            a.shape()
                        )));
                    }
                    let values: Vec<f64> = a.readonly().as_array().iter().copied().collect();
                    match kind {
                        DelayKind::Input => {
                            tdfilter::studies::fit::dead_time_candidate_list(&values, dt)
                        }
                        _ => tdfilter::studies::fit::candidate_list(&values, dt),
                    }
                }
            }
            .map_err(|e| ScenarioError::new_err(named_candidates(what, &e.to_string())))
        };
        let request = FitRequest {
            constants,
            delays: delay.map(|d| candidates(d, DelayKind::State)).transpose()?,
            input_delays: input_delay
                .map(|d| candidates(d, DelayKind::Input))
                .transpose()?,
            estimator_named: estimator.is_some() || self.v.estimator_named,
            ..FitRequest::default()
        };
        let spec = self.spec(estimator, options, self.v.run.seed, record.steps())?;
        let cancel = Arc::new(AtomicBool::new(false));
        let fit = request
            .prepare(&self.v, record, spec)
            .map_err(scenario_error)?
            .cancel_on(cancel.clone());
        // the candidates done of the total, to `progress` about twice a second and at the end
        let progress: Option<Py<PyAny>> = progress.map(|p| p.clone().unbind());
        let tick = |py: Python<'_>| -> PyResult<()> {
            if let Some(p) = &progress {
                p.bind(py).call1((fit.candidates_done(), fit.total()))?;
            }
            Ok(())
        };
        let fitted = interruptible_with(py, &cancel, || fit.run(), tick)?.map_err(run_error)?;
        tick(py)?;
        let report = fitted.to_json(fit.problem().evaluations(), started.elapsed().as_secs_f64());
        fit_result(
            py,
            &report,
            fit.kind() == DelayKind::Input && matches!(fitted, Fitted::Profile { .. }),
        )
    }
}

/// A message about the candidates of `what` (`delay` or `input_delay`) naming that argument:
/// the core names a dead time's candidates "delay `TEXT`" or "input delay" (the command
/// line's words).
fn named_candidates(what: &str, message: &str) -> String {
    let m = crate::python_words(message);
    if what == "input_delay" {
        if let Some(rest) = m.strip_prefix("delay `") {
            return format!("input_delay `{rest}");
        }
        if let Some(rest) = m.strip_prefix("input delay") {
            return format!("input_delay{rest}");
        }
        if let Some(rest) = m.strip_prefix("delay: ") {
            return format!("input_delay: {rest}");
        }
    }
    if m.starts_with(what) {
        m
    } else {
        format!("{what}: {m}")
    }
}

/// `fit`'s report as a `tdfilter.results.FitResult` (statsmodels' shape; its `to_dict()` is
/// the JSON object of `tdfilter fit --json`), its warnings raised through `warnings.warn`.
/// The warnings are in Python's words ([`crate::python_words`]); of a profile of the input's
/// dead time alone (`input_delay` true), "widen the range of candidates" names
/// `input_delay=`, whatever the core calls the profiled delay.
fn fit_result<'py>(
    py: Python<'py>,
    report: &serde_json::Value,
    input_delay: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let mut report = report.clone();
    if let Some(serde_json::Value::Array(warnings)) = report.get_mut("warnings") {
        for w in warnings.iter_mut() {
            if let serde_json::Value::String(text) = w {
                *text = crate::python_words(text);
                if input_delay {
                    *text = text.replace(
                        "widen the range of candidates (delay=)",
                        "widen the range of candidates (input_delay=)",
                    );
                }
            }
        }
    }
    let d = py
        .import("json")?
        .call_method1("loads", (report.to_string(),))?;
    py.import("tdfilter.results")?
        .getattr("FitResult")?
        .call1((d,))
}
