//! `fit`: the call to the core's delay and constant identification (candidates, the
//! estimator, the profile or the joint profile, progress) and its `FitResult`.

use super::*;

#[pymethods]
impl Scenario {
    /// Identify the delay and the constants from a record (`tdfilter fit`, model.md §9).
    ///
    /// Parameters
    /// ----------
    /// t, y : array_like
    ///     The record: times on the scenario's grid and samples, shape `(R,)` or `(R, M)`;
    ///     NaN is a missing sample (model.md §10). As ``filter`` reads them (datetimes with
    ///     ``time_unit``; a pandas index that does not increase refused).
    /// delay : str, array_like or dict, optional
    ///     Candidate state delays: a range `"lo:hi[:step]"` or explicit candidates, whole
    ///     steps of `dt`. One is held fixed; more are profiled. Default: the scenario's.
    ///     A dict names the delays (`{"h": "1:3", "h2": "4:24"}`: `h` the scenario's
    ///     `delay`, `h2`, `h3`, .. its `[[model.delayed]]` terms, `tau` the input's dead
    ///     time): two profiled are profiled jointly, each with its interval and the pair's
    ///     95 % region in ``to_dict()["joint"]`` (model.md §9, "Several delays").
    /// fit : list of str, optional
    ///     Names fitted as constants by maximum likelihood (default none: only the delay).
    ///     ``s.fittable()`` lists this scenario's, each with what it is (as
    ///     ``tdfilter fit SCENARIO --list``). They are of four kinds:
    ///
    ///     * a name standing in a coefficient (``"a"``, ``"g"``, ``"theta"``): a constant of
    ///       the state equation, of the observation, or a parameter the filter would
    ///       otherwise estimate online in the extended state;
    ///     * a name in ``model.b`` or ``observation.b``/``noise_std``: a noise *factor*
    ///       entry (the matrix multiplying the Wiener increment, not a variance), fitted on
    ///       the log scale;
    ///     * ``"model.b"`` / ``"observation.b"`` where those matrices hold numbers: a common
    ///       *multiplier* ``s`` of the whole matrix (``b -> s b``), not the noise itself — a
    ///       fitted 1.01 means the given noise was right, not that the noise is 1.01;
    ///     * ``"<parameter>.intensity"``: the intensity ``q`` of a parameter's random walk
    ///       ``dθ = sqrt(q) dW`` in the filter.
    ///
    ///     For ``examples/delayed-feedback.toml``: ``theta``, ``model.b``,
    ///     ``observation.b``, ``theta.intensity``.
    /// estimator : str, optional
    ///     The likelihood's estimator (`tdfilter.estimators()`). Default: the scenario's
    ///     `[filter] variant` where it names one, else the ``ekf`` where its likelihood is
    ///     exact (the model linear in the state once ``fit`` is fitted), else the
    ///     scenario's default; ``FitResult.estimator`` says which ran, and an
    ///     ``ApproximationWarning`` where its likelihood is approximate.
    /// u : array_like, optional
    ///     The known input, shape `(R,)` or `(R, L)`, for a model with one (model.md §12).
    /// input_delay : str or array_like, optional
    ///     Candidate dead times of the input (any `τ >= 0`, finer than `dt` allowed); with
    ///     `delay=` too, the joint profile over both.
    /// time_unit : str or datetime.timedelta, optional
    ///     The unit of datetime or timedelta times (as ``filter``); the delays are in it.
    /// progress : callable, optional
    ///     ``progress(done, total)``, called about twice a second while the fit runs and
    ///     once at its end with the candidates (delays, or pairs of a joint profile) done
    ///     of all; e.g. a ``tqdm`` bar's ``lambda done, total: bar.update(done - bar.n)``.
    ///     An exception it raises stops the fit.
    /// **options : int
    ///     Estimator options (`particles=`, `stages=`; `tdfilter.estimator_options()`).
    ///
    /// Returns
    /// -------
    /// FitResult
    ///     `params`, `bse`, `conf_int()`, `llf`, `nobs`, `aic`, `bic`, `delay`,
    ///     `input_delay`, `warnings`, `summary()`; `to_dict()` is `tdfilter fit --json`'s
    ///     object.
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     A bad record, grid or name. EstimatorError: the estimator fails at every
    ///     candidate.
    ///
    /// Warns
    /// -----
    /// TdfilterWarning
    ///     What the record does not identify (`IdentificationWarning`), an open interval or
    ///     an optimum on an edge (`BoundaryWarning`), a grid too coarse or with holes
    ///     (`GridWarning`), an approximate likelihood (`ApproximationWarning`); how the fit
    ///     went, not a doubt about its estimates, is a `FitNotice`.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/delayed-feedback.toml")
    /// >>> sim = s.simulate(seed=1)
    /// >>> fit = s.fit(sim["t"], sim["y1"], delay="1.0:1.8:0.02", fit=["theta"])
    /// >>> list(fit.params.index)
    /// ['theta', 'delay']
    /// >>> print(fit.summary())  # doctest: +SKIP
    #[pyo3(signature = (t, y, delay=None, fit=None, estimator=None, u=None, input_delay=None, time_unit=None, progress=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn fit<'py>(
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
        if let Some(p) = progress
            && !p.is_callable()
        {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "progress: expected a callable progress(done, total), got {}",
                p.get_type().name()?
            )));
        }
        let started = std::time::Instant::now();
        let args = FitArgs {
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            options,
        };
        let (fit, cancel) = self.prepare_fit(py, &args)?;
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
        self.fit_result_of(py, &fit, &fitted, started, &args)
    }

    /// A block of a joint profile's rows, `rows = (start, stop)` of the second delay's
    /// candidates, as its text (what ``tdfilter.dask.profile_grid`` runs on a worker;
    /// the other arguments are ``fit``'s).
    #[pyo3(signature = (t, y, rows, delay=None, fit=None, estimator=None, u=None, input_delay=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn _joint_rows<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        rows: (usize, usize),
        delay: Option<&Bound<'py, PyAny>>,
        fit: Option<&Bound<'py, PyAny>>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        input_delay: Option<&Bound<'py, PyAny>>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<String> {
        let args = FitArgs {
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            options,
        };
        let (fit, cancel) = self.prepare_fit(py, &args)?;
        let block = interruptible_with(py, &cancel, || fit.run_rows(rows.0..rows.1), |_| Ok(()))?
            .map_err(run_error)?;
        Ok(block.to_text())
    }

    /// The number of rows of the joint profile the arguments ask for (the second delay's
    /// candidates), the fit prepared as ``fit`` prepares it (refusing what it refuses).
    #[pyo3(signature = (t, y, delay=None, fit=None, estimator=None, u=None, input_delay=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn _joint_row_count<'py>(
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
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<usize> {
        let args = FitArgs {
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            options,
        };
        let (fit, _) = self.prepare_fit(py, &args)?;
        fit.second().map(|(_, c)| c.len()).ok_or_else(|| {
            ScenarioError::new_err(
                "a grid of rows is a joint profile's: give two delays (delay={\"h\": .., \"h2\": ..}, or delay= with input_delay=)",
            )
        })
    }

    /// The joint profile assembled from the texts of its blocks of rows (``_joint_rows``),
    /// and its ``FitResult``: what ``tdfilter.dask.profile_grid`` runs on the client.
    #[pyo3(signature = (t, y, blocks, delay=None, fit=None, estimator=None, u=None, input_delay=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn _fit_from_rows<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        blocks: Vec<String>,
        delay: Option<&Bound<'py, PyAny>>,
        fit: Option<&Bound<'py, PyAny>>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        input_delay: Option<&Bound<'py, PyAny>>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let started = std::time::Instant::now();
        let args = FitArgs {
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            options,
        };
        let (fit, cancel) = self.prepare_fit(py, &args)?;
        let blocks = blocks
            .iter()
            .map(|b| tdfilter::studies::fit::JointRows::from_text(b))
            .collect::<tdfilter::Result<Vec<_>>>()
            .map_err(scenario_error)?;
        let fitted = interruptible_with(py, &cancel, || fit.run_from_rows(blocks), |_| Ok(()))?
            .map_err(run_error)?;
        self.fit_result_of(py, &fit, &fitted, started, &args)
    }
}

/// `fit`'s arguments but `progress`, as the methods that prepare a fit take them.
struct FitArgs<'a, 'py> {
    t: &'a Bound<'py, PyAny>,
    y: &'a Bound<'py, PyAny>,
    delay: Option<&'a Bound<'py, PyAny>>,
    fit: Option<&'a Bound<'py, PyAny>>,
    estimator: Option<&'a str>,
    u: Option<&'a Bound<'py, PyAny>>,
    input_delay: Option<&'a Bound<'py, PyAny>>,
    time_unit: Option<&'a Bound<'py, PyAny>>,
    options: Option<&'a Bound<'py, PyDict>>,
}

impl Scenario {
    /// The fit `args` ask for, prepared on their record (the candidates, the constants,
    /// the estimator), with its cancel flag.
    fn prepare_fit<'py>(
        &self,
        py: Python<'py>,
        args: &FitArgs<'_, 'py>,
    ) -> PyResult<(tdfilter::studies::fit::Fit, Arc<AtomicBool>)> {
        use tdfilter::studies::fit::FitRequest;
        let FitArgs {
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            options,
        } = *args;
        let options = options_from_keywords(options)?;
        let record = self.record(py, t, y, u, time_unit)?;
        let fit = names(fit, "fit")?;
        let dt = self.v.delay_step(record.dt());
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
        // `delay=`: the state delay's candidates, or a mapping of delays' names to theirs
        // (`{"h": "1:1.4:0.05", "h2": "3:5:0.1"}`, model.md §3 "Several delays")
        let mut delays = Vec::new();
        match delay.map(|d| d.cast::<PyDict>()) {
            Some(Ok(map)) => {
                for (name, value) in map.iter() {
                    let name: String = name.extract().map_err(|_| {
                        pyo3::exceptions::PyTypeError::new_err(
                            "delay: a mapping's keys are the delays' names (\"h\", \"h2\", ..)",
                        )
                    })?;
                    let kind = DelayKind::parse_name(&name).ok_or_else(|| {
                        ScenarioError::new_err(format!(
                            "delay: `{name}` names no delay (h, h2, h3, .. for the [[model.delayed]] terms, tau for the input's dead time)"
                        ))
                    })?;
                    delays.push((kind, candidates(&value, kind)?));
                }
            }
            Some(Err(_)) => {
                if let Some(d) = delay {
                    delays.push((DelayKind::State, candidates(d, DelayKind::State)?));
                }
            }
            None => {}
        }
        if let Some(d) = input_delay {
            delays.push((DelayKind::Input, candidates(d, DelayKind::Input)?));
        }
        let request = FitRequest {
            constants,
            delays,
            estimator_named: estimator.is_some() || self.v.estimator_named,
            ..FitRequest::default()
        };
        let spec = self.spec(estimator, options, self.v.run.seed, record.steps())?;
        let cancel = Arc::new(AtomicBool::new(false));
        let fit = request
            .prepare(&self.v, record, spec)
            .map_err(scenario_error)?
            .cancel_on(cancel.clone());
        Ok((fit, cancel))
    }

    /// The `FitResult` of `fitted` (what `fit` found), its fitted model carried.
    fn fit_result_of<'py>(
        &self,
        py: Python<'py>,
        fit: &tdfilter::studies::fit::Fit,
        fitted: &tdfilter::studies::fit::Fitted,
        started: std::time::Instant,
        args: &FitArgs<'_, 'py>,
    ) -> PyResult<Bound<'py, PyAny>> {
        use tdfilter::studies::fit::Fitted;
        let (t, y, u, time_unit) = (args.t, args.y, args.u, args.time_unit);
        let report = fitted.to_json(fit.problem().evaluations(), started.elapsed().as_secs_f64());
        let mut model = fit.model(fitted);
        // the delay the fit held (the scenario's, or one `with_delay` set) is written too
        model.delay.get_or_insert(self.v.model.delays.state);
        let text = tdfilter::io::fitted::fitted_scenario(&self.text, &model, &report)
            .map_err(scenario_error)?;
        let fitted_model = Scenario::from_toml(&text)?;
        let result = fit_result(
            py,
            &report,
            fit.kind() == DelayKind::Input && matches!(fitted, Fitted::Profile { .. }),
        )?;
        result.call_method1("_carry", (Py::new(py, fitted_model)?, (t, y, u, time_unit)))?;
        Ok(result)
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
