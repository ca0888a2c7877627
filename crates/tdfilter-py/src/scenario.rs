//! `tdfilter.Scenario`: a validated scenario, its construction, getters, copies and
//! pickling. Its other Python methods stand in `#[pymethods]` blocks in the files of their
//! jobs (pyo3's `multiple-pymethods`): records.rs (`read_record`), filter.rs (`simulate`,
//! `filter`), fit.rs (`fit`), predictive.rs (`residuals`, `forecast`), summary.rs
//! (`compare`), text.rs (`to_toml`).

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
        let per_step = spec.work_per_step(m.dim(), self.v.run.delays.state, m.delayed_components());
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
    pub(crate) fn from_toml(text: &str) -> PyResult<Self> {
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
    ///     Where the tables are incomplete or invalid: the message names the key path
    ///     (``run.horizn: unknown field ...``, ``model.a[0][1]: invalid type ...``), not a
    ///     line of the TOML text the mapping is turned into.
    ///
    /// Examples
    /// --------
    /// A first-order plant ``dx = a x dt + 0.5 dW`` sampled with noise: no delayed term, so
    /// no ``delay`` or ``a_delay``; ``a0`` is zero, and the record gives the horizon.
    ///
    /// >>> import numpy as np
    /// >>> s = Scenario.from_dict({
    /// ...     "model": {"a": [["a"]], "b": [[0.5]]},
    /// ...     "observation": {"a": [[1.0]], "noise_std": [0.1], "samples": "point"},
    /// ...     "parameters": {"a": {"value": -1.0}},
    /// ...     "filter": {"m0": [0.0], "p0": np.eye(1), "variant": "ekf"},
    /// ...     "run": {"dt": 0.1}})
    /// >>> s.names, s.dt
    /// (['x1'], 0.1)
    /// >>> Scenario.from_dict({"model": {"a": [[-1.0]], "b": [[0.5]]}, "run": {"dt": 0.1, "horizn": 1.0}})
    /// Traceback (most recent call last):
    ///     ...
    /// tdfilter.ScenarioError: run.horizn: unknown field `horizn`, expected one of ...
    #[staticmethod]
    fn from_dict(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = crate::text::toml_of_mapping(py, scenario)?;
        Self::from_parsed(
            Toml::from_generated_toml(&text).map_err(scenario_error)?,
            text,
            (None, None),
        )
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
        self.v.model.delays.state
    }

    /// The simulation seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.v.run.seed
    }

    /// The number of steps `K` of a simulation; ``None`` without ``[run] horizon`` (a
    /// record gives its own length).
    #[getter]
    fn steps(&self) -> Option<usize> {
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
        toml.model.delay = Some(h);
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
            m.delays.state,
            self.v.run.dt,
            self.v.run.steps.map_or("None".into(), |k| k.to_string()),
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
