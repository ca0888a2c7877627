//! `tdfilter.Scenario`: a validated scenario and its Python methods, each mapping its
//! arguments to the work in the file of that job (records.rs, filter.rs, fit.rs,
//! predictive.rs, summary.rs for `compare`, text.rs), and its pickling.

use super::*;
use crate::reused::Reused;

/// A scenario's pickled state: the TOML text, the delay and seed overrides.
pub(crate) type ScenarioState = (String, Option<f64>, Option<u64>);

/// A scenario: the system, the prior, the grid and the seed (the CLI's TOML format,
/// docs/model.md). Made by ``Scenario.load(path)``, ``Scenario.from_toml(text)`` or
/// ``Scenario.from_dict(tables)``; immutable (``with_delay``, ``with_seed`` give copies);
/// equal by value; picklable.
///
/// Examples
/// --------
/// >>> s = Scenario.load("examples/delayed-feedback.toml")
/// >>> run = s.simulate(seed=1)
/// >>> fit = s.fit(run["t"], run["y1"], delay="1.0:1.8:0.02")
/// >>> fit.delay.estimate  # doctest: +SKIP
/// 1.36
#[pyclass(frozen, module = "tdfilter")]
#[derive(Clone)]
pub(crate) struct Scenario {
    pub(crate) toml: Toml,
    pub(crate) v: Validated,
    /// The TOML text and the overrides since (delay, seed): what pickling carries.
    pub(crate) text: String,
    pub(crate) overrides: (Option<f64>, Option<u64>),
    /// The columns of `filter`'s run, built once.
    pub(crate) filtered: Columns,
    /// The estimator of the last `filter` call, restarted by the next that asks for the
    /// same one.
    pub(crate) reused: Reused,
}

impl Scenario {
    pub(crate) fn from_parsed(
        toml: Toml,
        text: String,
        overrides: (Option<f64>, Option<u64>),
    ) -> PyResult<Self> {
        let v = toml.validate().map_err(scenario_error)?;
        Ok(Self {
            filtered: Columns::new(TableLayout::filtered(v.model.state_names())),
            toml,
            v,
            text,
            overrides,
            reused: Reused::default(),
        })
    }

    pub(crate) fn with_seed_value(&self, s: u64) -> PyResult<Self> {
        let mut toml = self.toml.clone();
        toml.run.seed = s;
        Self::from_parsed(toml, self.text.clone(), (self.overrides.0, Some(s)))
    }

    /// The work of running `spec` over `steps` steps of this scenario's model (for
    /// [`sized`]) and whether it uses worker threads (the particle filter does).
    pub(crate) fn work(&self, spec: &EstimatorSpec, steps: usize) -> (f64, bool) {
        let m = &self.v.model;
        let per_step = spec.work_per_step(m.dim(), self.v.run.delay_steps, m.delayed_components());
        (
            per_step * steps as f64,
            spec.estimator.descriptor().uses_threads(),
        )
    }

    pub(crate) fn spec(
        &self,
        estimator: Option<&str>,
        options: EstimatorOptions,
        seed: u64,
        steps: usize,
    ) -> PyResult<EstimatorSpec> {
        let e = match estimator {
            Some(name) => name.parse::<Estimator>().map_err(scenario_error)?,
            None => self.v.estimator,
        };
        options.check_for(&[e]).map_err(scenario_error)?;
        Ok(EstimatorSpec::new(e, seed)
            .options(options)
            .horizon(steps)
            .max_memory(self.v.run.max_memory))
    }
}

#[pymethods]
impl Scenario {
    /// Parse and validate a scenario from TOML text (the scenario file format, model.md).
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     The TOML text of a scenario file.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Where the text is not TOML or not a valid scenario (the message names the key).
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.from_toml(open("examples/consistent-h1.toml").read())
    /// >>> s.names
    /// ['x1', 'x2', 'theta']
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Self::from_parsed(
            Toml::from_toml(text).map_err(scenario_error)?,
            text.to_owned(),
            (None, None),
        )
    }

    /// Build a scenario from a mapping with the tables and keys of the TOML format
    /// (``{"model": {"delay": 1.0, "a": [[0.0, 1.0], [0.0, 0.0]], ...}, "run": {...}}``);
    /// matrices and vectors may be NumPy arrays or anything with ``tolist()``.
    ///
    /// Parameters
    /// ----------
    /// scenario : Mapping
    ///     The tables ``model``, ``observation``, ``filter``, ``run`` and optionally
    ///     ``parameters`` and ``truth``, as in a scenario file.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Where the tables are incomplete or invalid (the message names the key).
    ///
    /// Examples
    /// --------
    /// >>> import numpy as np
    /// >>> s = Scenario.from_dict({
    /// ...     "model": {"delay": 1.0, "a0": [0.0], "a": [["theta"]], "a_delay": [[0.0]],
    /// ...               "b": [[0.5]], "parameters": ["theta"]},
    /// ...     "observation": {"a": [[1.0]], "noise_std": [0.1]},
    /// ...     "filter": {"m0": [0.0, 0.0], "p0": np.eye(2)},
    /// ...     "run": {"dt": 0.01, "horizon": 5.0, "seed": 1}})  # doctest: +SKIP
    #[staticmethod]
    fn from_dict(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::from_toml(&crate::text::toml_of_mapping(py, scenario)?)
    }

    /// Read, parse and validate a scenario file.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file, relative to the working directory.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// FileNotFoundError, PermissionError, OSError
    ///     Where the file cannot be read (the ``OSError`` subclass of the cause).
    /// ScenarioError
    ///     Where it is not a valid scenario (the message names the file and the key).
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/paper-fig1.toml")
    /// >>> s.delay, s.dt
    /// (5.0, 0.001)
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path).map_err(|e| os_error(&path, e))?;
        Self::from_toml(&text).map_err(|e| {
            Python::attach(|py| {
                ScenarioError::new_err(format!("{}: {}", path.display(), e.value(py)))
            })
        })
    }

    /// Read a record file as ``tdfilter filter`` reads it (the same reader: a header
    /// with ``t`` and ``y1 .. yM`` in any order, quoted fields, CRLF, missing values as an
    /// empty cell, ``NA`` or ``NaN``; the times on the grid of the first time and this
    /// scenario's ``dt``). For a model with a known input (model.md §12) the columns
    /// ``u1 .. uL`` too, and then every grid time needs a row with its inputs.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///
    /// Returns
    /// -------
    /// t : numpy.ndarray
    ///     Every grid time from the first row's to the last's.
    /// y : numpy.ndarray
    ///     Shape ``(len(t), M)``; NaN where a cell or a whole row is missing.
    /// u : numpy.ndarray
    ///     Only for a model with a known input (``(t, y, u)`` then, ``(t, y)`` without
    ///     one): shape ``(len(t), L)``, the columns ``u1 .. uL``. All go to ``filter``
    ///     and ``fit`` as they are: ``s.filter(t, y, u=u)``.
    ///
    /// Raises
    /// ------
    /// FileNotFoundError, PermissionError, OSError
    ///     Where the file cannot be read.
    /// ScenarioError
    ///     Where it is not a record of this scenario (naming the line and the column).
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/two-parameters.toml")
    /// >>> t, y = s.read_record("examples/records/two-sensors.csv")
    /// >>> y.shape
    /// (4001, 2)
    /// >>> import tempfile, os
    /// >>> plant = Scenario.load("examples/dead-time.toml")   # a model with an input u1
    /// >>> path = os.path.join(tempfile.mkdtemp(), "plant.csv")
    /// >>> open(path, "w").write("t,y1,u1\n0.0,0.1,1\n0.1,,1\n0.2,0.3,0\n")
    /// 35
    /// >>> t, y, u = plant.read_record(path)
    /// >>> u.ravel()
    /// array([1., 1., 0.])
    fn read_record<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
    ) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
        self.record_file(py, path)
    }

    /// State and parameter names, in the extended state's order (`x1.., <parameters>`).
    #[getter]
    fn names(&self) -> Vec<String> {
        self.v.model.state_names()
    }

    /// The dimension `N` of the extended state.
    #[getter]
    fn dim(&self) -> usize {
        self.v.model.dim()
    }

    /// The dimension `M` of an observation sample.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.v.model.obs_dim()
    }

    /// The grid step.
    #[getter]
    fn dt(&self) -> f64 {
        self.v.run.dt
    }

    /// The delay `h`.
    #[getter]
    fn delay(&self) -> f64 {
        self.v.model.delay
    }

    /// The simulation seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.v.run.seed
    }

    /// The number of steps `K` of a simulation.
    #[getter]
    fn steps(&self) -> usize {
        self.v.run.steps
    }

    /// A copy with another state delay.
    ///
    /// Parameters
    /// ----------
    /// h : float
    ///     The delay ``h`` in the model's time unit (a whole number of steps ``dt``).
    ///
    /// Returns
    /// -------
    /// Scenario
    ///     The copy, validated again.
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Where ``h`` is not a valid delay of this scenario (negative, off the grid).
    ///
    /// Examples
    /// --------
    /// >>> Scenario.load("examples/consistent-h1.toml").with_delay(2.0).delay
    /// 2.0
    fn with_delay(&self, h: f64) -> PyResult<Self> {
        let mut toml = self.toml.clone();
        toml.model.delay = h;
        Self::from_parsed(toml, self.text.clone(), (Some(h), self.overrides.1))
    }

    /// A copy with another simulation seed.
    ///
    /// Parameters
    /// ----------
    /// s : int
    ///     The seed, a whole number from 0 to 2**64 - 1.
    ///
    /// Returns
    /// -------
    /// Scenario
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     Where ``s`` is not such a number.
    ///
    /// Examples
    /// --------
    /// >>> Scenario.load("examples/consistent-h1.toml").with_seed(7).seed
    /// 7
    fn with_seed(&self, s: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.with_seed_value(whole(Some(s), "seed")?.unwrap_or_default())
    }

    /// Pickling (for Dask and multiprocessing): the TOML text and the overrides.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py, ScenarioState>> {
        let f = py
            .import("tdfilter._tdfilter")?
            .getattr("_scenario_from_state")?;
        Ok((f, (self.text.clone(), self.overrides.0, self.overrides.1)))
    }

    /// Monte Carlo over runs ``first_run .. first_run + runs`` (``tdfilter compare``):
    /// every estimator on the same simulated records; run ``r`` has the seed
    /// ``splitmix64(seed + r)``.
    ///
    /// Parameters
    /// ----------
    /// runs : int
    ///     How many runs (at least 1).
    /// estimators : list of str, optional
    ///     Names from ``tdfilter.estimators()``; default ``tdfilter compare``'s
    ///     (the paper's filter, the Gaussian closure, the EKF).
    /// first_run : int, optional
    ///     The first run's index (default 0): disjoint ranges of one study merge exactly.
    /// seed : int, optional
    ///     The base seed; default the scenario's.
    /// **options : int
    ///     Estimator options (``particles=``, ``stages=``; ``tdfilter.estimator_options()``).
    ///
    /// Returns
    /// -------
    /// Summary
    ///     The rows of ``tdfilter compare -o SUMMARY.csv``; ``Summary.merge`` combines
    ///     summaries of disjoint run ranges into exactly the summary of their union.
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     An unknown estimator or option, ``runs`` of 0. KeyboardInterrupt: Ctrl-C
    ///     (the work is cancelled).
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml")
    /// >>> a = s.compare(20, estimators=["gaussian-closure"])
    /// >>> b = s.compare(20, estimators=["gaussian-closure"], first_run=20)
    /// >>> Summary.merge([a, b]).runs
    /// [(0, 20), (20, 40)]
    #[pyo3(signature = (runs, estimators=None, first_run=None, seed=None, **options))]
    fn compare(
        &self,
        py: Python<'_>,
        runs: &Bound<'_, PyAny>,
        estimators: Option<&Bound<'_, PyAny>>,
        first_run: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Summary> {
        self.monte_carlo(py, runs, estimators, first_run, seed, options)
    }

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
        self.simulated_run(py, seed, estimator, options)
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
        self.filtered_run(py, t, y, estimator, seed, u, time_unit, options)
    }

    /// Identify the delay and the constants from a record (`tdfilter fit`, model.md §9).
    ///
    /// Parameters
    /// ----------
    /// t, y : array_like
    ///     The record: times on the scenario's grid and samples, shape `(R,)` or `(R, M)`;
    ///     NaN is a missing sample (model.md §10). As ``filter`` reads them (datetimes with
    ///     ``time_unit``; a pandas index that does not increase refused).
    /// delay : str or array_like, optional
    ///     Candidate state delays: a range `"lo:hi[:step]"` or explicit candidates, whole
    ///     steps of `dt`. One is held fixed; more are profiled. Default: the scenario's.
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
        self.fitted(
            py,
            t,
            y,
            delay,
            fit,
            estimator,
            u,
            input_delay,
            time_unit,
            progress,
            options,
        )
    }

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
    ///     Values of constants, by name (any name `fit` takes).
    /// delay : float, optional
    ///     The state delay; default the scenario's.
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
    ///     `e` (array, rows from the end of the burn-in, NaN where unobserved), `delay`,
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
        set: Option<&Bound<'py, PyDict>>,
        delay: Option<f64>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        lags: Option<usize>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.residual_checks(py, t, y, set, delay, estimator, u, lags, time_unit, options)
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
    ///     Values of constants, by name (any name ``fit`` takes; a fit's ``constants``).
    /// delay : float, optional
    ///     The state delay; default the scenario's (a fit's ``delay.estimate``).
    /// estimator : str, optional
    ///     The estimator; default the scenario's.
    /// u : array_like, optional
    ///     The known input over the record and the horizon (model.md §12).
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
        set: Option<&Bound<'py, PyDict>>,
        delay: Option<f64>,
        estimator: Option<&str>,
        u: Option<&Bound<'py, PyAny>>,
        time_unit: Option<&Bound<'py, PyAny>>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.forecast_table(
            py, t, y, horizon, set, delay, estimator, u, time_unit, options,
        )
    }

    /// What ``fit=`` can name in this scenario, each with what it is (``tdfilter fit
    /// SCENARIO --list``).
    ///
    /// Returns
    /// -------
    /// dict of str to str
    ///     Name to its role: a constant, a parameter of the extended state, a noise factor
    ///     entry, a noise multiplier (``model.b``, ``observation.b``) or an intensity.
    ///
    /// Examples
    /// --------
    /// >>> list(Scenario.load("examples/delayed-feedback.toml").fittable())
    /// ['theta', 'model.b', 'observation.b', 'theta.intensity']
    fn fittable<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (name, what) in
            tdfilter::studies::fit::fittable(&self.toml.system()).map_err(scenario_error)?
        {
            out.set_item(name, what)?;
        }
        Ok(out)
    }

    /// The scenario as TOML text.
    ///
    /// Returns
    /// -------
    /// str
    ///     The text it was made from when nothing was changed since (comments kept), else
    ///     its tables with the changes (``with_delay``, ``with_seed``) written in.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml").with_seed(9)
    /// >>> Scenario.from_toml(s.to_toml()) == s
    /// True
    fn to_toml(&self) -> PyResult<String> {
        self.toml_text()
    }

    /// Equal by value: the same tables (after `with_delay`, `with_seed`), whatever the
    /// text's layout and comments.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Scenario>()
            .is_ok_and(|o| o.get().toml == self.toml)
    }

    fn __repr__(&self) -> String {
        let m = &self.v.model;
        let names = m.state_names();
        let (states, parameters) = names.split_at(m.n.min(names.len()));
        format!(
            "Scenario(states={states:?}, parameters={parameters:?}, observations={}, inputs={}, delay={}, dt={}, steps={}, seed={})",
            m.obs_dim(),
            m.inputs(),
            m.delay,
            self.v.run.dt,
            self.v.run.steps,
            self.v.run.seed
        )
    }
}

#[pyfunction]
pub(crate) fn _scenario_from_state(
    text: &str,
    delay: Option<f64>,
    seed: Option<u64>,
) -> PyResult<Scenario> {
    let mut s = Scenario::from_toml(text)?;
    if let Some(h) = delay {
        s = s.with_delay(h)?;
    }
    if let Some(v) = seed {
        s = s.with_seed_value(v)?;
    }
    Ok(s)
}
