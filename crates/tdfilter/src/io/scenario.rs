//! The TOML scenario schema of the CLI and the browser demo, and its validation
//! (feature `scenario`).
//!
//! A scenario is parsed once ([`Scenario::from_toml`]: syntax, missing and unknown
//! keys, types — with line and column) and validated once ([`Scenario::validate`]:
//! shapes, finiteness, `R` positive definite, `P0` positive semi-definite, the delay a
//! whole number of steps); downstream code trusts the [`Validated`] result.
//! See the project README for the format, field by field.

pub use crate::case::{RunConfig, Validated, ValidatedTruth};
use crate::error::{Error, Num, Result};
use crate::estimators::{Estimator, EstimatorSpec};
use crate::model::Truth;
use crate::model::{
    ExtendedModel, LinearDelaySystem, ObservationEquation, ParameterModel, StateEquation, extend,
};
use crate::model::{Grid, InputSignal, Prior, Start, integration_steps};
use nalgebra::DMatrix;
use nalgebra::DVector;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A whole scenario file, as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// `[model]`: the state equation.
    pub model: StateEquation,
    /// `[observation]`: the observation equation.
    pub observation: ObservationEquation,
    /// `[parameters.NAME]`: the filter's model of each unknown parameter.
    #[serde(default)]
    pub parameters: BTreeMap<String, ParameterSection>,
    /// `[truth]`: the simulated truth (used by `simulate` only).
    pub truth: Option<TruthSection>,
    /// `[filter]`: the prior, over the extended state.
    pub filter: FilterSection,
    /// `[run]`: the time grid and the seed.
    pub run: RunSection,
    /// `[input]`: the known input `simulate` drives the model with (model.md §12).
    #[serde(default)]
    pub input: Option<InputSignal>,
    /// `[fit]`: what `fit --save` found, the estimates' uncertainty beside the values it
    /// wrote (model.md §9, "The fitted model"). Kept as written; no command reads it.
    #[serde(default)]
    pub fit: Option<toml::Table>,
}

/// `[parameters.NAME]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSection {
    /// The filter's model `dθ = sqrt(intensity) dW3` of a parameter in the extended
    /// state; default 1 (the paper).
    pub intensity: Option<f64>,
    /// A known value: the name is that constant wherever it stands (not in the extended
    /// state); `fit --fit NAME` starts there. Needed for a name outside `model.a0` and
    /// `model.a_delay` (model.md §3, "Names").
    pub value: Option<f64>,
}

/// `[truth]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthSection {
    /// `x(t0)`, length `n`.
    pub x0: Vec<f64>,
    /// The initial function `φ(s)` on `[t0-h, t0)` (constant), length `n`.
    pub history: Vec<f64>,
    /// The true value of every parameter, by name.
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// `"constant"` (default) or `"wiener"`.
    #[serde(default)]
    pub parameter_model: ParameterModel,
}

/// `[filter]`, all over the extended state `z = [x, θ]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterSection {
    /// The law of the initial data (default `"constant"`, model.md §2 "The start").
    #[serde(default)]
    pub start: Start,
    /// `m(t0)`, length `N`. Not given with `start = "stationary"` (the stationary mean
    /// replaces it; so do its law's for `p0`, `history` and `cross_covariance0`, each
    /// refused there), and may be left out with `"diffuse"` when the extended state
    /// holds no parameter.
    pub m0: Option<Vec<f64>>,
    /// Prior mean `m(s)` on `[t0-h, t0)`, length `N` (default `m0`).
    pub history: Option<Vec<f64>>,
    /// `P(t0)`, `N x N`, symmetric positive semi-definite; left out like `m0` (identity;
    /// refused with `"diffuse"` when the extended state holds no parameter: not read).
    pub p0: Option<Vec<Vec<f64>>>,
    /// `P(s, s-h)` for `s ∈ [t0, t0+h]`, `N x N` (default `p0`): read by the Theorem 1
    /// filters only (refused with `"diffuse"`, the ekf's start).
    pub cross_covariance0: Option<Vec<Vec<f64>>>,
    /// The estimator (default `"paper"`; `fit`'s default is chosen by
    /// `studies::fit::fit_spec` when none is named): any name of
    /// [`Estimator`]'s table.
    #[serde(default)]
    pub variant: Option<Estimator>,
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Initial time (default 0).
    #[serde(default)]
    pub t0: f64,
    /// Length of the run, `T - t0`: needed where a run's length is (a simulation, the
    /// page); `filter`, `fit` and `forecast` take it from the record.
    #[serde(default)]
    pub horizon: Option<f64>,
    /// The step.
    pub dt: f64,
    /// Seed of the simulation (default 0).
    #[serde(default)]
    pub seed: u64,
    /// The most memory one estimator may take, in bytes (default 4 GiB).
    #[serde(default)]
    pub max_memory: Option<u64>,
    /// Integration steps per sample interval, a number or `"auto"` (the default: chosen by
    /// accuracy), for point samples (model.md §4, "The integration grid").
    #[serde(default)]
    pub substeps: Option<Substeps>,
}

/// `[run] substeps`: a number of integration steps per sample, or `"auto"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Substeps {
    /// That many.
    Count(u64),
    /// `"auto"`: chosen by accuracy ([`crate::model::integration_steps`]).
    Word(String),
}

impl Substeps {
    /// The number given, `None` for `"auto"`; any other word is refused.
    fn given(setting: Option<&Self>) -> Result<Option<usize>> {
        match setting {
            None => Ok(None),
            Some(Substeps::Word(w)) if w == "auto" => Ok(None),
            Some(Substeps::Word(w)) => Err(Error::Invalid {
                what: "run.substeps".into(),
                message: format!("`{w}`: expected a number of steps or \"auto\""),
            }),
            Some(Substeps::Count(n)) => Ok(Some(usize::try_from(*n).unwrap_or(usize::MAX))),
        }
    }
}

fn matrix(what: &str, rows: &[Vec<f64>], n: usize, m: usize) -> Result<DMatrix<f64>> {
    crate::validate::rows(what, rows, n, m)?;
    Ok(DMatrix::from_fn(n, m, |i, j| rows[i][j]))
}

fn length(what: &str, v: &[f64], n: usize) -> Result<Vec<f64>> {
    if v.len() != n {
        return Err(Error::Length {
            what: what.into(),
            expected: n,
            found: v.len(),
        });
    }
    crate::validate::finite(what, v, n)?;
    Ok(v.to_vec())
}

fn finite_scalar(what: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::NonFinite {
            what: what.into(),
            index: String::new(),
            value: v,
        })
    }
}

/// A scenario written as JSON (the tables and keys of the TOML format: a Python dict, a
/// JavaScript object) as TOML text, for [`Scenario::from_toml`] — one parser and one set
/// of messages for both, and text that pickles. `null` has no TOML form and is refused.
///
/// ```
/// use tdfilter::io::scenario::{Scenario, json_to_toml};
/// let text = json_to_toml(r#"{"run": {"dt": 0.01, "horizon": 1.0}, "model": {"delay": 0.5}}"#)?;
/// assert!(text.contains("[run]"));
/// assert!(Scenario::from_toml(&text).is_err()); // [observation] and [filter] are missing
/// # Ok::<(), tdfilter::Error>(())
/// ```
pub fn json_to_toml(json: &str) -> Result<String> {
    let parse = |message: String| Error::Parse { message };
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| parse(format!("the scenario as JSON: {e}")))?;
    let table: toml::Table = serde_json::from_value(value)
        .map_err(|e| parse(format!("the scenario has no TOML form: {e}")))?;
    toml::to_string(&table).map_err(|e| parse(format!("the scenario has no TOML form: {e}")))
}

/// The key path (`run.horizn`, `model.a[0][1]`, `filter`) at byte `at` of TOML text
/// written as [`json_to_toml`] writes it: the table header above it, the key of its line,
/// and the index within the key's array. Empty at the top level.
fn key_path(text: &str, at: usize) -> String {
    let unquote = |k: &str| k.trim().trim_matches('"').to_owned();
    let (mut header, mut key, mut key_start) = (String::new(), None::<String>, 0);
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        if offset > at {
            break;
        }
        let trimmed = line.trim();
        if trimmed.starts_with('[') && !trimmed.starts_with("[[") && trimmed.ends_with(']') {
            let inner = trimmed.trim_start_matches('[').trim_end_matches(']');
            header = inner.split('.').map(unquote).collect::<Vec<_>>().join(".");
            key = None;
        } else if let Some(eq) = line.find('=').filter(|_| !trimmed.starts_with('#')) {
            key = Some(unquote(&line[..eq]));
            key_start = offset + eq + 1;
        }
        offset += line.len();
    }
    let mut path = header;
    if let Some(key) = key {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(&key);
        // the index of the element at `at` within the key's (inline) array
        let mut indices: Vec<usize> = Vec::new();
        let mut in_string = false;
        for c in text.get(key_start..at).unwrap_or("").chars() {
            match c {
                '"' => in_string = !in_string,
                _ if in_string => {}
                '[' => indices.push(0),
                ']' => {
                    indices.pop();
                }
                ',' => {
                    if let Some(last) = indices.last_mut() {
                        *last += 1;
                    }
                }
                _ => {}
            }
        }
        for i in indices {
            path.push_str(&format!("[{i}]"));
        }
    }
    path
}

impl Scenario {
    /// Parse a scenario from TOML text the user did not write (a Python mapping, a
    /// JavaScript object, through [`json_to_toml`]): the same as [`Scenario::from_toml`],
    /// but an error names the key path (`run.horizn: unknown field ...`, `model.a[0][1]:
    /// invalid type ...`, `observation: missing field ...`) instead of a line of the text.
    ///
    /// ```
    /// use tdfilter::io::scenario::{Scenario, json_to_toml};
    /// let text = json_to_toml(r#"{"model": {"a": [[-1.0]], "b": [[1.0]]},
    ///     "observation": {"a": [[1.0]], "b": [[1.0]]}, "filter": {"m0": [0.0], "p0": [[1.0]]},
    ///     "run": {"dt": 0.1, "horizn": 1.0}}"#)?;
    /// let message = Scenario::from_generated_toml(&text).unwrap_err().to_string();
    /// assert!(message.contains("run.horizn: unknown field `horizn`"), "{message}");
    /// assert!(!message.contains("line"), "{message}");
    /// # Ok::<(), tdfilter::Error>(())
    /// ```
    pub fn from_generated_toml(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| {
            // a field missing at the top level has an empty span
            let path = e
                .span()
                .filter(|s| s.end > s.start)
                .map(|s| key_path(text, s.start))
                .unwrap_or_default();
            let message = e.message().trim_end();
            Error::Parse {
                message: if path.is_empty() {
                    format!("the scenario: {message}")
                } else {
                    format!("{path}: {message}")
                },
            }
        })
    }
}

impl Scenario {
    /// Parse a scenario; syntax, type, missing and unknown keys are errors with line and column.
    pub fn from_toml(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| Error::Parse {
            message: e.to_string().trim_end().to_owned(),
        })
    }

    /// The user's linear delay system the scenario writes (`[model]`, `[observation]`, the
    /// parameters' intensities), not yet validated: [`extend`] does that.
    pub fn system(&self) -> LinearDelaySystem {
        LinearDelaySystem {
            state: self.model.clone(),
            observation: self.observation.clone(),
            // a section with a value names a constant, which has no intensity (validate
            // refuses both together)
            intensities: self
                .parameters
                .iter()
                .filter(|(_, v)| v.value.is_none())
                .map(|(k, v)| (k.clone(), v.intensity.unwrap_or(1.0)))
                .collect(),
            values: self
                .parameters
                .iter()
                .filter_map(|(k, v)| v.value.map(|x| (k.clone(), x)))
                .collect(),
            sample_dt: Some(self.run.dt),
            substeps: 1,
        }
    }

    /// Validate everything once and build the extended model.
    pub fn validate(&self) -> Result<Validated> {
        for (name, p) in &self.parameters {
            if p.value.is_some() && p.intensity.is_some() {
                return Err(Error::Invalid {
                    what: format!("parameters.{name}"),
                    message: "a value makes it a known constant, which has no intensity: give one or the other".into(),
                });
            }
        }
        let mut system = self.system();
        let mut model = extend(&system)?;

        let r = &self.run;
        let t0 = finite_scalar("run.t0", r.t0)?;
        for (what, v) in [("run.dt", Some(r.dt)), ("run.horizon", r.horizon)] {
            let Some(v) = v else { continue };
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::NotPositive {
                    what: what.into(),
                    value: v,
                });
            }
        }

        let big_n = model.dim();
        let f = &self.filter;
        let named = |what: &'static str| {
            move |e: Error| match e {
                Error::NonFinite { index, value, .. } => Error::NonFinite {
                    what: what.into(),
                    index,
                    value,
                },
                Error::NotPositiveSemiDefinite { reason, .. } => Error::NotPositiveSemiDefinite {
                    what: what.into(),
                    reason,
                },
                other => other,
            }
        };
        let optional = match f.start {
            Start::Stationary => true,
            Start::Diffuse => model.parameters.is_empty(),
            _ => false,
        };
        // a number the start does not read is refused, not ignored (model.md §2, "The start")
        let given = [
            ("filter.m0", f.m0.is_some()),
            ("filter.p0", f.p0.is_some()),
            ("filter.history", f.history.is_some()),
            ("filter.cross_covariance0", f.cross_covariance0.is_some()),
        ];
        let unread = |what: &str| match f.start {
            Start::Stationary => Some(
                "the stationary start replaces m0, p0, the history and the cross-covariance by the stationary law of the model (model.md §2): leave it out",
            ),
            Start::Diffuse if what == "filter.cross_covariance0" => Some(
                "the diffuse start is the ekf's, which does not read the cross-covariance (the Theorem 1 filters do, from the constant or the independent start): leave it out",
            ),
            Start::Diffuse if what == "filter.p0" && model.parameters.is_empty() => Some(
                "the diffuse start replaces the block of x in p0 by a flat prior, and the extended state holds no parameter: p0 is not read; leave it out",
            ),
            _ => None,
        };
        if let Some((what, message)) = given
            .iter()
            .filter(|(_, given)| *given)
            .find_map(|(what, _)| unread(what).map(|m| (what, m)))
        {
            return Err(Error::Invalid {
                what: (*what).into(),
                message: message.into(),
            });
        }
        let required = |what: &str| Error::Invalid {
            what: what.into(),
            message: format!(
                "missing: the start `{}` needs it{}",
                f.start,
                if f.start == Start::Diffuse {
                    " for the parameters in the extended state"
                } else {
                    ""
                }
            ),
        };
        let identity: Vec<Vec<f64>> = (0..big_n)
            .map(|i| (0..big_n).map(|j| f64::from(u8::from(i == j))).collect())
            .collect();
        let p0_rows = match (&f.p0, optional) {
            (Some(p), _) => p.clone(),
            (None, true) => identity,
            (None, false) => return Err(required("filter.p0")),
        };
        let m0_values = match (&f.m0, optional) {
            (Some(m), _) => m.clone(),
            (None, true) => vec![0.0; big_n],
            (None, false) => return Err(required("filter.m0")),
        };
        let p0 = matrix("filter.p0", &p0_rows, big_n, big_n)?;
        // the independent start's default: no covariance between x(t0) and the initial function
        let zeros = vec![vec![0.0; big_n]; big_n];
        let rtd = matrix(
            "filter.cross_covariance0",
            f.cross_covariance0
                .as_ref()
                .unwrap_or(if f.start == Start::Independent {
                    &zeros
                } else {
                    &p0_rows
                }),
            big_n,
            big_n,
        )?;
        let m0 = DVector::from_vec(length("filter.m0", &m0_values, big_n)?);
        let m_hist = DVector::from_vec(length(
            "filter.history",
            f.history.as_ref().unwrap_or(&m0_values),
            big_n,
        )?);
        let prior = Prior::gaussian(m0, p0)
            .map_err(named("filter.p0"))?
            .history(m_hist)
            .map_err(named("filter.history"))?
            .cross_covariance(rtd)
            .map_err(named("filter.cross_covariance0"))?
            .with_start(f.start);

        // the integration grid under the record's (model.md §4): resolved once, at the
        // scenario's values, so that a fit's likelihood is one function of its constants
        let substeps =
            integration_steps(&model, &prior, r.dt, Substeps::given(r.substeps.as_ref())?)?;
        if substeps != model.substeps {
            system.substeps = substeps;
            model = extend(&system)?;
        }
        let delays = model
            .delays
            .steps(r.dt / substeps as f64)
            .map_err(|e| match e {
                Error::NotPositive { value, .. } => Error::NotPositive {
                    what: "model.delay".into(),
                    value,
                },
                other => other,
            })?;
        // every further state delay a whole number of steps, named where it stands
        for (i, term) in model.extra_delays.iter().enumerate() {
            crate::model::delay_steps(term.delay, r.dt / substeps as f64).map_err(|e| {
                Error::Invalid {
                    what: format!("model.delayed[{i}].delay"),
                    message: e.to_string(),
                }
            })?;
        }
        let steps = match r.horizon {
            None => None,
            Some(horizon) => {
                let steps = (horizon / r.dt).round();
                if !(1.0..=1e12).contains(&steps) {
                    return Err(Error::Invalid {
                        what: "run.horizon".into(),
                        message: format!(
                            "horizon / dt = {} steps: expected between 1 and 1e12",
                            Num(steps)
                        ),
                    });
                }
                Some(steps as usize)
            }
        };
        let run = RunConfig {
            t0,
            dt: r.dt,
            steps,
            delays,
            substeps,
            seed: r.seed,
            grid: Grid::new(t0, r.dt)?,
            max_memory: r.max_memory.unwrap_or(EstimatorSpec::DEFAULT_MAX_MEMORY),
        };
        run.grid.check_resolution(t0 + r.horizon.unwrap_or(0.0))?;

        let truth = self
            .truth
            .as_ref()
            .map(|t| validate_truth(t, &model, &system))
            .transpose()?;
        match (&model.input, &self.input) {
            (None, Some(_)) => {
                return Err(Error::Invalid {
                    what: "input".into(),
                    message: "an [input] for a model without an input term (bu, bu_delay or du, model.md §12)".into(),
                });
            }
            (Some(_), Some(signal)) => {
                // every field, checked once here for the run's rows (without a horizon,
                // when a simulation asks for them)
                if let Some(steps) = run.steps {
                    signal.check(&run.grid, steps + 1)?;
                }
            }
            _ => {}
        }
        Ok(Validated {
            system,
            model,
            prior,
            estimator: f.variant.unwrap_or_default(),
            estimator_named: f.variant.is_some(),
            truth,
            run,
            input: self.input.clone(),
        })
    }
}

fn validate_truth(
    t: &TruthSection,
    model: &ExtendedModel,
    system: &LinearDelaySystem,
) -> Result<ValidatedTruth> {
    let n = model.n;
    let mut z0 = length("truth.x0", &t.x0, n)?;
    let mut z_hist = length("truth.history", &t.history, n)?;
    // constants given another true value: the truth's own model
    let mut truth_system = system.clone();
    let mut own_model = false;
    for (name, &v) in &t.parameters {
        if let Some(value) = truth_system.values.get_mut(name) {
            let v = finite_scalar(&format!("truth.parameters.{name}"), v)?;
            own_model |= *value != v;
            *value = v;
        }
    }
    let truth_model = if own_model {
        Some(extend(&truth_system)?)
    } else {
        None
    };
    for name in t.parameters.keys() {
        if !model.parameters.contains(name) && !system.values.contains_key(name) {
            return Err(Error::UnusedParameter {
                what: "truth.parameters".into(),
                name: name.clone(),
                known: crate::model::known_list(&model.parameters),
            });
        }
    }
    let mut parameters = Vec::new();
    for name in &model.parameters {
        let v = t
            .parameters
            .get(name)
            .copied()
            .ok_or_else(|| Error::MissingParameter {
                what: "truth.parameters".into(),
                name: name.clone(),
            })?;
        let v = finite_scalar(&format!("truth.parameters.{name}"), v)?;
        parameters.push(v);
        z0.push(v);
        z_hist.push(v);
    }
    let parameter_model = t.parameter_model;
    let noise_rows = model.noise_rows(parameter_model);
    Ok(ValidatedTruth {
        truth: Truth::new(DVector::from_vec(z0), DVector::from_vec(z_hist), noise_rows)?,
        parameters,
        parameter_model,
        model: truth_model,
    })
}
