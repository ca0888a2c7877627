//! `tdfilter.Scenario`: a validated scenario and the calls on it (simulate, filter, fit,
//! compare).

use super::*;

/// A record as NumPy arrays: the grid times and the samples, `(R,)` and `(R, M)`.
type RecordArrays<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// An I/O error on `path` as the `OSError` subclass of its cause.
fn os_error(path: &std::path::Path, e: std::io::Error) -> PyErr {
    let message = format!("{}: {e}", path.display());
    match e.kind() {
        std::io::ErrorKind::NotFound => pyo3::exceptions::PyFileNotFoundError::new_err(message),
        std::io::ErrorKind::PermissionDenied => {
            pyo3::exceptions::PyPermissionError::new_err(message)
        }
        _ => pyo3::exceptions::PyOSError::new_err(message),
    }
}

/// A scenario's pickled state: the TOML text, the delay and seed overrides.
pub(crate) type ScenarioState = (String, Option<f64>, Option<u64>);

/// A scenario: the system, the prior, the grid and the seed (the CLI's TOML format).
#[pyclass(frozen, module = "tdfilter")]
#[derive(Clone)]
pub(crate) struct Scenario {
    pub(crate) toml: Toml,
    pub(crate) v: Validated,
    /// The TOML text and the overrides since (delay, seed): what pickling carries.
    pub(crate) text: String,
    pub(crate) overrides: (Option<f64>, Option<u64>),
    /// The columns of `filter`'s run, built once.
    filtered: Columns,
    /// The estimator of the last `filter` call, restarted by the next that asks for the
    /// same one.
    reused: Reused,
}

/// The estimator a call built, kept for the next call with the same spec and grid: a
/// Theorem 1 filter is restarted instead of rebuilt
/// ([`tdfilter::estimators::RuntimeFilter::restart`]: the same estimator bit for bit,
/// without building the model's coefficients and storage again), which was most of a
/// short call's cost. One is kept; a call on another thread that finds it taken builds
/// its own. A copy of the scenario starts with none.
#[derive(Default)]
struct Reused(std::sync::Mutex<Option<Kept>>);

/// An estimator and the spec and grid it was built for.
type Kept = (
    EstimatorSpec,
    tdfilter::Grid,
    Box<dyn tdfilter::estimators::RuntimeFilter>,
);

impl Clone for Reused {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl Reused {
    /// The kept estimator restarted from `prior`, if it was built for `spec` on `grid`
    /// and can restart.
    fn take(
        &self,
        spec: &EstimatorSpec,
        grid: tdfilter::Grid,
        prior: &tdfilter::model::Prior<tdfilter::Dyn>,
    ) -> Option<Box<dyn tdfilter::estimators::RuntimeFilter>> {
        let mut slot = self.0.try_lock().ok()?;
        match slot.take() {
            Some((s, g, mut estimator)) if s == *spec && g == grid => {
                estimator.restart(prior).ok()?;
                Some(estimator)
            }
            _ => None,
        }
    }

    /// Keep `estimator`, built for `spec` on `grid`, for the next call.
    fn keep(
        &self,
        spec: EstimatorSpec,
        grid: tdfilter::Grid,
        estimator: Box<dyn tdfilter::estimators::RuntimeFilter>,
    ) {
        if let Ok(mut slot) = self.0.try_lock() {
            *slot = Some((spec, grid, estimator));
        }
    }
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
        (per_step * steps as f64, spec.estimator == Estimator::Pf)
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
    /// Parse and validate a scenario from TOML text.
    ///
    /// >>> s = Scenario.from_toml(open("examples/consistent-h1.toml").read())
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
    #[staticmethod]
    fn from_dict(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let to_list = py.eval(c"lambda o: o.tolist()", None, None)?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("default", to_list)?;
        let json: String = py
            .import("json")?
            .call_method("dumps", (scenario,), Some(&kwargs))
            .map_err(|e| {
                ScenarioError::new_err(format!(
                    "the scenario is not a mapping of numbers, lists and names: {}",
                    e.value(py)
                ))
            })?
            .extract()?;
        let text = tdfilter::io::scenario::json_to_toml(&json).map_err(scenario_error)?;
        Self::from_toml(&text)
    }

    /// Read, parse and validate a scenario file (a path relative to the working
    /// directory). A file that cannot be read raises the ``OSError`` subclass of its cause
    /// (``FileNotFoundError``, ``PermissionError``, …); an invalid one ``ScenarioError``.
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
    /// scenario's ``dt``).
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
    ///     Shape ``(len(t), M)``; NaN where a cell or a whole row is missing. Both go to
    ///     ``filter`` and ``fit`` as they are.
    ///
    /// Raises
    /// ------
    /// FileNotFoundError, PermissionError, OSError
    ///     Where the file cannot be read.
    /// ScenarioError
    ///     Where it is not a record of this scenario (naming the line and the column).
    fn read_record<'py>(
        &self,
        py: Python<'py>,
        path: std::path::PathBuf,
    ) -> PyResult<RecordArrays<'py>> {
        let file = std::fs::File::open(&path).map_err(|e| os_error(&path, e))?;
        let m = self.v.model.obs_dim();
        let record = tdfilter::io::csv::read_record(
            std::io::BufReader::new(file),
            &path.display().to_string(),
            m,
            self.v.run.dt,
        )
        .map_err(scenario_error)?;
        let grid = record.grid();
        let t: Vec<f64> = (0..record.steps()).map(|k| grid.time(k)).collect();
        let y: Vec<f64> = record.samples().flatten().copied().collect();
        let y = Array2::from_shape_vec((t.len(), m), y)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((t.into_pyarray(py), y.into_pyarray(py)))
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

    /// A copy with the delay `h` (validated again).
    fn with_delay(&self, h: f64) -> PyResult<Self> {
        let mut toml = self.toml.clone();
        toml.model.delay = h;
        Self::from_parsed(toml, self.text.clone(), (Some(h), self.overrides.1))
    }

    /// A copy with the simulation seed `s` (a whole number from 0 to 2**64 - 1).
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

    /// Monte Carlo over runs `first_run .. first_run + runs` (run `r` has the seed
    /// `splitmix64(seed + r)`, as `tdfilter compare`): every estimator on the same records.
    /// The `Summary` has the rows of `tdfilter compare -o SUMMARY.csv`; summaries of
    /// disjoint run ranges merge exactly (`Summary.merge`).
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
        let options = options_from_keywords(options)?;
        let runs = whole(Some(runs), "runs")?.unwrap_or_default();
        let first_run = whole(first_run, "first_run")?.unwrap_or_default();
        let seed = whole(seed, "seed")?;
        let estimators = names(estimators, "estimators")?;
        let config = StudyConfig {
            estimators: match estimators {
                Some(names) => names
                    .iter()
                    .map(|n| n.parse::<Estimator>())
                    .collect::<tdfilter::Result<_>>()
                    .map_err(scenario_error)?,
                None => tdfilter::studies::compare::DEFAULT_ESTIMATORS.to_vec(),
            },
            options,
            seed: seed.unwrap_or(self.v.run.seed),
        };
        let end = first_run
            .checked_add(runs)
            .filter(|_| runs > 0)
            .ok_or_else(|| {
                ScenarioError::new_err("runs: need at least one run, and first_run + runs must fit")
            })?;
        let study = config.study(&self.v)?;
        let cancel = Arc::new(AtomicBool::new(false));
        let partial = interruptible(py, &cancel, || {
            study.run(first_run..end, &|| {}, Some(&cancel))
        })?
        .map_err(run_error)?;
        Ok(Summary {
            scenario: self.clone(),
            config,
            ranges: vec![(first_run, end)],
            partial,
        })
    }

    /// Simulate the truth and a record and run one estimator on it: the columns of
    /// `tdfilter simulate` (`t, x.., <parameters>, y.., m_.., var_.., loglik`). An
    /// estimator that diverges raises `DivergenceError`, whose `run` has the whole truth
    /// and the estimates up to the divergence (NaN after).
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
        let steps = self.v.run.steps;
        let spec = self.spec(estimator, options, seed, steps)?;
        let columns = Columns::new(TableLayout::simulation_of(&self.v.model));
        let cancel = Arc::new(AtomicBool::new(false));
        let v = &self.v;
        let (operations, parallel) = self.work(&spec, steps);
        let table = sized(
            py,
            &cancel,
            operations,
            parallel,
            || -> tdfilter::Result<Table> {
                let mut source = v.simulation(seed)?;
                let mut estimators = [v.estimator(spec)?];
                let mut table = Table::new(&columns, &cancel, steps + 1);
                table.fill(&mut source, &mut estimators, steps)?;
                Ok(table)
            },
        )?
        .map_err(run_error)?;
        table.finish(py)
    }

    /// Run one estimator on a record: `t` (length `R`) on the grid `t[0] + k dt` and `y`
    /// of shape `(R, M)`, or `(R,)` when `M = 1` (anything `numpy.asarray` takes; NaN =
    /// missing; a grid time without a row is missing). The columns of `tdfilter filter`:
    /// one row per grid time and a final row at `t_last + dt` after the last sample,
    /// `t, m_.., var_.., loglik`. Divergence raises `DivergenceError` (its `run` holds the
    /// rows up to it).
    #[pyo3(signature = (t, y, estimator=None, seed=None, u=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn filter(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        estimator: Option<&str>,
        seed: Option<&Bound<'_, PyAny>>,
        u: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Run> {
        let options = options_from_keywords(options)?;
        let seed = whole(seed, "seed")?.unwrap_or(self.v.run.seed);
        let record = self.record(py, t, y, u)?;
        let steps = record.steps();
        let spec = self.spec(estimator, options, seed, steps)?;
        let cancel = Arc::new(AtomicBool::new(false));
        let v = &self.v;
        let reused = &self.reused;
        let (operations, parallel) = self.work(&spec, steps);
        let table = sized(
            py,
            &cancel,
            operations,
            parallel,
            || -> tdfilter::Result<Table> {
                let grid = tdfilter::Grid::new(record.t0(), record.dt())?;
                let estimator = match reused.take(&spec, grid, &v.prior) {
                    Some(e) => e,
                    None => v.estimator_on(spec, grid)?,
                };
                let mut estimators = [estimator];
                let mut source = &record;
                let mut table = Table::new(&self.filtered, &cancel, steps + 1);
                table.fill(&mut source, &mut estimators, steps)?;
                let [estimator] = estimators;
                reused.keep(spec, grid, estimator);
                Ok(table)
            },
        )?
        .map_err(run_error)?;
        table.finish(py)
    }

    /// Identify the delay and the constants from a record (`tdfilter fit`, model.md §9).
    ///
    /// Parameters
    /// ----------
    /// t, y : array_like
    ///     The record: times on the scenario's grid and samples, shape `(R,)` or `(R, M)`;
    ///     NaN is a missing sample (model.md §10).
    /// delay : str or array_like, optional
    ///     Candidate state delays: a range `"lo:hi[:step]"` or explicit candidates, whole
    ///     steps of `dt`. One is held fixed; more are profiled. Default: the scenario's.
    /// fit : list of str, optional
    ///     Names fitted as constants by maximum likelihood: any name of the scenario's
    ///     coefficients (`tdfilter fit SCENARIO --list` lists them with their roles). A name
    ///     in `model.b` or `observation.b` is a noise *factor* (the matrix multiplying the
    ///     Wiener increment), not a variance.
    /// estimator : str, optional
    ///     The likelihood's estimator (`tdfilter.estimators()`); default the scenario's.
    /// u : array_like, optional
    ///     The known input, shape `(R,)` or `(R, L)`, for a model with one (model.md §12).
    /// input_delay : str or array_like, optional
    ///     Candidate dead times of the input (any `τ >= 0`, finer than `dt` allowed); with
    ///     `delay=` too, the joint profile over both.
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
    ///     an optimum on an edge (`BoundaryWarning`), a grid too coarse (`GridWarning`).
    #[pyo3(signature = (t, y, delay=None, fit=None, estimator=None, u=None, input_delay=None, **options))]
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
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let options = options_from_keywords(options)?;
        let started = std::time::Instant::now();
        let record = self.record(py, t, y, u)?;
        let joint = delay.is_some() && input_delay.is_some();
        let (delay, profile_input) = match (delay, input_delay) {
            (None, Some(d)) => (Some(d), true),
            (d, _) => (d, false),
        };
        let fit = names(fit, "fit")?;
        let dt = record.dt();
        let spec = self.spec(estimator, options, self.v.run.seed, record.steps())?;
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
            .map_err(scenario_error)
        };
        let delays = match delay {
            None => vec![self.v.model.delay],
            Some(d) => candidates(
                d,
                if profile_input {
                    DelayKind::Input
                } else {
                    DelayKind::State
                },
            )?,
        };
        let input_delays = match (joint, input_delay) {
            (true, Some(d)) => Some(candidates(d, DelayKind::Input)?),
            _ => None,
        };
        let cancel = Arc::new(AtomicBool::new(false));
        let mut problem = Problem::from_scenario(&self.toml, record, spec, constants)
            .map_err(scenario_error)?
            .cancel_on(cancel.clone());
        if profile_input {
            problem = problem.profiling_input_delay().map_err(scenario_error)?;
        }
        if let Some(taus) = input_delays {
            // the joint (h, τ) profile (model.md §12), the command line's JSON
            let joint = interruptible(py, &cancel, || problem.joint_profile(&delays, &taus))?
                .map_err(run_error)?;
            let report = joint.to_json(problem.evaluations(), started.elapsed().as_secs_f64());
            return fit_result(py, &report);
        }
        let points = interruptible(py, &cancel, || problem.profile(&delays))?.map_err(run_error)?;
        let report = problem
            .report(&delays, &points)
            .map_err(|e| EstimatorError::new_err(e.to_string()))?
            .to_json(problem.evaluations(), started.elapsed().as_secs_f64());
        fit_result(py, &report)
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
    ///
    /// Returns
    /// -------
    /// dict
    ///     `e` (array, rows from the end of the burn-in, NaN where unobserved), `delay`,
    ///     `lags`, `burn_in` and `components` (a list of dicts with `n`, `mean`,
    ///     `variance`, `ljung_box`, `p_value`).
    #[pyo3(signature = (t, y, set=None, delay=None, estimator=None, u=None, lags=None, **options))]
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
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let record = self.record(py, t, y, u)?;
        let (problem, values) = self.problem_at(record, 0, set, estimator, options)?;
        let delay = delay.unwrap_or(self.v.model.delay);
        let cancel = Arc::new(AtomicBool::new(false));
        let r = interruptible(py, &cancel, || problem.residuals(delay, &values, lags))?
            .map_err(run_error)?;
        let out = py
            .import("json")?
            .call_method1("loads", (r.to_json(delay).to_string(),))?;
        let rows = r.e.len();
        let cols = r.e.first().map_or(0, Vec::len);
        let flat: Vec<f64> = r.e.into_iter().flatten().collect();
        let e = Array2::from_shape_vec((rows, cols), flat)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py);
        out.set_item("e", e)?;
        Ok(out)
    }

    /// Forecast past the end of a record (`tdfilter forecast`, model.md §11): the
    /// estimator run over the record `(t, y)` and `horizon` time units further with every
    /// sample missing. `set` gives constants values (`{"a": 0.2}`, any name `fit` takes;
    /// a fit's `parameters` estimates), `delay` the delay (default the scenario's).
    /// Returns a dict of 1-D arrays: `t` (from `t_R`, the time after the last sample),
    /// `m_<z>` and `var_<z>` for the state, `m_y<i>` and `var_y<i>` for the samples
    /// (`var_y` includes the observation noise per sample).
    #[pyo3(signature = (t, y, horizon, set=None, delay=None, estimator=None, u=None, **options))]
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
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let record = self.record(py, t, y, u)?;
        let ahead = tdfilter::studies::predictive::horizon_steps(horizon, record.dt())
            .map_err(scenario_error)?;
        let (problem, values) = self.problem_at(record, ahead, set, estimator, options)?;
        let delay = delay.unwrap_or(self.v.model.delay);
        let cancel = Arc::new(AtomicBool::new(false));
        let forecast = interruptible(py, &cancel, || problem.forecast(delay, &values, ahead))?
            .map_err(run_error)?;
        let out = PyDict::new(py);
        let columns = forecast.columns();
        let mut row = Vec::new();
        let mut table: Vec<Vec<f64>> = vec![Vec::with_capacity(forecast.rows.len()); columns.len()];
        for i in 0..forecast.rows.len() {
            forecast.row_into(i, &mut row);
            for (c, v) in row.iter().enumerate() {
                table[c].push(*v);
            }
        }
        for (name, values) in columns.into_iter().zip(table) {
            out.set_item(name, values.into_pyarray(py))?;
        }
        Ok(out)
    }

    /// The scenario as TOML text: the text it was made from when nothing was changed
    /// since (comments kept), else its tables with the changes (`with_delay`,
    /// `with_seed`) written in; `Scenario.from_toml(s.to_toml()) == s`.
    fn to_toml(&self) -> PyResult<String> {
        if self.overrides == (None, None) {
            return Ok(self.text.clone());
        }
        let mut table: toml::Table = self
            .text
            .parse()
            .map_err(|e| ScenarioError::new_err(format!("the scenario's text: {e}")))?;
        let section = |table: &mut toml::Table, name: &str| -> PyResult<toml::Table> {
            match table.remove(name) {
                Some(toml::Value::Table(t)) => Ok(t),
                None => Ok(toml::Table::new()),
                Some(_) => Err(ScenarioError::new_err(format!("`{name}` is not a table"))),
            }
        };
        if let Some(h) = self.overrides.0 {
            let mut model = section(&mut table, "model")?;
            model.insert("delay".into(), toml::Value::Float(h));
            table.insert("model".into(), toml::Value::Table(model));
        }
        if let Some(seed) = self.overrides.1 {
            let seed = i64::try_from(seed).map_err(|_| {
                ScenarioError::new_err(format!(
                    "the seed {seed} is above what TOML writes (2**63 - 1)"
                ))
            })?;
            let mut run = section(&mut table, "run")?;
            run.insert("seed".into(), toml::Value::Integer(seed));
            table.insert("run".into(), toml::Value::Table(run));
        }
        toml::to_string(&table).map_err(|e| ScenarioError::new_err(e.to_string()))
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

impl Scenario {
    /// The record `t`, `y` as NumPy reads them: `t` 1-D; `y` of shape `(R, M)`, or `(R,)`
    /// when `M = 1`; with the known input `u` of shape `(R, L)` (or `(R,)` when `L = 1`)
    /// when the model has one (model.md §12: every grid time then needs a row).
    pub(crate) fn record(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        u: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Record> {
        let record = self.samples(py, t, y)?;
        let l = self.v.model.inputs();
        match (l, u) {
            (0, None) => Ok(record),
            (0, Some(_)) => Err(ScenarioError::new_err(
                "u: the scenario's model has no input term (bu, bu_delay or du, model.md §12)",
            )),
            (_, None) => Err(ScenarioError::new_err(format!(
                "the scenario's model has a known input of {l} components: pass u= (shape (R, {l}))"
            ))),
            (l, Some(u)) => {
                let u = float_array(py, u, "u")?;
                let (rows, cols) = match u.shape() {
                    [r] if l == 1 => (*r, 1),
                    [r, c] => (*r, *c),
                    other => {
                        return Err(ScenarioError::new_err(format!(
                            "u: expected shape (R, {l}), got {other:?}"
                        )));
                    }
                };
                if cols != l || rows != record.steps() {
                    return Err(ScenarioError::new_err(format!(
                        "u has shape ({rows}, {cols}): need one row of {l} inputs for each of the record's {} grid times (a known input cannot be missing)",
                        record.steps()
                    )));
                }
                let values: Vec<f64> = u.readonly().as_array().iter().copied().collect();
                record.with_input(l, values).map_err(scenario_error)
            }
        }
    }

    /// The samples `t`, `y` of [`Scenario::record`].
    fn samples(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
    ) -> PyResult<Record> {
        let m = self.v.model.obs_dim();
        let t = float_array(py, t, "t")?;
        let y = float_array(py, y, "y")?;
        if t.ndim() != 1 {
            return Err(ScenarioError::new_err(format!(
                "t: expected a 1-D array of times, got shape {:?}",
                t.shape()
            )));
        }
        let (rows, cols) = match y.shape() {
            [r] if m == 1 => (*r, 1),
            [_] => {
                return Err(ScenarioError::new_err(format!(
                    "y is 1-D, but the scenario's observation has M = {m} components: pass shape (R, {m})"
                )));
            }
            [r, c] => (*r, *c),
            other => {
                return Err(ScenarioError::new_err(format!(
                    "y: expected shape (R, {m}), got {other:?}"
                )));
            }
        };
        if cols != m {
            return Err(ScenarioError::new_err(format!(
                "y has {cols} columns, the scenario's observation has {m} components"
            )));
        }
        if rows != t.len() {
            return Err(ScenarioError::new_err(format!(
                "t has {} times and y {rows} rows: need one row per time",
                t.len()
            )));
        }
        let t: Vec<f64> = t.readonly().as_array().iter().copied().collect();
        // row by row (logical order, whatever the memory layout)
        let values: Vec<f64> = y.readonly().as_array().iter().copied().collect();
        Record::on_grid(&t, &values, m, self.v.run.dt).map_err(scenario_error)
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

/// `fit`'s report as a `tdfilter.results.FitResult` (statsmodels' shape; its `to_dict()` is
/// the JSON object of `tdfilter fit --json`), its warnings raised through `warnings.warn`.
fn fit_result<'py>(py: Python<'py>, report: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let d = py
        .import("json")?
        .call_method1("loads", (report.to_string(),))?;
    py.import("tdfilter.results")?
        .getattr("FitResult")?
        .call1((d,))
}

impl Scenario {
    /// The problem of `record` (and `ahead` steps past it) with the constants `set` gives
    /// values, for `forecast` and `residuals`: the problem and those values.
    fn problem_at(
        &self,
        record: Record,
        ahead: usize,
        set: Option<&Bound<'_, PyDict>>,
        estimator: Option<&str>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(Problem, Vec<f64>)> {
        let options = options_from_keywords(options)?;
        let (constants, values) = constants_of(set)?;
        let spec = self.spec(estimator, options, self.v.run.seed, record.steps() + ahead)?;
        let problem =
            Problem::from_scenario(&self.toml, record, spec, constants).map_err(scenario_error)?;
        Ok((problem, values))
    }
}

/// The constants `set` gives values (`{"a": 0.2}`): their names parsed, and the values.
fn constants_of(set: Option<&Bound<'_, PyDict>>) -> PyResult<(Vec<FittedConstant>, Vec<f64>)> {
    let mut constants: Vec<FittedConstant> = Vec::new();
    let mut values = Vec::new();
    if let Some(set) = set {
        for (k, v) in set.iter() {
            let name: String = k.extract()?;
            constants.push(name.parse().map_err(scenario_error)?);
            values.push(v.extract::<f64>()?);
        }
    }
    Ok((constants, values))
}
