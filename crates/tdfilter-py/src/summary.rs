//! `tdfilter.Summary`: a Monte Carlo study's exact partial sums, mergeable and picklable, and
//! `Scenario.compare`, which makes one.

use super::*;

/// A summary's pickled state: the scenario, the study, the run ranges, the exact sums.
pub(crate) type SummaryState = (
    Scenario,
    Vec<String>,
    Vec<(String, usize)>,
    u64,
    Vec<(u64, u64)>,
    Vec<Vec<i64>>,
);

/// What a study is: its estimators, their options and the base seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct StudyConfig {
    pub(crate) estimators: Vec<Estimator>,
    pub(crate) options: EstimatorOptions,
    pub(crate) seed: u64,
}

impl StudyConfig {
    pub(crate) fn study<'a>(
        &self,
        v: &'a Validated,
    ) -> PyResult<tdfilter::studies::compare::Study<'a>> {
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
pub(crate) struct Summary {
    pub(crate) scenario: Scenario,
    pub(crate) config: StudyConfig,
    pub(crate) ranges: Vec<(u64, u64)>,
    pub(crate) partial: tdfilter::studies::compare::Partial,
}

impl Summary {
    pub(crate) fn table(
        &self,
    ) -> PyResult<(Vec<String>, Vec<tdfilter::studies::compare::TableRow>)> {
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

    /// The summary as a tidy ``pandas.DataFrame`` (needs pandas).
    ///
    /// Returns
    /// -------
    /// pandas.DataFrame
    ///     One row per estimator, component, quantity and time: columns ``estimator``,
    ///     ``component``, ``quantity`` (``rmse``, ``final_mean``, ``nees_final``, …),
    ///     ``time`` (the time of an ``rmse_t=T`` column, else NaN) and ``value``.
    ///
    /// Raises
    /// ------
    /// ImportError
    ///     Without pandas.
    ///
    /// Examples
    /// --------
    /// >>> df = Scenario.load("examples/consistent-h1.toml").compare(5).to_pandas()
    /// >>> list(df.columns)
    /// ['estimator', 'component', 'quantity', 'time', 'value']
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let columns = self.columns()?;
        let rows = self.rows(py)?;
        py.import("tdfilter.results")?
            .getattr("_summary_frame")?
            .call1((columns, rows))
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

    /// Write the table as CSV, the file of ``tdfilter compare -o SUMMARY.csv`` (numbers in
    /// shortest round-trip form).
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file to write (created or replaced).
    ///
    /// Raises
    /// ------
    /// RuntimeError
    ///     Where the file cannot be written (the message names it).
    ///
    /// Examples
    /// --------
    /// >>> Scenario.load("examples/consistent-h1.toml").compare(5).to_csv("summary.csv")  # doctest: +SKIP
    fn to_csv(&self, path: std::path::PathBuf) -> PyResult<()> {
        let (header, rows) = self.table()?;
        let written = std::fs::File::create(&path)
            .and_then(|f| {
                tdfilter::io::csv::write_summary(std::io::BufWriter::new(f), &header, &rows)
            })
            .and_then(|mut w| std::io::Write::flush(&mut w));
        written.map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))
    }

    /// Exactly the summary of the union of disjoint run ranges of one study (every
    /// statistic is an exact sum: the split does not change a bit).
    ///
    /// Parameters
    /// ----------
    /// summaries : list of Summary
    ///     Summaries of the same scenario, estimators, options and seed, over run ranges
    ///     that do not overlap.
    ///
    /// Returns
    /// -------
    /// Summary
    ///
    /// Raises
    /// ------
    /// ScenarioError
    ///     No summaries, different studies or overlapping ranges.
    ///
    /// Examples
    /// --------
    /// >>> s = Scenario.load("examples/consistent-h1.toml")
    /// >>> a, b = s.compare(3), s.compare(3, first_run=3)
    /// >>> Summary.merge([a, b]).rows == s.compare(6).rows  # doctest: +SKIP
    /// True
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
pub(crate) fn _summary_from_state(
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

#[pymethods]
impl Scenario {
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
}
