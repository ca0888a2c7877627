//! Records from Python: the arrays `t`, `y`, `u` (NumPy, pandas, datetimes) as the
//! library's [`Record`], with their checks, and a record file read as the CLI reads it.

use super::*;

#[pymethods]
impl Scenario {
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
        let file = std::fs::File::open(&path).map_err(|e| os_error(&path, e))?;
        let m = self.v.model.obs_dim();
        let l = self.v.model.inputs();
        let name = path.display().to_string();
        let reader = std::io::BufReader::new(file);
        let record = tdfilter::io::csv::read_record(reader, &name, m, l, self.v.run.dt)
            .map_err(scenario_error)?;
        let grid = record.grid();
        let t: Vec<f64> = (0..record.steps()).map(|k| grid.time(k)).collect();
        let y: Vec<f64> = record.samples().flatten().copied().collect();
        let y = Array2::from_shape_vec((t.len(), m), y)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let t = t.into_pyarray(py).into_any();
        let y = y.into_pyarray(py).into_any();
        if l == 0 {
            return pyo3::types::PyTuple::new(py, [t, y]);
        }
        let u: Vec<f64> = (0..record.steps())
            .flat_map(|k| record.input(k).unwrap_or(&[]).iter().copied())
            .collect();
        let u = Array2::from_shape_vec((record.steps(), l), u)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py)
            .into_any();
        pyo3::types::PyTuple::new(py, [t, y, u])
    }
}

impl Scenario {
    /// The record `t`, `y` as NumPy reads them: `t` 1-D; `y` of shape `(R, M)`, or `(R,)`
    /// when `M = 1`; with the known input `u` of shape `(R, L)` (or `(R,)` when `L = 1`)
    /// when the model has one (model.md §12: every grid time then needs a row).
    ///
    /// Datetimes and timedeltas, pandas objects and their indexes go through
    /// `tdfilter._records.record` first (times in `time_unit`, an index that does not
    /// increase refused, a DataFrame's `y1 ..`/`u1 ..` columns by name); float64 arrays
    /// without `time_unit` (a run's columns) are taken as they are.
    pub(crate) fn record(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        u: Option<&Bound<'_, PyAny>>,
        time_unit: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Record> {
        self.record_ahead(py, t, y, u, time_unit, 0)
    }

    /// [`Scenario::record`] whose input `u` may run up to `ahead` rows past the record's
    /// last grid time: a planned input, which a forecast reads past the record
    /// ([`Record::with_planned_input`]).
    pub(crate) fn record_ahead(
        &self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        u: Option<&Bound<'_, PyAny>>,
        time_unit: Option<&Bound<'_, PyAny>>,
        ahead: usize,
    ) -> PyResult<Record> {
        let l = self.v.model.inputs();
        let plain = |o: &Bound<'_, PyAny>| o.cast::<numpy::PyArrayDyn<f64>>().is_ok();
        let prepared;
        let (t, y, u) = if time_unit.is_none() && plain(t) && plain(y) && u.is_none_or(plain) {
            (t, y, u)
        } else {
            let (tp, yp, up): (Bound<'_, PyAny>, Bound<'_, PyAny>, Option<Bound<'_, PyAny>>) = py
                .import("tdfilter._records")?
                .getattr("record")?
                .call1((
                    t,
                    y,
                    u,
                    time_unit,
                    self.v.run.dt,
                    self.v.model.obs_dim(),
                    l,
                    ahead > 0,
                ))?
                .extract()?;
            prepared = (tp, yp, up);
            (&prepared.0, &prepared.1, prepared.2.as_ref())
        };
        let record = self.samples(py, t, y)?;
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
                let steps = record.steps();
                if cols != l || rows < steps || rows > steps.saturating_add(ahead) {
                    let planned = if ahead > 0 {
                        format!(", and at most {ahead} more planned past it")
                    } else {
                        String::new()
                    };
                    return Err(ScenarioError::new_err(format!(
                        "u has shape ({rows}, {cols}): need one row of {l} inputs for each of the record's {steps} grid times (a known input cannot be missing){planned}"
                    )));
                }
                let values: Vec<f64> = u.readonly().as_array().iter().copied().collect();
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    return Err(ScenarioError::new_err(format!(
                        "u: row {}, input {} is {}: a known input cannot be missing (model.md §12)",
                        i / l,
                        i % l + 1,
                        values[i]
                    )));
                }
                record.with_planned_input(l, values).map_err(scenario_error)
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
        if let Some(k) = t.iter().position(|v| !v.is_finite()) {
            return Err(ScenarioError::new_err(format!(
                "t: row {k} is {}: every row needs a finite time (a missing sample is NaN in y, not in t)",
                t[k]
            )));
        }
        // row by row (logical order, whatever the memory layout)
        let values: Vec<f64> = y.readonly().as_array().iter().copied().collect();
        Record::on_grid(&t, &values, m, self.v.run.dt).map_err(scenario_error)
    }
}
