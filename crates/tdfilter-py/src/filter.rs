//! `simulate` and `filter`: one estimator over a simulated record or a given one, into a
//! [`Run`].

use super::*;

#[pymethods]
impl Scenario {
    /// Simulate the truth and a record and run one estimator on it (``tdfilter simulate``).
    ///
    /// Parameters
    /// ----------
    /// seed : int, optional
    ///     The simulation seed; default the scenario's.
    /// estimator : str, optional
    ///     A name from ``tdfilter.estimators()``; default the scenario's ``[filter] variant``.
    /// **options : int
    ///     Estimator options (``particles=``, ``stages=``).
    ///
    /// Returns
    /// -------
    /// Run
    ///     The columns ``t, x.., <parameters>, y.., [u..], m_.., var_.., loglik`` (the
    ///     state's true value, the samples, the estimator's means and variances).
    ///
    /// Raises
    /// ------
    /// DivergenceError
    ///     The estimator diverged: its ``run`` has the whole truth and the estimates up to
    ///     the divergence (NaN after). ScenarioError: an unknown estimator or option.
    ///
    /// Examples
    /// --------
    /// >>> run = Scenario.load("examples/consistent-h1.toml").simulate(seed=3)
    /// >>> run.columns[:3]
    /// ['t', 'x1', 'x2']
    #[pyo3(signature = (seed=None, estimator=None, **options))]
    fn simulate(
        &self,
        py: Python<'_>,
        seed: Option<&Bound<'_, PyAny>>,
        estimator: Option<&str>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Run> {
        let options = options_from_keywords(options)?;
        let seed = whole(seed, "seed")?.unwrap_or(self.v.run.seed);
        let steps = self.v.run.horizon_steps().map_err(scenario_error)?;
        let spec = self.spec(estimator, options, seed, steps)?;
        let columns = Columns::new(TableLayout::simulation_of(&self.v.model));
        let v = &self.v;
        self.run_table(py, &spec, steps, |cancel| {
            let mut source = v.simulation(seed)?;
            let mut estimators = [v.estimator(spec)?];
            let mut table = Table::new(&columns, cancel, steps + 1);
            table.fill(&mut source, &mut estimators, steps)?;
            Ok(table)
        })
    }

    /// Run one estimator on a record (``tdfilter filter``).
    ///
    /// Parameters
    /// ----------
    /// t : array_like
    ///     The times, length ``R``, increasing, on the grid ``t[0] + k dt`` (a grid time
    ///     without a row is a missing sample). Numbers are in the model's time unit (the
    ///     unit of ``dt``). Datetimes (``numpy.datetime64``, a pandas ``DatetimeIndex`` or
    ///     Series of datetimes, ``datetime.datetime``; time-zone aware ones compared on
    ///     UTC, aware and naive ones not mixed) and timedeltas need ``time_unit``.
    /// y : array_like
    ///     The samples, shape ``(R, M)``, or ``(R,)`` when ``M = 1`` (anything
    ///     ``numpy.asarray`` takes; NaN is missing, model.md §10). Rows are read in the
    ///     order they stand: a pandas Series or DataFrame (``t``, ``u`` too) whose index
    ///     does not increase (reversed, shuffled, repeated labels) is refused rather than
    ///     read against its index, and pandas arguments must share one index. A DataFrame
    ///     with the columns ``y1 .. yM`` is read by those names, as a record file is.
    /// estimator : str, optional
    ///     A name from ``tdfilter.estimators()``; default the scenario's.
    /// seed : int, optional
    ///     The particle filter's seed; default the scenario's.
    /// u : array_like, optional
    ///     The known input, shape ``(R, L)`` or ``(R,)``, for a model with one (model.md §12):
    ///     one finite row for every grid time (a DataFrame's ``u1 .. uL`` by name).
    /// time_unit : str or datetime.timedelta, optional
    ///     The model's time unit when ``t`` holds datetimes or timedeltas: ``"ns"``,
    ///     ``"us"``, ``"ms"``, ``"s"``, ``"min"``, ``"h"``, ``"D"``, ``"W"`` or a duration
    ///     (``datetime.timedelta(minutes=15)``). Datetimes become the time since the first
    ///     row in that unit (``t[0]`` is 0), timedeltas their length in it; ``dt`` and the
    ///     delays are then in that unit, and so is the run's ``t``. Refused with times that
    ///     are numbers; required with datetimes (pandas stores them as integer nanoseconds
    ///     or microseconds, which are no model's time).
    /// **options : int
    ///     Estimator options (``particles=``, ``stages=``).
    ///
    /// Returns
    /// -------
    /// Run
    ///     One row per grid time and a final row at ``t_last + dt`` (the state after the last
    ///     sample): ``t, m_.., var_.., loglik``. Repeated calls with the same estimator and
    ///     record length reuse the estimator (restarted or copied: bit for bit a new one).
    ///
    /// Raises
    /// ------
    /// DivergenceError
    ///     The estimator diverged (its ``run`` holds the rows up to it). ScenarioError: a
    ///     record off the grid, of the wrong shape, an unknown estimator.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml")
    /// >>> sim = s.simulate(seed=1)
    /// >>> run = s.filter(sim["t"], sim["y1"])
    /// >>> run["m_theta"][-1]  # doctest: +SKIP
    /// 0.93
    ///
    /// Times as datetimes, every 18 s, in hours (``dt = 0.005`` h):
    ///
    /// >>> stamps = np.datetime64("2024-03-01T12:00") + np.arange(len(sim["t"])) * np.timedelta64(18, "s")
    /// >>> s.filter(stamps, sim["y1"], time_unit="h")["t"][:3]
    /// array([0.   , 0.005, 0.01 ])
    #[pyo3(signature = (t, y, estimator=None, seed=None, u=None, time_unit=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn filter(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        estimator: Option<&str>,
        seed: Option<&Bound<'_, PyAny>>,
        u: Option<&Bound<'_, PyAny>>,
        time_unit: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Run> {
        let options = options_from_keywords(options)?;
        let seed = whole(seed, "seed")?.unwrap_or(self.v.run.seed);
        let record = self.record(py, t, y, u, time_unit)?;
        let steps = record.steps();
        let spec = self.spec(estimator, options, seed, steps)?;
        let v = &self.v;
        // the estimator of the last call that asked for the same one, restarted or copied
        // ([`crate::reused::Reused`]), and kept again for the next
        let reused = &self.reused;
        self.run_table(py, &spec, steps, |cancel| {
            let grid = tdfilter::Grid::new(record.t0(), record.dt())?;
            let estimator =
                reused.estimator(spec, grid, &v.prior, || v.estimator_on(spec, grid))?;
            let mut estimators = [estimator];
            let mut source = &record;
            let mut table = Table::new(&self.filtered, cancel, steps + 1);
            table.fill(&mut source, &mut estimators, steps)?;
            let [estimator] = estimators;
            reused.keep(spec, grid, estimator);
            Ok(table)
        })
    }
}

impl Scenario {
    /// The table `fill` makes of `steps` steps of `spec`'s estimator, made with the GIL
    /// released (on this thread or a worker by its work, [`sized`]; `fill`'s cancel flag
    /// set on a signal), as a [`Run`].
    fn run_table(
        &self,
        py: Python<'_>,
        spec: &EstimatorSpec,
        steps: usize,
        fill: impl for<'c> FnOnce(&'c AtomicBool) -> tdfilter::Result<Table<'c>> + Send,
    ) -> PyResult<Run> {
        let cancel = Arc::new(AtomicBool::new(false));
        let (operations, parallel) = self.work(spec, steps);
        sized(py, &cancel, operations, parallel, || fill(&cancel))?
            .map_err(run_error)?
            .finish(py)
    }
}
