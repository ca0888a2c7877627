//! What a fit may fit: the constants of a model (`FittedConstant`), the list of them, and the
//! estimator a fit runs (docs/identification.md, "Which estimator").

use super::*;

/// A quantity estimated as a constant by maximum likelihood (`--fit NAME`).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum FittedConstant {
    /// An unknown parameter of the scenario, taken out of the extended state.
    Parameter(String),
    /// A scale `s` of `model.b` (`b -> s b`), `"model.b"`.
    ModelNoise,
    /// A scale of `observation.b`, `"observation.b"`.
    ObservationNoise,
    /// The intensity of a parameter's model in the filter, `"NAME.intensity"`.
    Intensity(String),
}

impl std::str::FromStr for FittedConstant {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "model.b" => Self::ModelNoise,
            "observation.b" => Self::ObservationNoise,
            _ => match s.strip_suffix(".intensity") {
                Some(name) => Self::Intensity(name.to_owned()),
                None => Self::Parameter(s.to_owned()),
            },
        })
    }
}

impl std::fmt::Display for FittedConstant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Parameter(n) => f.write_str(n),
            Self::ModelNoise => f.write_str("model.b"),
            Self::ObservationNoise => f.write_str("observation.b"),
            Self::Intensity(n) => write!(f, "{n}.intensity"),
        }
    }
}

/// What `--fit` can name for `system` whose extended state holds `parameters`: each name
/// (with where it stands), the noise scales, each parameter's intensity — one line each,
/// as `tdfilter fit --list` prints them.
pub fn fittable(system: &LinearDelaySystem) -> Result<Vec<(String, String)>> {
    let parameters = extend(system)?.parameters;
    let mut out = Vec::new();
    for (name, role) in system.names() {
        let places = system.places(&name).join(", ");
        let what = match role {
            NameRole::Parameter if parameters.contains(&name) => format!(
                "a parameter of the extended state (in {places}): estimated online unless fitted as a constant"
            ),
            NameRole::Parameter => format!("a constant in {places} (it has a value)"),
            NameRole::Coefficient => {
                format!("a constant coefficient in {places}: fitted by maximum likelihood")
            }
            NameRole::NoiseFactor => format!(
                "a noise factor entry in {places} (fitted on the log scale: its sign is not identified)"
            ),
        };
        out.push((name, what));
    }
    fn has_name<'a>(mut entries: impl Iterator<Item = &'a Entry>) -> bool {
        entries.any(|e| matches!(e, Entry::Unknown(_)))
    }
    if !has_name(system.state.b.iter().flatten()) {
        out.push((
            "model.b".into(),
            "a common scale s of the state noise factor (b -> s b): a multiplier, not the noise"
                .into(),
        ));
    }
    let obs = &system.observation;
    if !has_name(obs.b.iter().flatten().chain(&obs.noise_std)) {
        out.push(("observation.b".into(), "a common scale s of the observation noise (b -> s b, noise_std -> s noise_std): a multiplier, not the noise".into()));
    }
    for p in &parameters {
        out.push((
            format!("{p}.intensity"),
            format!("the intensity q of {p}'s model dθ = sqrt(q) dW3 in the filter"),
        ));
    }
    Ok(out)
}

/// The estimator `fit` runs (docs/identification.md, "Which estimator"): `spec` where an
/// estimator was named (`--estimator`, `estimator=`, or the scenario's `[filter] variant`:
/// `named`), else the `ekf` where its likelihood is the exact one — the model linear in
/// the state once `constants` are fitted, nothing left to estimate online (model.md §8) —
/// and its memory at the longest state delay it will run with, `longest`, fits
/// `spec.max_memory` (its augmented covariance grows with the square of the delay); else
/// `spec`, whose likelihood [`Problem::report`] then warns is approximate.
pub fn fit_spec(
    spec: EstimatorSpec,
    named: bool,
    system: &LinearDelaySystem,
    constants: &[FittedConstant],
    dt: f64,
    longest: f64,
) -> Result<EstimatorSpec> {
    if named || spec.estimator == Estimator::Ekf {
        return Ok(spec);
    }
    let ext = extend(system)?;
    if !online_parameters(&ext.parameters, constants).is_empty() {
        return Ok(spec);
    }
    let ekf = EstimatorSpec {
        estimator: Estimator::Ekf,
        ..spec
    };
    let d = crate::model::delay_steps(longest.max(system.state_delay()?), dt).unwrap_or(usize::MAX);
    let bytes = ekf.memory_bytes(ext.dim(), ext.obs_dim(), d, ext.delayed_components());
    Ok(if bytes <= u128::from(spec.max_memory) {
        ekf
    } else {
        spec
    })
}

/// The parameters of the extended state that `constants` leave in it: estimated online.
pub(super) fn online_parameters<'a>(
    parameters: &'a [String],
    constants: &[FittedConstant],
) -> Vec<&'a str> {
    parameters
        .iter()
        .filter(|p| !constants.contains(&FittedConstant::Parameter((*p).clone())))
        .map(String::as_str)
        .collect()
}

pub(super) fn fittable_list(system: &LinearDelaySystem) -> String {
    match fittable(system) {
        Ok(list) => list
            .into_iter()
            .map(|(n, _)| n)
            .collect::<Vec<_>>()
            .join(", "),
        Err(_) => "(the system does not extend)".into(),
    }
}
