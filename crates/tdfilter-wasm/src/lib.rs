//! The wasm-bindgen adapter of `tdfilter` for the browser demo.
//!
//! One call, [`run_scenario`], takes a scenario in the CLI's TOML schema, simulates it and
//! runs the requested filter variants on the same observations, and returns series
//! decimated for plotting plus the exact final values. No equation lives here: this is
//! a sink over the core crate, and [`run`] is the same computation natively (tested
//! against the CLI's golden output bit for bit).

use tdfilter::Variant;
use tdfilter::dims::{Estimator, runtime_estimator, runtime_simulator};
use tdfilter::scenario::Scenario;
use wasm_bindgen::prelude::*;

/// Particles of the particle filter in the page.
pub const PARTICLES: usize = 500;
/// The largest augmented covariance the page lets the EKF allocate, in doubles (128 MB).
pub const EKF_MAX_DOUBLES: usize = 16 << 20;

/// An estimator by the name the page uses: a variant's name, `ekf` or `pf`.
pub fn estimator(name: &str, seed: u64) -> Option<Estimator> {
    match name {
        "ekf" => Some(Estimator::Ekf),
        "pf" => Some(Estimator::ParticleFilter {
            particles: PARTICLES,
            seed: seed ^ 0x5EED,
        }),
        other => Variant::from_name(other).map(Estimator::Filter),
    }
}

fn name_of(e: &Estimator) -> String {
    match e {
        Estimator::Filter(v) => v.name().to_owned(),
        Estimator::Ekf => "ekf".into(),
        _ => "pf".into(),
    }
}

/// One filter's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The variant's name.
    pub variant: String,
    /// Estimates at the plotted points, `[point][component]` flat.
    pub m: Vec<f64>,
    /// Variance diagonal at the plotted points, flat.
    pub var: Vec<f64>,
    /// The estimate at the final time (exact, not decimated).
    pub final_m: Vec<f64>,
    /// Its variance diagonal.
    pub final_var: Vec<f64>,
    /// Why it stopped early, if it diverged.
    pub error: Option<String>,
}

/// A whole run: truth and every track at the plotted points.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// Component names `x1.., <parameters>`.
    pub names: Vec<String>,
    /// Number of states `n`.
    pub n: usize,
    /// The parameters' true values.
    pub parameters: Vec<f64>,
    /// Plotted times.
    pub t: Vec<f64>,
    /// Truth at the plotted points, flat.
    pub z: Vec<f64>,
    /// One track per variant.
    pub tracks: Vec<Track>,
}

/// Simulate `toml` and filter it with each of `variants`, keeping about `max_points` points.
pub fn run(
    toml: &str,
    variants: &[Variant],
    max_points: usize,
) -> Result<RunData, tdfilter::Error> {
    let estimators: Vec<Estimator> = variants.iter().map(|&v| Estimator::Filter(v)).collect();
    run_estimators(toml, &estimators, max_points)
}

/// As [`run`] with any estimators. An EKF whose augmented covariance would exceed
/// [`EKF_MAX_DOUBLES`] is not built: its track carries the reason instead.
pub fn run_estimators(
    toml: &str,
    estimators: &[Estimator],
    max_points: usize,
) -> Result<RunData, tdfilter::Error> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let truth = v.truth.as_ref().ok_or_else(|| tdfilter::Error::Invalid {
        what: "truth".into(),
        message: "the demo needs a [truth] table".into(),
    })?;
    let (n, m, steps) = (v.model.dim(), v.model.obs_dim(), v.run.steps);
    let mut sim = runtime_simulator(&v.model, &truth.truth, v.run.t0, v.run.dt, v.run.seed)?;
    let aug = n * (v.run.delay_steps + 1);
    let mut filters = estimators
        .iter()
        .map(|&e| {
            if e == Estimator::Ekf && aug.saturating_mul(aug) > EKF_MAX_DOUBLES {
                let mb = (aug * aug * 8) >> 20;
                return Ok(Err(format!(
                    "not run in the page: its augmented covariance would need {mb} MB"
                )));
            }
            runtime_estimator(&v.model, &v.prior, v.run.t0, v.run.dt, e).map(Ok)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let stride = steps.div_ceil(max_points.max(2)).max(1);
    let mut out = RunData {
        names: v.model.state_names(),
        n: v.model.n,
        parameters: truth.parameters.clone(),
        t: Vec::new(),
        z: Vec::new(),
        tracks: estimators
            .iter()
            .zip(&filters)
            .map(|(e, f)| Track {
                variant: name_of(e),
                m: Vec::new(),
                var: Vec::new(),
                final_m: vec![f64::NAN; n],
                final_var: vec![f64::NAN; n],
                error: f.as_ref().err().cloned(),
            })
            .collect(),
    };
    let (mut z, mut y) = (vec![0.0; n], vec![0.0; m]);
    for k in 0..=steps {
        let (_, t) = sim.step(&mut z, &mut y)?;
        let keep = k % stride == 0 || k == steps;
        if keep {
            out.t.push(t);
            out.z.extend_from_slice(&z);
        }
        for (f, track) in filters.iter_mut().zip(out.tracks.iter_mut()) {
            let Ok(f) = f else { continue };
            let alive = track.error.is_none();
            if keep {
                let diag = (0..n).map(|i| if alive { f.p()[i * n + i] } else { f64::NAN });
                track
                    .m
                    .extend(f.m().iter().map(|v| if alive { *v } else { f64::NAN }));
                track.var.extend(diag);
            }
            if !alive {
                continue;
            }
            if k == steps {
                track.final_m = f.m().to_vec();
                track.final_var = (0..n).map(|i| f.p()[i * n + i]).collect();
            } else if let Err(e) = f.step(&y) {
                track.error = Some(e.to_string());
            }
        }
    }
    Ok(out)
}

/// A finished run, for JavaScript.
#[wasm_bindgen]
pub struct Run(RunData);

#[wasm_bindgen]
impl Run {
    /// Component names.
    pub fn names(&self) -> Vec<String> {
        self.0.names.clone()
    }
    /// Number of states (the rest of the components are parameters).
    pub fn states(&self) -> usize {
        self.0.n
    }
    /// The parameters' true values.
    pub fn parameters(&self) -> Vec<f64> {
        self.0.parameters.clone()
    }
    /// Plotted times.
    pub fn t(&self) -> Vec<f64> {
        self.0.t.clone()
    }
    /// Truth of component `i` at the plotted times.
    pub fn truth(&self, i: usize) -> Vec<f64> {
        let n = self.0.names.len();
        self.0.z.iter().skip(i).step_by(n).copied().collect()
    }
    /// Number of tracks (variants).
    pub fn tracks(&self) -> usize {
        self.0.tracks.len()
    }
    /// The variant of track `j`.
    pub fn variant(&self, j: usize) -> String {
        self.0
            .tracks
            .get(j)
            .map(|t| t.variant.clone())
            .unwrap_or_default()
    }
    /// Estimate of component `i` by track `j`.
    pub fn estimate(&self, j: usize, i: usize) -> Vec<f64> {
        let n = self.0.names.len();
        self.0
            .tracks
            .get(j)
            .map(|t| t.m.iter().skip(i).step_by(n).copied().collect())
            .unwrap_or_default()
    }
    /// Standard deviation (sqrt of the variance diagonal) of component `i` by track `j`.
    pub fn sd(&self, j: usize, i: usize) -> Vec<f64> {
        let n = self.0.names.len();
        self.0
            .tracks
            .get(j)
            .map(|t| {
                t.var
                    .iter()
                    .skip(i)
                    .step_by(n)
                    .map(|v| v.max(0.0).sqrt())
                    .collect()
            })
            .unwrap_or_default()
    }
    /// The exact final estimate of component `i` by track `j`.
    pub fn final_estimate(&self, j: usize, i: usize) -> f64 {
        self.0
            .tracks
            .get(j)
            .and_then(|t| t.final_m.get(i).copied())
            .unwrap_or(f64::NAN)
    }
    /// The final standard deviation of component `i` by track `j`.
    pub fn final_sd(&self, j: usize, i: usize) -> f64 {
        self.0
            .tracks
            .get(j)
            .and_then(|t| t.final_var.get(i).copied())
            .map_or(f64::NAN, |v| v.max(0.0).sqrt())
    }
    /// Why track `j` stopped early, if it did.
    pub fn error(&self, j: usize) -> Option<String> {
        self.0.tracks.get(j).and_then(|t| t.error.clone())
    }
}

/// Run a scenario (the CLI's TOML schema) with the comma-separated estimators: variant
/// names (`paper`, `gaussian-closure`, `paper-held-ptd`), `ekf`, `pf`.
#[wasm_bindgen]
pub fn run_scenario(toml: &str, estimators: &str, max_points: usize) -> Result<Run, JsError> {
    let seed = Scenario::from_toml(toml).map(|s| s.run.seed).unwrap_or(0);
    let list = estimators
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|name| {
            estimator(name, seed)
                .ok_or_else(|| JsError::new(&format!("unknown estimator `{name}`")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    run_estimators(toml, &list, max_points)
        .map(Run)
        .map_err(|e| JsError::new(&e.to_string()))
}
