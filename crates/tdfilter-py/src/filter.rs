//! `simulate` and `filter`: one estimator over a simulated record or a given one, into a
//! [`Run`].

use super::*;

impl Scenario {
    /// The work of `Scenario.simulate`: a simulation and one estimator on its record.
    pub(crate) fn simulated_run(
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

    /// The work of `Scenario.filter`: one estimator on the record `t`, `y` (`u`), reusing
    /// the estimator of the last call that asked for the same one ([`crate::reused::Reused`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn filtered_run(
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
                let estimator =
                    reused.estimator(spec, grid, &v.prior, || v.estimator_on(spec, grid))?;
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
}
