//! `residuals` and `forecast`: the estimator over a record at given constants and delay
//! (the core's `studies::predictive`, model.md §11).

use super::*;

#[pymethods]
impl Scenario {
    /// The residual checks of a record (`tdfilter fit --residuals`, model.md §11): the
    /// normalised innovations `e_k` of the estimator over the record with the constants
    /// `set` (`{"a": -0.5}`; a fit's `params`) and the delay `delay` (default the
    /// scenario's), and per component their mean (0 for a right model), variance (1)
    /// and the Ljung–Box test.
    ///
    /// Parameters
    /// ----------
    /// t, y : array_like
    ///     The record (as `filter`).
    /// set : Mapping[str, float], optional
    ///     Values of constants, by name (any name `fit` takes); ``delay`` and
    ///     ``input_delay`` set the delays (so a fit's ``params`` sets every value it has).
    /// delay : float, optional
    ///     The state delay; default ``set``'s, else the scenario's.
    /// estimator : str, optional
    ///     The estimator; default the scenario's.
    /// u : array_like, optional
    ///     The known input (model.md §12).
    /// lags : int, optional
    ///     The Ljung–Box lags; default `min(10, n / 5)`.
    /// time_unit : str or datetime.timedelta, optional
    ///     The unit of datetime or timedelta times (as ``filter``).
    ///
    /// Returns
    /// -------
    /// dict
    ///     `e` (array, rows from the end of the burn-in, NaN where unobserved), `fitted`
    ///     (the one-step predictions of every component, the same rows), `delay`,
    ///     `lags`, `burn_in` and `components` (a list of dicts with `n`, `mean`,
    ///     `variance`, `ljung_box`, `p_value`).
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     A bad record or an unknown name in ``set``. EstimatorError: the estimator
    ///     diverged on the record.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml")
    /// >>> sim = s.simulate(seed=1)
    /// >>> r = s.residuals(sim["t"], sim["y1"])
    /// >>> sorted(r["components"][0])
    /// ['ljung_box', 'mean', 'n', 'p_value', 'variance']
    #[pyo3(signature = (t, y, set=None, delay=None, estimator=None, u=None, lags=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        set: Option<&Bound<'py, PyAny>>,
        delay: Option<f64>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        lags: Option<usize>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let record = self.record(py, t, y, u, time_unit)?;
        let (problem, values, at) = self.problem_at(record, 0, set, estimator, options)?;
        let delay = delay.or(at).unwrap_or(self.v.model.delays.state);
        let cancel = Arc::new(AtomicBool::new(false));
        let r = interruptible(py, &cancel, || problem.residuals(delay, &values, lags))?
            .map_err(run_error)?;
        let out = py
            .import("json")?
            .call_method1("loads", (r.to_json(delay).to_string(),))?;
        out.set_item("e", rows_array(r.e)?.into_pyarray(py))?;
        out.set_item("fitted", rows_array(r.fitted)?.into_pyarray(py))?;
        Ok(out)
    }

    /// Forecast past the end of a record (``tdfilter forecast``, model.md §11): the
    /// estimator run over the record and ``horizon`` time units further with every sample
    /// missing.
    ///
    /// Parameters
    /// ----------
    /// t, y : array_like
    ///     The record (as ``filter``).
    /// horizon : float
    ///     How far past the record, in the model's time unit: a whole number of steps
    ///     ``dt`` (another horizon is refused, not rounded).
    /// set : Mapping[str, float], optional
    ///     Values of constants, by name (any name ``fit`` takes); ``delay`` and
    ///     ``input_delay`` set the delays (so a fit's ``params`` sets every value it has;
    ///     ``FitResult.forecast`` runs on the fitted model itself).
    /// delay : float, optional
    ///     The state delay; default ``set``'s, else the scenario's.
    /// estimator : str, optional
    ///     The estimator; default the scenario's.
    /// u : array_like, optional
    ///     The known input (model.md §12): a row for each of the record's grid times, and
    ///     up to one for each step of the horizon (a planned input, e.g. a set-point
    ///     schedule); past the rows given the last is held, with a warning.
    /// time_unit : str or datetime.timedelta, optional
    ///     The unit of datetime or timedelta times (as ``filter``); ``horizon`` and the
    ///     forecast's ``t`` are in it.
    /// **options : int
    ///     Estimator options.
    ///
    /// Returns
    /// -------
    /// dict of numpy.ndarray
    ///     ``t`` (from ``t_R``, the time after the last sample), ``m_<z>`` and ``var_<z>``
    ///     for the state, ``m_y<i>`` and ``var_y<i>`` for the samples (``var_y`` includes
    ///     the observation noise of one sample).
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     A bad record, a horizon that is not a whole number of steps, a bad name.
    ///     EstimatorError: the estimator diverged.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml")
    /// >>> sim = s.simulate(seed=1)
    /// >>> f = s.forecast(sim["t"], sim["y1"], horizon=1.0)
    /// >>> sorted(f)[:3]
    /// ['m_theta', 'm_x1', 'm_x2']
    #[pyo3(signature = (t, y, horizon, set=None, delay=None, estimator=None, u=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn forecast<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        horizon: f64,
        set: Option<&Bound<'py, PyAny>>,
        delay: Option<f64>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dt = self.v.run.dt;
        let ahead =
            tdfilter::studies::predictive::horizon_steps(horizon, dt).map_err(scenario_error)?;
        let record = self.record_ahead(py, t, y, u, time_unit, ahead)?;
        let (rows, needed) = (record.input_rows(), record.steps().saturating_add(ahead));
        if record.inputs() > 0 && rows < needed {
            let given = rows - record.steps();
            let warning = py.import("tdfilter.results")?.getattr("TdfilterWarning")?;
            py.import("warnings")?.call_method1(
                "warn",
                (
                    format!(
                        "u covers {given} of the {ahead} steps past the record: the input is held at its last row beyond (pass u over the record and the horizon, {needed} rows, for a planned input)"
                    ),
                    warning,
                    2,
                ),
            )?;
        }
        let (problem, values, at) = self.problem_at(record, ahead, set, estimator, options)?;
        let delay = delay.or(at).unwrap_or(self.v.model.delays.state);
        let cancel = Arc::new(AtomicBool::new(false));
        let problem = problem.cancel_on(cancel.clone());
        let columns = tdfilter::studies::predictive::forecast_columns(
            &problem.state_names().map_err(scenario_error)?,
            self.v.model.obs_dim(),
        );
        // the table's columns, sized against the memory limit before they are allocated
        let needed = (ahead as u128 + 1).saturating_mul(8 * columns.len() as u128);
        if needed > u128::from(self.v.run.max_memory) {
            return Err(run_error(tdfilter::Error::MemoryLimit {
                what: format!("a forecast of {ahead} steps"),
                needed,
                limit: self.v.run.max_memory,
            }));
        }
        let mut table: Vec<Vec<f64>> = vec![Vec::with_capacity(ahead + 1); columns.len()];
        interruptible(py, &cancel, || {
            let mut row = Vec::with_capacity(columns.len());
            problem.forecast_each(delay, &values, ahead, |p| {
                row.clear();
                p.row_into(&mut row);
                for (column, v) in table.iter_mut().zip(&row) {
                    column.push(*v);
                }
                Ok(())
            })
        })?
        .map_err(run_error)?;
        let out = PyDict::new(py);
        for (name, values) in columns.into_iter().zip(table) {
            out.set_item(name, values.into_pyarray(py))?;
        }
        Ok(out)
    }
}

impl Scenario {
    /// The problem of `record` (and `ahead` steps past it) with the constants `set` gives
    /// values, for `forecast` and `residuals`: the problem, those values, and the state
    /// delay `set` gives (its `delay`; its `input_delay` is the problem's dead time).
    fn problem_at(
        &self,
        record: Record,
        ahead: usize,
        set: Option<&Bound<'_, PyAny>>,
        estimator: Option<&str>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(Problem, Vec<f64>, Option<f64>)> {
        let options = options_from_keywords(options)?;
        let set = constants_of(set)?;
        let spec = self.spec(
            estimator,
            options,
            self.v.run.seed,
            record.steps().saturating_add(ahead),
        )?;
        let mut problem =
            Problem::from_case(&self.v, record, spec, set.constants).map_err(scenario_error)?;
        if let Some(tau) = set.input_delay {
            problem = problem
                .at_delay(tdfilter::studies::fit::DelayKind::Input, tau)
                .map_err(scenario_error)?;
        }
        for &(i, h) in &set.further {
            problem = problem
                .at_delay(tdfilter::studies::fit::DelayKind::Further(i), h)
                .map_err(scenario_error)?;
        }
        Ok((problem, set.values, set.delay))
    }
}

/// What `set=` gives: the constants with their values, and the delays.
struct Set {
    constants: Vec<FittedConstant>,
    values: Vec<f64>,
    delay: Option<f64>,
    input_delay: Option<f64>,
    /// The further state delays (`delay2`, .. of a fit's params, model.md §3).
    further: Vec<(usize, f64)>,
}

/// `set=`: a mapping of names to values (`{"a": 0.2}`, a fit's `params`): the constants'
/// names parsed, and `delay` / `input_delay` as the delays. NaN is refused by name.
fn constants_of(set: Option<&Bound<'_, PyAny>>) -> PyResult<Set> {
    let mut out = Set {
        constants: Vec::new(),
        values: Vec::new(),
        delay: None,
        input_delay: None,
        further: Vec::new(),
    };
    let Some(set) = set else {
        return Ok(out);
    };
    let items = set.call_method0("items").map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "set: expected a mapping of names to values (a dict, a fit's params), got {}",
            set.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    for item in items.try_iter()? {
        let (k, v): (String, f64) = item?.extract()?;
        if !v.is_finite() {
            return Err(ScenarioError::new_err(format!(
                "set: {k} = {v} is not a finite value"
            )));
        }
        match k.as_str() {
            "delay" => out.delay = Some(v),
            "input_delay" => out.input_delay = Some(v),
            // a fit's `delay2`, `delay3`, ..: its further state delays
            name if name.starts_with("delay")
                && let Some(tdfilter::studies::fit::DelayKind::Further(i)) =
                    tdfilter::studies::fit::DelayKind::parse_name(name) =>
            {
                out.further.push((i, v));
            }
            _ => {
                out.constants.push(k.parse().map_err(scenario_error)?);
                out.values.push(v);
            }
        }
    }
    Ok(out)
}

/// Rows of equal length as a `(rows, columns)` array.
fn rows_array(rows: Vec<Vec<f64>>) -> PyResult<Array2<f64>> {
    let shape = (rows.len(), rows.first().map_or(0, Vec::len));
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    Array2::from_shape_vec(shape, flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}
