//! A scenario's text: a Python mapping as TOML text (`Scenario.from_dict`), and the
//! scenario as TOML with the overrides written in (`Scenario.to_toml`).

use super::*;

/// The TOML text of a mapping with the tables and keys of the TOML format (the work of
/// `Scenario.from_dict`, which parses it).
pub(crate) fn toml_of_mapping(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<String> {
    // JSON has no NaN or infinity: the key of one, before json_to_toml would name a
    // column of the JSON text
    py.import("tdfilter._records")?
        .getattr("finite_tables")?
        .call1((scenario,))?;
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
    tdfilter::io::scenario::json_to_toml(&json).map_err(scenario_error)
}

#[pymethods]
impl Scenario {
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
}
