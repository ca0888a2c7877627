//! The fitted scenario (model.md §9, "The fitted model"): the user's scenario with every
//! value a fit found written in place — the delays, each constant, the estimator — and the
//! fit's uncertainty beside them in a `[fit]` table, so that `filter`, `forecast`,
//! `simulate` and `fit` run on it as on any scenario (`tdfilter fit --save`, Python's
//! `FitResult.model`). The text is edited, not rewritten: its comments and layout stay.

use crate::error::{Error, Result};
use crate::studies::fit::{FittedConstant, FittedModel};
use toml_edit::{DocumentMut, Item, Table, Value};

/// `text` (a scenario) at the values of `model`, with `report` (the fit's JSON,
/// [`crate::studies::fit::Fitted::to_json`]) summarised as its `[fit]` table:
///
/// * `[model] delay`, `input_delay` and a `[[model.delayed]]` term's `delay`: the delays
///   the fit set (the best candidates; no `delay` where the model has no delayed feedback
///   and none was written);
/// * a parameter fitted as a constant: its `[parameters.NAME] value` (its `intensity`
///   goes: a constant has none), and it leaves `[truth] parameters` (the truth of
///   `simulate` is the fitted model) and the prior's rows and columns of the extended
///   state (`[filter] m0`, `history`, `p0`, `cross_covariance0`);
/// * a noise scale: the numbers of `model.b`, or of `observation.b` and `noise_std`,
///   multiplied by it; an intensity: `[parameters.NAME] intensity`;
/// * `[filter] variant`: the fit's estimator, so the model filters as it was fitted;
/// * `[fit]`: `estimator`, `loglik`, `nobs`, `aic`, `bic`, and `[fit.estimates.NAME]` per
///   estimate (`estimate`, `se`, `lower`, `upper` of its 95 % interval, an open end or a
///   missing standard error left out; a delay's `candidate`, the value its key holds).
///
/// A `[fit]` table already there is replaced.
pub fn fitted_scenario(
    text: &str,
    model: &FittedModel,
    report: &serde_json::Value,
) -> Result<String> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| Error::Parse {
            message: e.to_string().trim_end().to_owned(),
        })?;
    let root = doc.as_table_mut();
    if let Some(h) = model.delay {
        let state = table(root, "model")?;
        // a model without delayed feedback (no `delay`, no `a_delay`) reads no delay
        if state.contains_key("delay") || state.contains_key("a_delay") {
            set(state, "delay", h);
        }
    }
    if let Some(tau) = model.input_delay {
        set(table(root, "model")?, "input_delay", tau);
    }
    for &(i, h) in &model.further_delays {
        let term = table(root, "model")?
            .get_mut("delayed")
            .and_then(Item::as_array_of_tables_mut)
            .and_then(|terms| terms.get_mut(i))
            .ok_or_else(|| Error::Invalid {
                what: format!("model.delayed[{i}]"),
                message: "the fitted further delay has no [[model.delayed]] table to go in".into(),
            })?;
        set(term, "delay", h);
    }
    for (constant, v) in &model.constants {
        match constant {
            FittedConstant::Parameter(name) => {
                let section = table(table(root, "parameters")?, name)?;
                section.remove("intensity");
                set(section, "value", *v);
                if let Some(truth) = root.get_mut("truth").and_then(Item::as_table_like_mut)
                    && let Some(p) = truth
                        .get_mut("parameters")
                        .and_then(Item::as_table_like_mut)
                {
                    p.remove(name);
                }
            }
            FittedConstant::ModelNoise => scale(table(root, "model")?, &["b"], *v),
            FittedConstant::ObservationNoise => {
                scale(table(root, "observation")?, &["b", "noise_std"], *v);
            }
            FittedConstant::Intensity(name) => {
                set(table(table(root, "parameters")?, name)?, "intensity", *v);
            }
        }
    }
    let filter = table(root, "filter")?;
    let mut leaving = model.leaving.clone();
    leaving.sort_unstable();
    for &i in leaving.iter().rev() {
        for key in ["m0", "history"] {
            if let Some(a) = filter.get_mut(key).and_then(Item::as_array_mut) {
                remove(a, i);
            }
        }
        for key in ["p0", "cross_covariance0"] {
            if let Some(rows) = filter.get_mut(key).and_then(Item::as_array_mut) {
                remove(rows, i);
                for row in rows.iter_mut() {
                    if let Value::Array(r) = row {
                        remove(r, i);
                    }
                }
            }
        }
    }
    filter.insert("variant", toml_edit::value(model.estimator.name()));
    root.remove("fit");
    root.insert("fit", Item::Table(fit_table(report)));
    Ok(doc.to_string())
}

/// The table `key` of `parent`, made (implicit: no header of its own) where missing; an
/// error where `key` is something else.
fn table<'a>(parent: &'a mut Table, key: &str) -> Result<&'a mut Table> {
    let item = parent.entry(key).or_insert_with(|| {
        let mut t = Table::new();
        t.set_implicit(true);
        Item::Table(t)
    });
    // an inline table (`parameters = { a = { value = 1 } }`) as a table of its own
    if let Item::Value(Value::InlineTable(inline)) = item {
        *item = Item::Table(std::mem::take(inline).into_table());
    }
    item.as_table_mut().ok_or_else(|| Error::Invalid {
        what: key.into(),
        message: "expected a table".into(),
    })
}

/// `key = v` in `t`, keeping the layout around an old value.
fn set(t: &mut Table, key: &str, v: f64) {
    match t.get_mut(key).and_then(Item::as_value_mut) {
        Some(old) => replace_number(old, v),
        None => {
            t.insert(key, toml_edit::value(v));
        }
    }
}

/// `v` in place of the value `old`, its surrounding whitespace and comments kept.
fn replace_number(old: &mut Value, v: f64) {
    let decor = old.decor().clone();
    *old = Value::from(v);
    *old.decor_mut() = decor;
}

/// Every number of the arrays (of numbers, or of rows of them) `keys` of `t` times `s`;
/// a name stays (a common scale is refused where there is one).
fn scale(t: &mut Table, keys: &[&str], s: f64) {
    fn walk(v: &mut Value, s: f64) {
        match v {
            Value::Array(a) => a.iter_mut().for_each(|e| walk(e, s)),
            Value::Float(f) => {
                let x = *f.value() * s;
                replace_number(v, x);
            }
            Value::Integer(i) => {
                let x = *i.value() as f64 * s;
                replace_number(v, x);
            }
            _ => {}
        }
    }
    for key in keys {
        if let Some(v) = t.get_mut(key).and_then(Item::as_value_mut) {
            walk(v, s);
        }
    }
}

/// Entry `i` of `a` removed, if it has one.
fn remove(a: &mut toml_edit::Array, i: usize) {
    if i < a.len() {
        a.remove(i);
    }
}

/// The `[fit]` table of a fit's JSON report: its figures and each estimate's uncertainty.
fn fit_table(report: &serde_json::Value) -> Table {
    let mut t = Table::new();
    t.decor_mut().set_prefix(
        "\n# What `tdfilter fit --save` found (model.md §9, \"The fitted model\"): the values\n\
         # above are its estimates; this table keeps their uncertainty. No command reads it.\n",
    );
    if let Some(e) = report.get("estimator").and_then(|v| v.as_str()) {
        t.insert("estimator", toml_edit::value(e));
    }
    for key in ["loglik", "aic", "bic"] {
        if let Some(v) = report.get(key).and_then(serde_json::Value::as_f64) {
            t.insert(key, toml_edit::value(v));
        }
    }
    if let Some(n) = report.get("nobs").and_then(serde_json::Value::as_i64) {
        t.insert("nobs", toml_edit::value(n));
    }
    let estimate = |e: &serde_json::Value, candidate: Option<f64>| {
        let mut q = Table::new();
        let number = |key: &str| e.get(key).and_then(serde_json::Value::as_f64);
        if let Some(v) = number("estimate") {
            q.insert("estimate", toml_edit::value(v));
        }
        if let Some(c) = candidate {
            q.insert("candidate", toml_edit::value(c));
        }
        if let Some(v) = number("se") {
            q.insert("se", toml_edit::value(v));
        }
        let ci = e.get("ci95").and_then(serde_json::Value::as_array);
        for (i, key) in ["lower", "upper"].into_iter().enumerate() {
            if let Some(v) = ci
                .and_then(|c| c.get(i))
                .and_then(serde_json::Value::as_f64)
            {
                q.insert(key, toml_edit::value(v));
            }
        }
        q
    };
    let mut estimates = Table::new();
    estimates.set_implicit(true);
    if let Some(params) = report.get("parameters").and_then(|v| v.as_object()) {
        for (name, p) in params {
            estimates.insert(name, Item::Table(estimate(p, None)));
        }
    }
    // `delay` is the first profiled delay's (the JSON's `profiled`: `input_delay` where τ
    // alone was, `delay2` where h2 alone was); a joint profile's second has its own key
    let profiled: Vec<&str> = report
        .get("profiled")
        .and_then(|v| v.as_str())
        .map_or(vec!["delay"], |p| p.split(',').collect());
    for (i, column) in profiled.iter().enumerate() {
        let key = if i == 0 { "delay" } else { column };
        if let Some(d) = report.get(key).filter(|d| d.is_object()) {
            let candidate = d
                .get("grid_best")
                .and_then(|g| g.get("delay"))
                .and_then(serde_json::Value::as_f64);
            estimates.insert(column, Item::Table(estimate(d, candidate)));
        }
    }
    t.insert("estimates", Item::Table(estimates));
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimators::Estimator;
    use crate::io::scenario::Scenario;

    /// A parameter the filter estimated online, fitted as a constant, leaves the extended
    /// state: its rows and columns of the prior go, its truth too, and the saved scenario
    /// validates with it as a constant; a noise scale multiplies its matrix's numbers.
    #[test]
    fn a_fitted_parameter_leaves_the_extended_state_of_the_saved_scenario() {
        let text = include_str!("../../../../examples/delayed-feedback.toml");
        let model = FittedModel {
            estimator: Estimator::Ekf,
            delay: Some(1.4),
            input_delay: None,
            further_delays: vec![],
            constants: vec![
                (FittedConstant::Parameter("theta".into()), -0.9),
                (FittedConstant::ModelNoise, 2.0),
            ],
            leaving: vec![1],
        };
        let report = serde_json::json!({
            "estimator": "ekf", "loglik": 1.5, "nobs": 10,
            "parameters": {"theta": {"estimate": -0.9, "se": 0.1, "ci95": [-1.1, -0.7]}},
            "delay": {"estimate": 1.41, "ci95": [1.3, null], "grid_best": {"delay": 1.4}},
        });
        let saved = fitted_scenario(text, &model, &report).unwrap();
        let s = Scenario::from_toml(&saved).unwrap();
        let v = s.validate().unwrap();
        assert_eq!(s.model.delay, Some(1.4));
        assert_eq!(s.system().values.get("theta"), Some(&-0.9));
        assert_eq!(s.parameters["theta"].intensity, None);
        assert_eq!(s.filter.m0, Some(vec![0.0]));
        assert_eq!(s.filter.history, Some(vec![0.0]));
        assert_eq!(s.filter.p0, Some(vec![vec![1.0]]));
        assert_eq!(s.filter.cross_covariance0, Some(vec![vec![0.0]]));
        assert_eq!(s.filter.variant, Some(Estimator::Ekf));
        assert!(s.truth.as_ref().unwrap().parameters.is_empty());
        assert_eq!(v.model.parameters.len(), 0);
        assert!(saved.contains("b       = [[1.0]]"), "{saved}");
        let fit = s.fit.as_ref().unwrap();
        let delay = fit["estimates"]["delay"].as_table().unwrap();
        assert_eq!(delay["candidate"].as_float(), Some(1.4));
        assert_eq!(delay["lower"].as_float(), Some(1.3));
        assert!(!delay.contains_key("upper"), "an open end is left out");
        // a second fit's save replaces [fit] (its scale, were it fitted, would be
        // relative to the saved matrix)
        let refit = FittedModel {
            constants: vec![(FittedConstant::Parameter("theta".into()), -0.9)],
            leaving: vec![],
            ..model
        };
        let again = fitted_scenario(&saved, &refit, &report).unwrap();
        assert_eq!(again.matches("[fit]").count(), 1);
        assert_eq!(Scenario::from_toml(&again).unwrap(), s);
    }
}
