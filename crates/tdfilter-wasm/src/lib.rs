//! The wasm-bindgen adapter of `tdfilter` for the browser demo.
//!
//! One call, [`run_scenario`], takes a scenario in the CLI's TOML schema, simulates it and
//! runs the requested filter variants on the same observations, and returns series
//! decimated for plotting plus the exact final values. No equation lives here: this is
//! a sink over the core crate, and [`run`] is the same computation natively (tested
//! against the CLI's golden output bit for bit).
//!
//! The page calls it from Web Workers (web/worker.js). Before anything runs, each
//! estimator's cost is checked against the page's budgets ([`over_budget`]: the EKF's
//! triangle, the particle filter's particle-steps, memory); [`simulate_csv`] is the
//! page's "Download CSV", written by the CLI's writer (`tdfilter::io::csv`), and
//! [`fit_delays_around`] its "fit the delay".

use tdfilter::case::Validated;
use tdfilter::estimators::{EstimatorOption, EstimatorOptions};
use tdfilter::io::scenario::Scenario;
use tdfilter::run::{Row, Sink, Thinning, run as run_rows};
use tdfilter::studies::fit::DelayKind;
use tdfilter::{Estimator, EstimatorSpec, Theorem1Variant};
use wasm_bindgen::prelude::*;

/// Particles of the particle filter in the page.
pub const PARTICLES: usize = 500;
/// The most memory the page lets one estimator take (128 MiB).
pub const MAX_MEMORY: u64 = 128 << 20;
/// The most work the page lets the EKF do in one run: its rank-M update touches
/// `(N + r d)² / 2` numbers per step (about 5 s of wasm at this budget).
pub const MAX_EKF_OPERATIONS: f64 = 5e9;
/// The most work the page lets the particle filter do in one run, in particle-steps
/// (particles × steps; about 4.5 s of wasm at the 149 ns per particle-step that
/// `web/bench/page.mjs` measures, docs/benchmarks.md).
pub const MAX_PF_OPERATIONS: f64 = 3e7;
/// The most steps the page runs (the sink keeps at most `max_points` of them, but each is
/// simulated and filtered).
pub const MAX_STEPS: usize = 2_000_000;

/// One filter's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The variant's name.
    pub variant: String,
    /// Its thinned estimates and exact final values (empty where it was not run).
    pub kept: tdfilter::run::Track,
    /// Why it stopped early, if it diverged (or why it was not run).
    pub error: Option<String>,
    /// The time of the step it could not take, where it diverged: its curves run to there.
    pub diverged_at: Option<f64>,
    /// At the plotted points, `max_ij |P_ij(t,t−h)| / √(P_ii(t) P_jj(t−h))`: the
    /// cross-covariance against the bound every covariance obeys
    /// ([`covariance_diagnostics`](tdfilter::estimators::diagnostics::covariance_diagnostics));
    /// NaN where the estimator keeps no `P(t,t−h)` or no `P(t−h)` yet (empty where not run).
    pub bound_ratio: Vec<f64>,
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
    /// The known input at the plotted points, `[point][input]` flat (model.md §12).
    pub u: Vec<f64>,
    /// `L`, the number of inputs (0 without one).
    pub inputs: usize,
    /// One track per variant.
    pub tracks: Vec<Track>,
    /// The scenario's step.
    pub dt: f64,
    /// The number of steps `K`.
    pub steps: usize,
    /// The state delay `h` where the drift reads a delayed state (where the paper's
    /// mechanism switches, model.md §5), else `None`.
    pub delay: Option<f64>,
}

/// Simulate `toml` and filter it with each of `variants`, keeping about `max_points` points.
pub fn run(
    toml: &str,
    variants: &[Theorem1Variant],
    max_points: usize,
) -> Result<RunData, tdfilter::Error> {
    let estimators: Vec<Estimator> = variants.iter().map(|&v| v.into()).collect();
    run_estimators(toml, &estimators, max_points, &mut |_| {})
}

/// The page's sink: the library's thinned [`Tracks`](tdfilter::run::Tracks) of the
/// estimators built, telling `progress` the fraction done every `every` rows.
struct PageRows<'a> {
    tracks: tdfilter::run::Tracks,
    thinning: Thinning,
    bound_ratio: Vec<Vec<f64>>,
    steps: usize,
    progress: &'a mut dyn FnMut(f64),
    every: usize,
}

impl Sink for PageRows<'_> {
    type Error = tdfilter::Error;
    fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
        if row.k.is_multiple_of(self.every) {
            (self.progress)(row.k as f64 / self.steps.max(1) as f64);
        }
        if self.thinning.keep(row.k, row.t) {
            for (j, kept) in self.bound_ratio.iter_mut().enumerate() {
                let ratio = row.estimate(j).and_then(|f| {
                    let (x, pd) = (f.ptd()?, f.p_delayed()?);
                    let d = tdfilter::estimators::diagnostics::covariance_diagnostics(
                        f.dim(),
                        f.p(),
                        Some(x),
                        Some(pd),
                    );
                    Some(d.ptd_bound_ratio)
                });
                kept.push(ratio.unwrap_or(f64::NAN));
            }
        }
        self.tracks.row(row)
    }

    fn to_the_end(&self) -> bool {
        true
    }
}

/// The page's estimator options: [`PARTICLES`] particles.
fn page_options() -> tdfilter::Result<EstimatorOptions> {
    EstimatorOptions::default().with(EstimatorOption::Particles, PARTICLES)
}

/// Why the page does not run `spec`'s estimator on `v`, if it does not: its work,
/// estimated before running, is over the page's budget ([`MAX_EKF_OPERATIONS`],
/// [`MAX_PF_OPERATIONS`]). The message says what it would take and what to change.
/// Memory is the library's own check (`spec.max_memory`, [`MAX_MEMORY`] in the page).
pub fn over_budget(v: &Validated, spec: &EstimatorSpec) -> Option<String> {
    // without a horizon nothing runs (the simulation refuses it, naming run.horizon)
    let (n, steps) = (v.model.dim(), v.run.steps.unwrap_or(0));
    let (r, d) = (v.model.delayed_components(), v.run.delays.state);
    let operations = spec.work_per_step(n, d, r) * steps as f64;
    match spec.estimator {
        Estimator::Ekf => {
            let len = n + r * d;
            (operations > MAX_EKF_OPERATIONS).then(|| format!(
                "not run in the page: the delay is {d} steps, so its state has {len} entries: about {operations:.1e} operations over {steps} steps (~{:.0} s) and {} MB, over the page's budget of {MAX_EKF_OPERATIONS:.0e}; shorten the delay in steps (a larger dt) or the horizon, or run it with the CLI",
                operations / 1e9,
                spec.memory_bytes(n, v.model.obs_dim(), d, r).div_ceil(1 << 20)
            ))
        }
        Estimator::Pf => {
            let particles = spec.particles();
            (operations > MAX_PF_OPERATIONS).then(|| format!(
                "not run in the page: {particles} particles × {steps} steps = {operations:.1e} particle-steps (~{:.0} s), over the page's budget of {MAX_PF_OPERATIONS:.0e}; use fewer steps (a larger dt or a shorter horizon), or run it with the CLI",
                operations * 1e-7
            ))
        }
        _ => None,
    }
}

/// As [`run`] with any estimators, telling `progress` the fraction done about a hundred
/// times. An estimator over the page's budget ([`over_budget`]: the EKF of a long delay,
/// say) is not built: its track carries the reason instead.
pub fn run_estimators(
    toml: &str,
    estimators: &[Estimator],
    max_points: usize,
    progress: &mut dyn FnMut(f64),
) -> Result<RunData, tdfilter::Error> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let truth = page_checks(&v)?;
    let (n, steps, seed) = (v.model.dim(), v.run.horizon_steps()?, v.run.seed);
    let (mut built, slot, tracks) = prepare(&v, estimators)?;
    if built.is_empty()
        && let Some(reason) = tracks.iter().find_map(|t: &Track| t.error.clone())
    {
        return Err(tdfilter::Error::Invalid {
            what: "estimators".into(),
            message: format!("no estimator chosen can run this scenario: {reason}"),
        });
    }
    let mut out = RunData {
        names: v.model.state_names(),
        n: v.model.n,
        parameters: truth.parameters.clone(),
        t: Vec::new(),
        z: Vec::new(),
        u: Vec::new(),
        inputs: v.model.inputs(),
        tracks,
        dt: v.run.dt,
        steps,
        delay: (v.model.delayed_components() > 0).then_some(v.model.delays.state),
    };
    let thinning = Thinning::new(steps, max_points);
    let mut sink = PageRows {
        tracks: tdfilter::run::Tracks::new(built.len(), n, thinning),
        thinning,
        bound_ratio: vec![Vec::new(); built.len()],
        steps,
        progress,
        every: steps.div_ceil(100).max(1),
    };
    let outcome =
        run_rows::<_, _, tdfilter::Error>(&mut v.simulation(seed)?, &mut built, steps, &mut sink)?;
    let mut kept = sink.tracks;
    out.t = std::mem::take(&mut kept.t);
    out.z = std::mem::take(&mut kept.z);
    out.u = std::mem::take(&mut kept.u);
    for (track, j) in out.tracks.iter_mut().zip(&slot) {
        if let Some(from) = j.and_then(|j| kept.tracks.get_mut(j)) {
            std::mem::swap(&mut track.kept, from);
        }
        if let Some(r) = j.and_then(|j| sink.bound_ratio.get_mut(j)) {
            track.bound_ratio = std::mem::take(r);
        }
    }
    for (track, j) in out.tracks.iter_mut().zip(slot) {
        if let Some(Some(f)) = j.map(|j| &outcome.failures[j]) {
            track.error = Some(f.error.to_string());
            track.diverged_at = Some(f.t);
        }
    }
    Ok(out)
}

/// What the page needs of every scenario: a `[truth]` to simulate (returned), at most
/// [`MAX_STEPS`] steps.
fn page_checks(v: &Validated) -> tdfilter::Result<&tdfilter::case::ValidatedTruth> {
    let truth = v.truth.as_ref().ok_or_else(|| tdfilter::Error::Invalid {
        what: "truth".into(),
        message: "the demo needs a [truth] table".into(),
    })?;
    let steps = v.run.horizon_steps()?;
    if steps > MAX_STEPS {
        return Err(tdfilter::Error::Invalid {
            what: "run.horizon".into(),
            message: format!(
                "{steps} steps is more than the page runs ({MAX_STEPS}); use a larger dt or a shorter horizon, or the CLI"
            ),
        });
    }
    Ok(truth)
}

/// The estimators of `estimators` built for `v`, each track's slot among them (`None`:
/// not built), and a track per estimator carrying why it is not run, where it is not
/// ([`over_budget`], memory, a start the estimator refuses).
#[allow(clippy::type_complexity)]
fn prepare(
    v: &Validated,
    estimators: &[Estimator],
) -> tdfilter::Result<(
    Vec<Box<dyn tdfilter::estimators::RuntimeFilter>>,
    Vec<Option<usize>>,
    Vec<Track>,
)> {
    let (n, steps, seed) = (v.model.dim(), v.run.horizon_steps()?, v.run.seed);
    let mut built = Vec::new();
    let mut slot = Vec::new();
    let mut tracks = Vec::new();
    for &e in estimators {
        let spec = EstimatorSpec::new(e, seed)
            .options(page_options()?)
            .horizon(steps)
            .max_memory(MAX_MEMORY);
        let mut error = over_budget(v, &spec);
        if error.is_some() {
            slot.push(None);
        } else {
            match v.estimator(spec) {
                Ok(f) => {
                    slot.push(Some(built.len()));
                    built.push(f);
                }
                Err(tdfilter::Error::TooMuchMemory { bytes, .. }) => {
                    error = Some(format!(
                        "not run in the page: it would need {} MB (the page's budget is {} MB); shorten the delay in steps or run it with the CLI",
                        bytes.div_ceil(1 << 20),
                        MAX_MEMORY >> 20
                    ));
                    slot.push(None);
                }
                // an estimator the scenario's start (or prior) refuses: its line says
                // why and the others run; a scenario no estimator takes is an error
                Err(
                    other @ tdfilter::Error::Invalid { .. }
                    | other @ tdfilter::Error::NotPositive { .. },
                ) if estimators.len() > 1 => {
                    error = Some(format!("not run: {other}"));
                    slot.push(None);
                }
                Err(other) => return Err(other),
            }
        }
        tracks.push(Track {
            variant: e.name().to_owned(),
            kept: tdfilter::run::Track {
                m: Vec::new(),
                var: Vec::new(),
                final_m: vec![f64::NAN; n],
                final_var: vec![f64::NAN; n],
            },
            error,
            diverged_at: None,
            bound_ratio: Vec::new(),
        });
    }
    Ok((built, slot, tracks))
}

/// Whether each of `tomls` would run in the page with `estimators`: `""` where it would,
/// else why not (the scenario's error, or the first estimator's refusal: its budget, its
/// memory, a prior it refuses). Nothing is simulated: the page's shading of the slider
/// values that cannot run (web/main.js) asks this for every value of a slider.
pub fn refusals(tomls: &[String], estimators: &[Estimator]) -> Vec<String> {
    tomls
        .iter()
        .map(|toml| {
            let checked = Scenario::from_toml(toml)
                .and_then(|s| s.validate())
                .and_then(|v| page_checks(&v).and(prepare(&v, estimators)));
            match checked {
                Err(e) => e.to_string(),
                Ok((_, _, tracks)) => tracks.into_iter().find_map(|t| t.error).unwrap_or_default(),
            }
        })
        .collect()
}

/// [`refusals`] for JavaScript (`estimators` comma-separated).
#[wasm_bindgen]
pub fn refusals_of(tomls: Vec<String>, estimators: &str) -> Result<Vec<String>, JsError> {
    Ok(refusals(&tomls, &parse_estimators(estimators)?))
}

/// The estimators of the library's table, by name, in its order: the page's list (each
/// one's help is [`estimator_helps`]' entry at the same index).
#[wasm_bindgen]
pub fn estimator_names() -> Vec<String> {
    Estimator::ALL.iter().map(|e| e.name().to_owned()).collect()
}

/// Each estimator's help, in the order of [`estimator_names`].
#[wasm_bindgen]
pub fn estimator_helps() -> Vec<String> {
    Estimator::ALL.iter().map(|e| e.help().to_owned()).collect()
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
    /// The scenario's step `dt`.
    pub fn dt(&self) -> f64 {
        self.0.dt
    }
    /// The number of steps `K` (rows `0..=K`).
    pub fn steps(&self) -> usize {
        self.0.steps
    }
    /// The state delay `h` the drift reads, NaN where it reads no delayed state.
    pub fn delay(&self) -> f64 {
        self.0.delay.unwrap_or(f64::NAN)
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
    /// `L`, the number of known inputs (0 without one; model.md §12).
    pub fn inputs(&self) -> usize {
        self.0.inputs
    }
    /// The known input `u_{i+1}` at the plotted times (held over each step).
    pub fn input(&self, i: usize) -> Vec<f64> {
        let l = self.0.inputs.max(1);
        self.0.u.iter().skip(i).step_by(l).copied().collect()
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
            .map(|t| t.kept.m.iter().skip(i).step_by(n).copied().collect())
            .unwrap_or_default()
    }
    /// Standard deviation (sqrt of the variance diagonal) of component `i` by track `j`.
    pub fn sd(&self, j: usize, i: usize) -> Vec<f64> {
        let n = self.0.names.len();
        self.0
            .tracks
            .get(j)
            .map(|t| {
                t.kept
                    .var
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
            .and_then(|t| t.kept.final_m.get(i).copied())
            .unwrap_or(f64::NAN)
    }
    /// The final standard deviation of component `i` by track `j`.
    pub fn final_sd(&self, j: usize, i: usize) -> f64 {
        self.0
            .tracks
            .get(j)
            .and_then(|t| t.kept.final_var.get(i).copied())
            .map_or(f64::NAN, |v| v.max(0.0).sqrt())
    }
    /// Track `j`'s `|P(t,t−h)|` against its bound at the plotted times (NaN where it has
    /// none: [`Track::bound_ratio`]).
    pub fn bound_ratio(&self, j: usize) -> Vec<f64> {
        self.0
            .tracks
            .get(j)
            .map(|t| t.bound_ratio.clone())
            .unwrap_or_default()
    }
    /// Why track `j` stopped early, if it did.
    pub fn error(&self, j: usize) -> Option<String> {
        self.0.tracks.get(j).and_then(|t| t.error.clone())
    }
    /// Where track `j` diverged (NaN if it did not): its values run to there.
    pub fn diverged_at(&self, j: usize) -> f64 {
        self.0
            .tracks
            .get(j)
            .and_then(|t| t.diverged_at)
            .unwrap_or(f64::NAN)
    }
    /// [`Run::diverged_at`] as messages print a time, at the grid's resolution (`2.252`,
    /// not `2.2520000000000002`).
    pub fn diverged_text(&self, j: usize) -> Option<String> {
        self.0
            .tracks
            .get(j)
            .and_then(|t| t.diverged_at)
            .map(|t| tdfilter::error::Time(t).to_string())
    }
}

/// Run a scenario (the CLI's TOML schema) with the comma-separated estimators: variant
/// names (`paper`, `gaussian-closure`, `paper-held-ptd`), `ekf`, `pf`.
/// `progress`, if given, is called with the fraction done about a hundred times.
#[wasm_bindgen]
pub fn run_scenario(
    toml: &str,
    estimators: &str,
    max_points: usize,
    progress: Option<js_sys::Function>,
) -> Result<Run, JsError> {
    let list = parse_estimators(estimators)?;
    let mut tell = |f: f64| {
        if let Some(p) = &progress {
            // a progress callback that throws does not stop the run
            let _ = p.call1(&JsValue::NULL, &JsValue::from_f64(f));
        }
    };
    run_estimators(toml, &list, max_points, &mut tell)
        .map(Run)
        .map_err(js_error)
}

/// The comma-separated estimator names of the page.
fn parse_estimators(estimators: &str) -> Result<Vec<Estimator>, JsError> {
    estimators
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(parse_estimator)
        .collect()
}

/// One estimator name, for JavaScript.
fn parse_estimator(name: &str) -> Result<Estimator, JsError> {
    name.parse().map_err(js_error)
}

/// A library error as JavaScript's `Error`, with its message.
fn js_error(e: tdfilter::Error) -> JsError {
    JsError::new(&e.to_string())
}

/// `tdfilter simulate`'s CSV of `toml` with `estimator` (its columns, its number format:
/// the same writer), for the page's "Download CSV". Refused, as the page's runs are, when
/// the estimator is over the page's budget.
pub fn simulate_csv(toml: &str, estimator: Estimator) -> tdfilter::Result<String> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let (seed, steps) = (v.run.seed, v.run.horizon_steps()?);
    // the CLI's defaults (its particle count), within the page's memory budget
    let spec = EstimatorSpec::new(estimator, seed)
        .horizon(steps)
        .max_memory(MAX_MEMORY);
    if let Some(why) = over_budget(&v, &spec) {
        return Err(tdfilter::Error::Invalid {
            what: estimator.name().into(),
            message: why,
        });
    }
    let mut estimators = [v.estimator(spec)?];
    let layout = tdfilter::run::TableLayout::simulation_of(&v.model);
    let mut sink = tdfilter::io::csv::TableWriter::new(Vec::new(), layout).map_err(csv_error)?;
    run_rows::<_, _, tdfilter::Error>(&mut v.simulation(seed)?, &mut estimators, steps, &mut sink)?;
    let bytes = sink.into_inner().map_err(csv_error)?;
    String::from_utf8(bytes).map_err(|e| csv_error(std::io::Error::other(e)))
}

fn csv_error(e: std::io::Error) -> tdfilter::Error {
    tdfilter::Error::Invalid {
        what: "csv".into(),
        message: e.to_string(),
    }
}

/// [`simulate_csv`] for JavaScript.
#[wasm_bindgen]
pub fn simulate_csv_text(toml: &str, estimator: &str) -> Result<String, JsError> {
    simulate_csv(toml, parse_estimator(estimator)?).map_err(js_error)
}

/// A delay's profile log-likelihood on a simulated record, for the page's "fit the delay"
/// (run in a Web Worker): the state delay `h` or the known input's dead time `τ` (model.md
/// §12) profiled on the record `toml`'s truth simulates with its seed, the other constants
/// at their values in `toml`.
#[wasm_bindgen]
pub struct DelayProfile {
    kind: DelayKind,
    grid: Vec<f64>,
    loglik: Vec<f64>,
    estimate: f64,
    ci: (Option<f64>, Option<f64>),
    flat: bool,
    truth: f64,
    warnings: Vec<String>,
    estimator: &'static str,
}

#[wasm_bindgen]
impl DelayProfile {
    /// Which delay: `"state"` (`h`) or `"input"` (the dead time `τ`).
    pub fn kind(&self) -> String {
        if self.kind == DelayKind::Input {
            "input"
        } else {
            "state"
        }
        .to_owned()
    }
    /// The estimator whose likelihood it is.
    pub fn estimator(&self) -> String {
        self.estimator.to_owned()
    }
    /// The candidate delays.
    pub fn grid(&self) -> Vec<f64> {
        self.grid.clone()
    }
    /// `ℓ` at each (NaN where the estimator failed).
    pub fn loglik(&self) -> Vec<f64> {
        self.loglik.clone()
    }
    /// The estimate (`ĥ` or `τ̂`).
    pub fn estimate(&self) -> f64 {
        self.estimate
    }
    /// The interval's lower end, NaN where it is open.
    pub fn lower(&self) -> f64 {
        self.ci.0.unwrap_or(f64::NAN)
    }
    /// The interval's upper end, NaN where it is open.
    pub fn upper(&self) -> f64 {
        self.ci.1.unwrap_or(f64::NAN)
    }
    /// Whether the profile is flat within the threshold (the delay not identified).
    pub fn flat(&self) -> bool {
        self.flat
    }
    /// The scenario's (true) delay.
    pub fn truth(&self) -> f64 {
        self.truth
    }
    /// `fit`'s warnings ([`tdfilter::studies::fit::Report::warnings`]: flat, open, coarse grid,
    /// failed candidates).
    pub fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
    /// Whether the interval excludes the scenario's true delay (an open end reaches the
    /// end of the range, so it excludes nothing beyond the range's end).
    pub fn excludes_truth(&self) -> bool {
        self.ci.0.is_some_and(|lo| self.truth < lo) || self.ci.1.is_some_and(|hi| self.truth > hi)
    }
}

/// Simulate `toml` (its truth and seed) and profile the state delay over `lo..=hi` by
/// `step` with `estimator` (each candidate a whole number of steps).
pub fn delay_profile(
    toml: &str,
    lo: f64,
    hi: f64,
    step: f64,
    estimator: Estimator,
) -> tdfilter::Result<DelayProfile> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let grid = tdfilter::studies::fit::candidates(lo, hi, step, v.run.dt)?;
    profile_on(&v, grid, estimator, DelayKind::State)
}

/// Simulate `toml` and profile the known input's dead time over `lo, lo + step, .., hi`
/// (any candidates, not only whole steps: model.md §12) with `estimator`.
pub fn dead_time_profile(
    toml: &str,
    lo: f64,
    hi: f64,
    step: f64,
    estimator: Estimator,
) -> tdfilter::Result<DelayProfile> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let grid = tdfilter::studies::fit::dead_time_candidates(lo, hi, step, v.run.dt)?;
    profile_on(&v, grid, estimator, DelayKind::Input)
}

fn profile_on(
    v: &Validated,
    grid: Vec<f64>,
    estimator: Estimator,
    kind: DelayKind,
) -> tdfilter::Result<DelayProfile> {
    use tdfilter::run::Record;
    use tdfilter::studies::fit::Problem;
    let record = Record::simulated(v, v.run.seed)?;
    let spec = EstimatorSpec::new(estimator, v.run.seed).max_memory(MAX_MEMORY);
    let problem = Problem::from_case(v, record, spec, vec![])?.profiling(kind)?;
    let points = problem.profile(&grid)?;
    let report = problem.report(&grid, &points)?;
    let d = report.delay.ok_or_else(|| tdfilter::Error::Invalid {
        what: "fit".into(),
        message: "the estimator failed at every candidate delay".into(),
    })?;
    Ok(DelayProfile {
        kind,
        loglik: report
            .loglik
            .iter()
            .map(|l| if l.is_finite() { *l } else { f64::NAN })
            .collect(),
        grid,
        estimate: d.estimate,
        ci: d.ci95,
        flat: d.flat,
        truth: if kind == DelayKind::Input {
            v.model.delays.input
        } else {
            v.model.delays.state
        },
        warnings: report.warnings.iter().map(ToString::to_string).collect(),
        estimator: estimator.name(),
    })
}

/// [`delay_profile`] over the page's grid around the scenario's own delay of `d` steps:
/// about 60 candidates, whole multiples of a step of `d/60` steps (at least 1), centred on
/// `d` itself (so the truth is a candidate) and reaching `d/2` and `3d/2`; never below one
/// step, and at least two candidates either side of `d` upwards.
pub fn delay_profile_around(toml: &str, estimator: Estimator) -> tdfilter::Result<DelayProfile> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let (d, dt) = (v.run.delays.state, v.run.dt);
    let step = (d / 60).max(1);
    let k = (d / 2).div_ceil(step).max(2);
    let below = k.min(d.saturating_sub(1) / step);
    let (lo, hi) = (d - below * step, d + k * step);
    delay_profile(
        toml,
        lo as f64 * dt,
        hi as f64 * dt,
        step as f64 * dt,
        estimator,
    )
}

/// [`dead_time_profile`] over the page's grid around the scenario's dead time `τ`: 61
/// candidates from `τ/2` to `3τ/2` by `τ/60` (`τ` itself among them); from 0 to 2 by 1/30
/// where `τ = 0`.
pub fn dead_time_profile_around(
    toml: &str,
    estimator: Estimator,
) -> tdfilter::Result<DelayProfile> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let tau = v.model.delays.input;
    let (lo, hi, step) = if tau > 0.0 {
        (tau / 2.0, 1.5 * tau, tau / 60.0)
    } else {
        (0.0, 2.0, 1.0 / 30.0)
    };
    dead_time_profile(toml, lo, hi * (1.0 + 1e-12), step, estimator)
}

/// The delays the scenario has, each profiled around its own value for the page's "fit
/// the delay": the state delay where the drift reads a delayed state (with `estimator`),
/// the known input's dead time where the model has a delayed input term (with the EKF,
/// exact for a linear model with nothing unknown; with `estimator` otherwise). An error
/// where it has neither.
pub fn delay_profiles_around(
    toml: &str,
    estimator: Estimator,
) -> tdfilter::Result<Vec<DelayProfile>> {
    let v = Scenario::from_toml(toml)?.validate()?;
    let mut out = Vec::new();
    if v.model.delayed_components() > 0 {
        out.push(delay_profile_around(toml, estimator)?);
    }
    if !v.system.state.bu_delay.is_empty() {
        let e = if v.model.parameters.is_empty() {
            Estimator::Ekf
        } else {
            estimator
        };
        out.push(dead_time_profile_around(toml, e)?);
    }
    if out.is_empty() {
        return Err(tdfilter::Error::Invalid {
            what: "fit".into(),
            message: "the scenario has no delay to fit: its drift reads no delayed state and it has no delayed input".into(),
        });
    }
    Ok(out)
}

/// [`delay_profiles_around`] for JavaScript (the page's "fit the delay").
#[wasm_bindgen]
pub fn fit_delays_around(toml: &str, estimator: &str) -> Result<Vec<DelayProfile>, JsError> {
    delay_profiles_around(toml, parse_estimator(estimator)?).map_err(js_error)
}
