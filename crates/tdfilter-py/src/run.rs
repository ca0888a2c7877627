//! `tdfilter.Run`: the rows of one run, column by column, in the library's table layout.

use super::*;

pub(crate) fn run_error(e: tdfilter::Error) -> PyErr {
    match e {
        tdfilter::Error::Cancelled => PyRuntimeError::new_err("cancelled"),
        other => EstimatorError::new_err(super::python_words(&other.to_string())),
    }
}

/// A table layout and its header (the column names a [`Run`] shares), built once.
#[derive(Clone)]
pub(crate) struct Columns {
    pub(crate) layout: TableLayout,
    header: Arc<[String]>,
}

impl Columns {
    pub(crate) fn new(layout: TableLayout) -> Self {
        Self {
            header: layout.header().into(),
            layout,
        }
    }
}

/// The rows of a run, column by column (so that each column is one contiguous array):
/// column `j` of `rows` rows at `data[j * capacity ..]`, room made for `capacity` rows
/// up front (a run's rows are known before it starts).
pub(crate) struct Table<'a> {
    layout: TableLayout,
    header: Arc<[String]>,
    data: Vec<f64>,
    capacity: usize,
    rows: usize,
    row: Vec<f64>,
    pub(crate) failure: Option<tdfilter::run::Failure>,
    pub(crate) cancel: Cancellable<'a>,
}

impl<'a> Table<'a> {
    /// A table for the rows of `layout`, `rows` of them expected (more are taken too).
    pub(crate) fn new(columns: &Columns, cancel: &'a AtomicBool, rows: usize) -> Self {
        let layout = columns.layout.clone();
        let width = layout.len();
        Self {
            header: columns.header.clone(),
            data: vec![0.0; width.saturating_mul(rows)],
            capacity: rows,
            rows: 0,
            row: Vec::with_capacity(width),
            layout,
            failure: None,
            cancel: Cancellable::new(Some(cancel)),
        }
    }

    /// Run the estimators over `source` into the table, noting the first failure.
    pub(crate) fn fill<S: Source<Error = tdfilter::Error>>(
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
    pub(crate) fn finish(self, py: Python<'_>) -> PyResult<Run> {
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

    pub(crate) fn into_run(mut self, py: Python<'_>) -> PyResult<Run> {
        let (rows, cols) = (self.rows, self.layout.len());
        if rows < self.capacity {
            // fewer rows than room was made for (a divergence): the columns moved together
            for j in 1..cols {
                self.data
                    .copy_within(j * self.capacity..j * self.capacity + rows, j * rows);
            }
            self.data.truncate(cols * rows);
        }
        let loglik = self.data[self.layout.loglik() * rows..][..rows]
            .iter()
            .rev()
            .find(|v| !v.is_nan())
            .copied()
            .unwrap_or(f64::NAN);
        let array = Array2::from_shape_vec((cols, rows), self.data)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
            .into_pyarray(py);
        read_only(&array)?;
        Ok(Run {
            columns: self.header,
            array: array.unbind(),
            loglik,
            failure: self.failure.map(|f| f.error.to_string()),
        })
    }
}

/// Make `array` (which this crate created) read-only: NumPy's `WRITEABLE` flag cleared
/// (what `setflags(write=False)` does, without the Python call).
pub(crate) fn read_only<D: numpy::ndarray::Dimension>(
    array: &Bound<'_, numpy::PyArray<f64, D>>,
) -> PyResult<()> {
    array
        .try_readwrite()
        .map(|a| drop(a.make_nonwriteable()))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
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
        if self.rows == self.capacity {
            // more rows than expected: room for twice as many, the columns moved apart
            let (cols, old) = (self.layout.len(), self.capacity);
            let new = old.saturating_mul(2).max(1);
            self.data.resize(cols.saturating_mul(new), 0.0);
            for j in (1..cols).rev() {
                self.data.copy_within(j * old..j * old + self.rows, j * new);
            }
            self.capacity = new;
        }
        let (capacity, i) = (self.capacity, self.rows);
        for (j, v) in r.iter().enumerate() {
            self.data[j * capacity + i] = *v;
        }
        self.rows += 1;
        Ok(())
    }
}

/// The rows of one run: `columns` (the CLI's CSV header), each column by name
/// (`run["m_theta"]`, a read-only 1-D float64 array), `as_array()` (rows x columns, a
/// read-only view), `loglik` (the last finite log-likelihood) and `failure` (None for a
/// returned run; on the `run` of a `DivergenceError`, why the estimator stopped — its
/// estimates end there, a simulation's truth goes on).
#[pyclass(frozen, module = "tdfilter")]
pub(crate) struct Run {
    pub(crate) columns: Arc<[String]>,
    pub(crate) array: Py<PyArray2<f64>>,
    pub(crate) loglik: f64,
    pub(crate) failure: Option<String>,
}

#[pymethods]
impl Run {
    /// The column names, in the CLI's order.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.to_vec()
    }

    /// The final value of the `loglik` column: the log-likelihood ratio of the record
    /// against no signal (model.md §9), the CLI's convention for the column — not
    /// `FitResult.llf`, which is the samples' absolute predictive log-density.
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

    /// Every column as one array.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     Read-only, shape ``(rows, columns)``, a view (no copy).
    ///
    /// Examples
    /// --------
    /// >>> run = Scenario.load("examples/consistent-h1.toml").simulate()
    /// >>> run.as_array().shape == (len(run), len(run.columns))
    /// True
    fn as_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.array.bind(py).getattr("T")
    }

    /// The column names (as a ``pandas.DataFrame``'s: ``len(run)`` is the rows, iterating
    /// a run gives its column names, ``name in run`` asks for a column).
    ///
    /// Returns
    /// -------
    /// list of str
    ///
    /// Examples
    /// --------
    /// >>> run = Scenario.load("examples/consistent-h1.toml").simulate()
    /// >>> run.keys()[:2], "m_theta" in run
    /// (['t', 'x1'], True)
    fn keys(&self) -> Vec<String> {
        self.columns.to_vec()
    }

    /// Whether `name` is a column (anything else is not).
    fn __contains__(&self, name: &Bound<'_, PyAny>) -> bool {
        name.extract::<String>()
            .is_ok_and(|n| self.columns.contains(&n))
    }

    /// The column names, in order.
    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        PyList::new(py, self.columns.iter())?
            .try_iter()
            .map(Bound::into_any)
    }

    /// `numpy.asarray(run)`: the (rows, columns) array of [`Run::as_array`] (a copy when a
    /// `dtype` other than float64 is asked for, or `copy=True`).
    #[pyo3(signature = (dtype=None, copy=None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<&Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let a = self.as_array(py)?;
        match (dtype, copy) {
            (Some(d), _) => a.call_method1("astype", (d,)),
            (None, Some(true)) => a.call_method0("copy"),
            _ => Ok(a),
        }
    }

    /// The run as a ``pandas.DataFrame`` (needs pandas).
    ///
    /// Returns
    /// -------
    /// pandas.DataFrame
    ///     Indexed by ``t``, every other column a float64 column.
    ///
    /// Raises
    /// ------
    /// ImportError
    ///     Without pandas.
    ///
    /// Examples
    /// --------
    /// >>> df = Scenario.load("examples/consistent-h1.toml").simulate().to_pandas()
    /// >>> df.index.name
    /// 't'
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas")?;
        let data = PyDict::new(py);
        for (j, name) in self.columns.iter().enumerate() {
            data.set_item(name, self.array.bind(py).get_item(j)?)?;
        }
        let frame = pd.call_method1("DataFrame", (data,))?;
        if self.columns.iter().any(|c| c == "t") {
            frame.call_method1("set_index", ("t",))
        } else {
            Ok(frame)
        }
    }

    /// Equal by value: the same columns, the same numbers bit for bit (NaN equal to NaN),
    /// the same log-likelihood and failure.
    fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        let Ok(other) = other.cast::<Run>() else {
            return Ok(false);
        };
        let other = other.get();
        let bits = |a: &Py<PyArray2<f64>>| -> Vec<u64> {
            a.bind(py)
                .readonly()
                .as_array()
                .iter()
                .map(|v| v.to_bits())
                .collect()
        };
        Ok(self.columns == other.columns
            && self.loglik.to_bits() == other.loglik.to_bits()
            && self.failure == other.failure
            && self.array.bind(py).shape() == other.array.bind(py).shape()
            && bits(&self.array) == bits(&other.array))
    }

    /// Pickled as its columns, numbers, log-likelihood and failure.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (Vec<String>, Bound<'py, PyAny>, f64, Option<String>),
    )> {
        let f = py
            .import("tdfilter._tdfilter")?
            .getattr("_run_from_state")?;
        Ok((
            f,
            (
                self.columns.to_vec(),
                self.array.bind(py).call_method0("copy")?,
                self.loglik,
                self.failure.clone(),
            ),
        ))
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

/// A [`Run`] from its pickled state (`Run.__reduce__`).
#[pyfunction]
pub(crate) fn _run_from_state(
    py: Python<'_>,
    columns: Vec<String>,
    array: Bound<'_, PyArray2<f64>>,
    loglik: f64,
    failure: Option<String>,
) -> PyResult<Run> {
    if array.shape()[0] != columns.len() {
        return Err(PyValueError::new_err(format!(
            "a run of {} columns with {} named",
            array.shape()[0],
            columns.len()
        )));
    }
    let array = array.call_method0("copy")?.cast_into::<PyArray2<f64>>()?;
    read_only(&array)?;
    let _ = py;
    Ok(Run {
        columns: columns.into(),
        array: array.unbind(),
        loglik,
        failure,
    })
}
