//! `tdfilter` for Python: scenarios, simulation, filtering of NumPy records and delay
//! identification, on the Rust library's run layer (one loop, the CLI's columns).
//!
//! Long calls run on a worker thread with the GIL released; the calling thread checks for
//! signals (Ctrl-C raises `KeyboardInterrupt`) every 50 ms and cancels the work.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tdfilter::estimators::{EstimatorOption, EstimatorOptions};
use tdfilter::io::scenario::{Scenario as Toml, Validated};
use tdfilter::run::Record;
use tdfilter::run::{Cancellable, Row, Sink, Source, TableLayout, run};
use tdfilter::studies::fit::{FittedConstant, Problem};
use tdfilter::{Estimator, EstimatorSpec};

pyo3::create_exception!(
    tdfilter,
    ScenarioError,
    PyValueError,
    "An invalid scenario, record or option; the message names the field (as the CLI's)."
);
pyo3::create_exception!(
    tdfilter,
    EstimatorError,
    PyRuntimeError,
    "An estimator that could not run (e.g. it diverged at every candidate)."
);
pyo3::create_exception!(
    tdfilter,
    DivergenceError,
    EstimatorError,
    "The estimator diverged during a run. ``run`` holds the rows up to its divergence (a simulation's truth to the end, the estimates NaN after), ``step`` and ``time`` say where."
);

fn scenario_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// Calls whose work is under way (for a test that interrupts once the work has started).
static RUNNING: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// This process's thread pool for parallel work (profiles, Monte Carlo, particles), built
/// on first use and again in a forked child: a child of `fork` has none of its parent's
/// pool threads, so the parent's pool (and rayon's global one) would wait forever there.
fn pool() -> PyResult<Arc<rayon::ThreadPool>> {
    static POOL: std::sync::Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> =
        std::sync::Mutex::new(None);
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((owner, pool)) = slot.as_ref()
        && *owner == pid
    {
        return Ok(pool.clone());
    }
    if let Some((_, stale)) = slot.take() {
        // The parent's pool: its threads are not in this process; dropping it would
        // signal them, so it is left as it is.
        std::mem::forget(stale);
    }
    let pool = Arc::new(
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("tdfilter-{i}"))
            .build()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot start worker threads: {e}")))?,
    );
    *slot = Some((pid, pool.clone()));
    Ok(pool)
}

/// Run `work` in this process's pool ([`pool`]) with the GIL released, checking for
/// signals every 50 ms; on a signal, set `cancel`, wait for the work to stop and raise the
/// signal's exception.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let pool = pool()?;
    let mut interrupted: Option<PyErr> = None;
    let out = py.detach(|| {
        std::thread::scope(|s| {
            let (done, finished) = std::sync::mpsc::channel::<()>();
            let handle = s.spawn(move || {
                RUNNING.fetch_add(1, Ordering::SeqCst);
                let out = pool.install(work);
                RUNNING.fetch_sub(1, Ordering::SeqCst);
                let _ = done.send(());
                out
            });
            // Wake at once when the work ends; otherwise every 50 ms, to look for signals.
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                finished.recv_timeout(std::time::Duration::from_millis(50))
            {
                if interrupted.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
            handle.join()
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    out.map_err(|_| PyRuntimeError::new_err("the computation panicked"))
}

/// How many calls have work under way in this process (a test's "it has started").
#[pyfunction]
fn _running() -> usize {
    RUNNING.load(Ordering::SeqCst)
}

/// `obj` as float64 numbers, through `numpy.asarray(obj, dtype=float64)`: lists, integer
/// and float32 arrays, pandas Series and DataFrame columns, anything NumPy takes.
fn float_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
    let np = py.import("numpy")?;
    // NumPy would drop an imaginary part with only a warning: a complex value is refused
    if np
        .call_method1("iscomplexobj", (obj,))
        .and_then(|b| b.is_truthy())
        .unwrap_or(false)
    {
        return Err(ScenarioError::new_err(format!(
            "{what}: complex numbers, expected real ones"
        )));
    }
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = np
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| {
            ScenarioError::new_err(format!(
                "{what}: cannot be read as float64 numbers ({})",
                e.value(py)
            ))
        })?;
    array
        .cast_into::<numpy::PyArrayDyn<f64>>()
        .map_err(|e| ScenarioError::new_err(format!("{what}: not a float64 array ({e})")))
}

/// A non-negative integer below 2⁶⁴ (a seed, a count), or a `ValueError` saying so.
fn whole(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<u64>> {
    let Some(obj) = obj else { return Ok(None) };
    match obj.extract::<u64>() {
        Ok(v) => Ok(Some(v)),
        Err(_) => Err(ScenarioError::new_err(format!(
            "{what}: expected a whole number from 0 to 2**64 - 1, got {}",
            obj.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))),
    }
}

/// A count (`particles`, `stages`): a whole number, or a `ValueError` saying so.
fn count(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<usize>> {
    whole(obj, what)?
        .map(|v| {
            usize::try_from(v)
                .map_err(|_| ScenarioError::new_err(format!("{what}: {v} is too large")))
        })
        .transpose()
}

/// A list of names (`["theta", "model.b"]`); a bare string is refused rather than read
/// as its characters.
fn names(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Option<Vec<String>>> {
    let Some(obj) = obj else { return Ok(None) };
    if let Ok(text) = obj.cast::<pyo3::types::PyString>() {
        return Err(ScenarioError::new_err(format!(
            "{what}: expected a list of names such as [{text:?}], not the string {text:?}"
        )));
    }
    obj.extract::<Vec<String>>()
        .map(Some)
        .map_err(|_| ScenarioError::new_err(format!("{what}: expected a list of names (strings)")))
}

/// The estimators' options given as keywords (`particles=`, `stages=`: one per line of the
/// library's table, [`EstimatorOption`]), each a whole number in its range; `None` is the
/// default. An unknown keyword is a `TypeError`, as Python's own.
fn options_from_keywords(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<EstimatorOptions> {
    let mut options = EstimatorOptions::default();
    for (key, value) in kwargs.into_iter().flatten() {
        let name: String = key.extract()?;
        let option: EstimatorOption = name.parse().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "unexpected keyword argument '{name}' (the estimators' options are {})",
                EstimatorOption::ALL
                    .iter()
                    .map(|o| o.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        if let Some(v) = count(Some(&value).filter(|v| !v.is_none()), &name)? {
            options.set(option, v).map_err(scenario_error)?;
        }
    }
    Ok(options)
}

/// A scenario: the system, the prior, the grid and the seed (the CLI's TOML format).
#[pyclass(frozen, module = "tdfilter")]
#[derive(Clone)]
struct Scenario {
    toml: Toml,
    v: Validated,
    /// The TOML text and the overrides since (delay, seed): what pickling carries.
    text: String,
    overrides: (Option<f64>, Option<u64>),
}

impl Scenario {
    fn from_parsed(
        toml: Toml,
        text: String,
        overrides: (Option<f64>, Option<u64>),
    ) -> PyResult<Self> {
        let v = toml.validate().map_err(scenario_error)?;
        Ok(Self {
            toml,
            v,
            text,
            overrides,
        })
    }

    fn with_seed_value(&self, s: u64) -> PyResult<Self> {
        let mut toml = self.toml.clone();
        toml.run.seed = s;
        Self::from_parsed(toml, self.text.clone(), (self.overrides.0, Some(s)))
    }

    fn spec(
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
        let text = std::fs::read_to_string(&path).map_err(|e| {
            let message = format!("{}: {e}", path.display());
            match e.kind() {
                std::io::ErrorKind::NotFound => {
                    pyo3::exceptions::PyFileNotFoundError::new_err(message)
                }
                std::io::ErrorKind::PermissionDenied => {
                    pyo3::exceptions::PyPermissionError::new_err(message)
                }
                _ => pyo3::exceptions::PyOSError::new_err(message),
            }
        })?;
        Self::from_toml(&text).map_err(|e| {
            Python::attach(|py| {
                ScenarioError::new_err(format!("{}: {}", path.display(), e.value(py)))
            })
        })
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
        let layout = TableLayout::simulated(self.v.model.state_names(), self.v.model.obs_dim());
        let cancel = Arc::new(AtomicBool::new(false));
        let v = &self.v;
        let table = interruptible(py, &cancel, || -> tdfilter::Result<Table> {
            let mut source = v.simulation(seed)?;
            let mut estimators = [v.estimator(spec)?];
            let mut table = Table::new(layout, &cancel);
            table.fill(&mut source, &mut estimators, steps)?;
            Ok(table)
        })?
        .map_err(run_error)?;
        table.finish(py)
    }

    /// Run one estimator on a record: `t` (length `R`) on the grid `t[0] + k dt` and `y`
    /// of shape `(R, M)`, or `(R,)` when `M = 1` (anything `numpy.asarray` takes; NaN =
    /// missing; a grid time without a row is missing). The columns of `tdfilter filter`:
    /// one row per grid time and a final row at `t_last + dt` after the last sample,
    /// `t, m_.., var_.., loglik`. Divergence raises `DivergenceError` (its `run` holds the
    /// rows up to it).
    #[pyo3(signature = (t, y, estimator=None, seed=None, **options))]
    fn filter(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        estimator: Option<&str>,
        seed: Option<&Bound<'_, PyAny>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Run> {
        let options = options_from_keywords(options)?;
        let seed = whole(seed, "seed")?.unwrap_or(self.v.run.seed);
        let record = self.record(py, t, y)?;
        let steps = record.steps();
        let spec = self.spec(estimator, options, seed, steps)?;
        let layout = TableLayout::filtered(self.v.model.state_names());
        let cancel = Arc::new(AtomicBool::new(false));
        let v = &self.v;
        let table = interruptible(py, &cancel, || -> tdfilter::Result<Table> {
            let grid = tdfilter::Grid::new(record.t0(), record.dt())?;
            let mut estimators = [v.estimator_on(spec, grid)?];
            let mut source = &record;
            let mut table = Table::new(layout, &cancel);
            table.fill(&mut source, &mut estimators, steps)?;
            Ok(table)
        })?
        .map_err(run_error)?;
        table.finish(py)
    }

    /// Identify the delay and constants (`fit=[names]`) from a record, as `tdfilter fit
    /// --json`: a dict with `estimator`, `loglik`, `delay` (`estimate`, `ci95`,
    /// `grid_best`, `grid`, `loglik`, …, or None), `parameters` (`estimate`, `se`, `ci95`,
    /// `method`, `boundary`), `evaluations`, `seconds`, and `warnings` (a list of
    /// sentences). `delay` is explicit candidates (a 1-D array or list, e.g.
    /// `[1.2, 1.3, 1.4]`) or a range as text, `"lo:hi"` or `"lo:hi:step"`.
    #[pyo3(signature = (t, y, delay=None, fit=None, estimator=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        delay: Option<&Bound<'py, PyAny>>,
        fit: Option<&Bound<'py, PyAny>>,
        estimator: Option<&str>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let options = options_from_keywords(options)?;
        let started = std::time::Instant::now();
        let record = self.record(py, t, y)?;
        let fit = names(fit, "fit")?;
        let dt = record.dt();
        let spec = self.spec(estimator, options, self.v.run.seed, record.steps())?;
        let constants: Vec<FittedConstant> = fit
            .unwrap_or_default()
            .iter()
            .map(|s| s.parse())
            .collect::<tdfilter::Result<_>>()
            .map_err(scenario_error)?;
        let delays = match delay {
            None => vec![self.v.model.delay],
            Some(d) => match d.cast::<pyo3::types::PyString>() {
                Ok(text) => tdfilter::studies::fit::parse_delays(&text.to_cow()?, dt),
                Err(_) => {
                    let a = float_array(py, d, "delay")?;
                    if a.ndim() > 1 {
                        return Err(ScenarioError::new_err(format!(
                            "delay: expected a 1-D list of candidate delays, got shape {:?}",
                            a.shape()
                        )));
                    }
                    let values: Vec<f64> = a.readonly().as_array().iter().copied().collect();
                    tdfilter::studies::fit::candidate_list(&values, dt)
                }
            }
            .map_err(scenario_error)?,
        };
        let cancel = Arc::new(AtomicBool::new(false));
        let problem = Problem::from_scenario(&self.toml, record, spec, constants)
            .map_err(scenario_error)?
            .cancel_on(cancel.clone());
        let points = interruptible(py, &cancel, || problem.profile(&delays))?.map_err(run_error)?;
        let report = problem
            .report(&delays, &points, delay.is_some())
            .map_err(|e| EstimatorError::new_err(e.to_string()))?
            .to_json(problem.evaluations(), started.elapsed().as_secs_f64());
        py.import("json")?
            .call_method1("loads", (report.to_string(),))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(names={:?}, dt={}, delay={}, steps={})",
            self.v.model.state_names(),
            self.v.run.dt,
            self.v.model.delay,
            self.v.run.steps
        )
    }
}

impl Scenario {
    /// The record `t`, `y` as NumPy reads them: `t` 1-D; `y` of shape `(R, M)`, or `(R,)`
    /// when `M = 1`.
    fn record(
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

fn run_error(e: tdfilter::Error) -> PyErr {
    match e {
        tdfilter::Error::Cancelled => PyRuntimeError::new_err("cancelled"),
        other => EstimatorError::new_err(other.to_string()),
    }
}

/// The rows of a run, column by column (so that each column is one contiguous array).
struct Table<'a> {
    layout: TableLayout,
    columns: Vec<String>,
    data: Vec<Vec<f64>>,
    row: Vec<f64>,
    failure: Option<tdfilter::run::Failure>,
    cancel: Cancellable<'a>,
}

impl<'a> Table<'a> {
    fn new(layout: TableLayout, cancel: &'a AtomicBool) -> Self {
        let columns = layout.header();
        let data = vec![Vec::new(); columns.len()];
        Self {
            layout,
            columns,
            data,
            row: Vec::new(),
            failure: None,
            cancel: Cancellable::new(Some(cancel)),
        }
    }

    /// Run the estimators over `source` into the table, noting the first failure.
    fn fill<S: Source<Error = tdfilter::Error>>(
        &mut self,
        source: &mut S,
        estimators: &mut [Box<dyn tdfilter::estimators::RuntimeFilter>],
        steps: usize,
    ) -> tdfilter::Result<()> {
        let outcome = run::<_, _, tdfilter::Error>(source, estimators, steps, self)?;
        self.failure = outcome.failures.into_iter().flatten().next();
        Ok(())
    }

    /// The run, or `DivergenceError` with the run attached where the estimator diverged.
    fn finish(self, py: Python<'_>) -> PyResult<Run> {
        let failure = self.failure.clone();
        let run = self.into_run(py)?;
        let Some(f) = failure else { return Ok(run) };
        let err = DivergenceError::new_err(format!(
            "{} (the rows up to it are the exception's `run`)",
            f.error
        ));
        let value = err.value(py);
        value.setattr("step", f.k)?;
        value.setattr("time", f.t)?;
        value.setattr("run", Py::new(py, run)?)?;
        Err(err)
    }

    fn into_run(self, py: Python<'_>) -> PyResult<Run> {
        let rows = self.data.first().map_or(0, Vec::len);
        let cols = self.columns.len();
        let flat: Vec<f64> = self.data.into_iter().flatten().collect();
        let array = Array2::from_shape_vec((cols, rows), flat)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py);
        array.call_method1("setflags", (false,))?;
        let loglik = Some(self.layout.loglik())
            .and_then(|j| {
                array
                    .readonly()
                    .as_array()
                    .row(j)
                    .iter()
                    .rev()
                    .find(|v| !v.is_nan())
                    .copied()
            })
            .unwrap_or(f64::NAN);
        Ok(Run {
            columns: self.columns,
            array: array.unbind(),
            loglik,
            failure: self.failure.map(|f| f.error.to_string()),
        })
    }
}

impl Sink for Table<'_> {
    type Error = tdfilter::Error;
    /// A simulation's truth goes on to the end after the estimator has failed.
    fn to_the_end(&self) -> bool {
        self.layout.truth().is_some()
    }
    fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
        self.cancel.check()?;
        let r = &mut self.row;
        r.clear();
        self.layout.push(row, 0, r);
        for (col, v) in self.data.iter_mut().zip(r.iter()) {
            col.push(*v);
        }
        Ok(())
    }
}

/// The rows of one run: `columns` (the CLI's CSV header), each column by name
/// (`run["m_theta"]`, a read-only 1-D float64 array), `as_array()` (rows x columns, a
/// read-only view), `loglik` (the last finite log-likelihood) and `failure` (None for a
/// returned run; on the `run` of a `DivergenceError`, why the estimator stopped — its
/// estimates end there, a simulation's truth goes on).
#[pyclass(frozen, module = "tdfilter")]
struct Run {
    columns: Vec<String>,
    array: Py<PyArray2<f64>>,
    loglik: f64,
    failure: Option<String>,
}

#[pymethods]
impl Run {
    /// The column names, in the CLI's order.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    /// The final log-likelihood (model.md §9).
    #[getter]
    fn loglik(&self) -> f64 {
        self.loglik
    }

    /// Why the estimator stopped early (set only on a `DivergenceError`'s `run`), or None.
    #[getter]
    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }

    /// The number of rows.
    fn __len__(&self, py: Python<'_>) -> usize {
        self.array.bind(py).shape()[1]
    }

    /// A column by name: a read-only view, no copy.
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let j = self.columns.iter().position(|c| c == name).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "no column `{name}` (the columns: {})",
                self.columns.join(", ")
            ))
        })?;
        self.array.bind(py).get_item(j)
    }

    /// Every column as one read-only (rows, columns) array: a view, no copy.
    fn as_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.array.bind(py).getattr("T")
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Run({} rows, columns={:?}, loglik={})",
            self.__len__(py),
            self.columns,
            self.loglik
        )
    }
}

/// What `__reduce__` returns: the constructor and its arguments.
type Reduced<'py, T> = (Bound<'py, PyAny>, T);
/// A scenario's pickled state: the TOML text, the delay and seed overrides.
type ScenarioState = (String, Option<f64>, Option<u64>);
/// A summary's pickled state: the scenario, the study, the run ranges, the exact sums.
type SummaryState = (
    Scenario,
    Vec<String>,
    Vec<(String, usize)>,
    u64,
    Vec<(u64, u64)>,
    Vec<Vec<i64>>,
);

/// What a study is: its estimators, their options and the base seed.
#[derive(Debug, Clone, PartialEq, Eq)]
struct StudyConfig {
    estimators: Vec<Estimator>,
    options: EstimatorOptions,
    seed: u64,
}

impl StudyConfig {
    fn study<'a>(&self, v: &'a Validated) -> PyResult<tdfilter::studies::compare::Study<'a>> {
        tdfilter::studies::compare::Study::new(v, self.estimators.clone(), self.options, self.seed)
            .map_err(scenario_error)
    }
}

/// A Monte Carlo summary: `columns` (the header of `tdfilter compare -o SUMMARY.csv`),
/// `rows` (estimator, component, then the numbers), `to_csv(path)`, and `Summary.merge`,
/// which combines summaries of disjoint run ranges into exactly the summary of their union:
/// every statistic is an exact sum (`tdfilter::studies::exact`), so the split does not change a bit
/// (the wall-time column `seconds_per_run` excepted).
#[pyclass(frozen, module = "tdfilter")]
struct Summary {
    scenario: Scenario,
    config: StudyConfig,
    ranges: Vec<(u64, u64)>,
    partial: tdfilter::studies::compare::Partial,
}

impl Summary {
    fn table(&self) -> PyResult<(Vec<String>, Vec<tdfilter::studies::compare::TableRow>)> {
        let study = self.config.study(&self.scenario.v)?;
        let summaries = study.summaries(&self.partial);
        study.table(&summaries, &[]).map_err(scenario_error)
    }
}

#[pymethods]
impl Summary {
    /// The column names.
    #[getter]
    fn columns(&self) -> PyResult<Vec<String>> {
        Ok(self.table()?.0)
    }

    /// The rows: `[estimator, component, numbers...]`.
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, pyo3::types::PyList>>> {
        self.table()?
            .1
            .into_iter()
            .map(|(f, c, row)| {
                let list = pyo3::types::PyList::new(py, [f, c])?;
                for v in row {
                    list.append(v)?;
                }
                Ok(list)
            })
            .collect()
    }

    /// The run ranges `[(first, end), ...]` this summary covers.
    #[getter]
    fn runs(&self) -> Vec<(u64, u64)> {
        self.ranges.clone()
    }

    /// Write the table as CSV (numbers in shortest round-trip form).
    fn to_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        let (header, rows) = self.table()?;
        let written = std::fs::File::create(&path)
            .and_then(|f| {
                tdfilter::io::csv::write_summary(std::io::BufWriter::new(f), &header, &rows)
            })
            .and_then(|mut w| std::io::Write::flush(&mut w));
        written.map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))
    }

    /// Exactly the summary of the union of `summaries`' disjoint run ranges (of the same
    /// scenario and study).
    #[staticmethod]
    fn merge(summaries: Vec<PyRef<'_, Summary>>) -> PyResult<Summary> {
        let (first, rest) = summaries
            .split_first()
            .ok_or_else(|| ScenarioError::new_err("merge: no summaries"))?;
        let mut partial = first.partial.clone();
        let mut ranges = first.ranges.clone();
        for s in rest {
            if s.config != first.config
                || s.scenario.text != first.scenario.text
                || s.scenario.overrides != first.scenario.overrides
            {
                return Err(ScenarioError::new_err(
                    "merge: the summaries are of different studies (scenario, estimators, options or seed)",
                ));
            }
            partial.merge(&s.partial).map_err(scenario_error)?;
            ranges.extend(&s.ranges);
        }
        ranges.sort_unstable();
        if ranges.windows(2).any(|w| w[1].0 < w[0].1) {
            return Err(ScenarioError::new_err(format!(
                "merge: the run ranges overlap: {ranges:?}"
            )));
        }
        Ok(Summary {
            scenario: first.scenario.clone(),
            config: first.config.clone(),
            ranges,
            partial,
        })
    }

    /// Pickling: the scenario, the study and the exact partial sums.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py, SummaryState>> {
        let f = py
            .import("tdfilter._tdfilter")?
            .getattr("_summary_from_state")?;
        Ok((
            f,
            (
                self.scenario.clone(),
                self.config
                    .estimators
                    .iter()
                    .map(|e| e.name().to_owned())
                    .collect(),
                self.config
                    .options
                    .given()
                    .map(|(o, v)| (o.name().to_owned(), v))
                    .collect(),
                self.config.seed,
                self.ranges.clone(),
                self.partial.to_words(),
            ),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Summary(estimators={:?}, runs={:?})",
            self.config
                .estimators
                .iter()
                .map(|e| e.name())
                .collect::<Vec<_>>(),
            self.ranges
        )
    }
}

#[pyfunction]
fn _scenario_from_state(text: &str, delay: Option<f64>, seed: Option<u64>) -> PyResult<Scenario> {
    let mut s = Scenario::from_toml(text)?;
    if let Some(h) = delay {
        s = s.with_delay(h)?;
    }
    if let Some(v) = seed {
        s = s.with_seed_value(v)?;
    }
    Ok(s)
}

#[pyfunction]
fn _summary_from_state(
    scenario: PyRef<'_, Scenario>,
    estimators: Vec<String>,
    options: Vec<(String, usize)>,
    seed: u64,
    ranges: Vec<(u64, u64)>,
    stats: Vec<Vec<i64>>,
) -> PyResult<Summary> {
    let estimators = estimators
        .iter()
        .map(|n| n.parse::<Estimator>())
        .collect::<tdfilter::Result<_>>()
        .map_err(scenario_error)?;
    let mut given = EstimatorOptions::default();
    for (name, value) in options {
        let option: EstimatorOption = name.parse().map_err(scenario_error)?;
        given.set(option, value).map_err(scenario_error)?;
    }
    let partial =
        tdfilter::studies::compare::Partial::from_words(&stats).map_err(scenario_error)?;
    Ok(Summary {
        scenario: scenario.clone(),
        config: StudyConfig {
            estimators,
            options: given,
            seed,
        },
        ranges,
        partial,
    })
}

/// The estimators' names.
#[pyfunction]
fn estimators() -> Vec<&'static str> {
    Estimator::ALL.iter().map(|e| e.name()).collect()
}

/// One line of the options table: the estimator, the default, the range and the help.
type OptionLine = (&'static str, usize, (usize, usize), &'static str);

/// The estimators' options, the keywords of ``simulate``, ``filter``, ``fit`` and
/// ``compare``: ``{name: (estimator, default, (lo, hi), help)}``.
#[pyfunction]
fn estimator_options() -> std::collections::BTreeMap<&'static str, OptionLine> {
    EstimatorOption::ALL
        .iter()
        .map(|o| {
            (
                o.name(),
                (o.estimator().name(), o.default_value(), o.range(), o.help()),
            )
        })
        .collect()
}

#[pymodule]
fn _tdfilter(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<Run>()?;
    m.add_class::<Summary>()?;
    m.add_function(wrap_pyfunction!(_scenario_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_summary_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(estimators, m)?)?;
    m.add_function(wrap_pyfunction!(estimator_options, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("EstimatorError", m.py().get_type::<EstimatorError>())?;
    m.add("DivergenceError", m.py().get_type::<DivergenceError>())?;
    m.add_function(wrap_pyfunction!(_running, m)?)?;
    Ok(())
}
