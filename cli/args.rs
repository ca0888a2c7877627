//! Command-line arguments (clap derive).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use tdfilter::Estimator;
use tdfilter::estimators::{EstimatorOption, EstimatorOptions};

const MODEL_HELP: &str = "\
The model (paper, Section 4; model.md §3):
  dx = (a0 + a x(t) + a_delay x(t-h)) dt + b dW1     state x (n), delay h
  dy = (A0 + A x) dt + B dW2                          observation y (m)
  dθ = sqrt(q) dW3                                    unknown parameters θ (p)
Entries of a0 and a_delay may be parameter names; the filter of the paper's
Theorem 1 then runs on the extended state z = [x, θ]. Scenario files are TOML
(see examples/paper-fig1.toml and the README for every field).";

/// Optimal filtering and parameter identification for linear stochastic time-delay
/// systems (Basin, Shi, Calderon-Alvarez).
#[derive(Debug, Parser)]
#[command(name = "tdfilter", version, about, long_about = None, after_help = MODEL_HELP)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate the truth and the observations, run the filter, write CSV.
    #[command(after_help = SIMULATE_HELP)]
    Simulate(SimulateArgs),
    /// Run the filter on measured observations from a CSV file.
    #[command(after_help = FILTER_HELP)]
    Filter(FilterArgs),
    /// Print the extended model that the Theorem 2 construction builds.
    #[command(after_help = EXTEND_HELP)]
    Extend(ExtendArgs),
    /// Draw the paper's figure layout from the CSV output of `simulate`.
    #[command(after_help = PLOT_HELP)]
    Plot(PlotArgs),
    /// Monte Carlo comparison of estimators (the paper's filter, EKF, particle filter).
    #[command(after_help = COMPARE_HELP)]
    Compare(CompareArgs),
    /// Identify the delay and constant parameters from a record (profile likelihood, MLE).
    #[command(after_help = FIT_HELP)]
    Fit(FitArgs),
    /// Forecast the state and the samples past the end of a record, with ±2σ bands.
    #[command(after_help = FORECAST_HELP)]
    Forecast(ForecastArgs),
}

const FORECAST_HELP: &str = "\
The estimator is run over the record, then on with every sample missing (a pure
prediction, model.md §10-11): row 0 is t_R, the state after the record's last sample,
row j is t_R + j dt. Columns: t, m_x1.., m_<param>.., var_x1.., var_<param>..,
m_y1.., var_y1.. (var_y: a sample's variance, A P Aᵀ plus the observation noise per
sample). --set NAME=VALUE,.. gives constants their fitted values (any name `fit --list`
shows) and --delay the fitted delay, so that a fit's result is forecast as it was fitted.";

const FIT_HELP: &str = "\
The log-likelihood of the record (model.md §9) under the chosen estimator, as a function of
the delay (--delay LO:HI[:STEP] for a range, default step dt, or --delay H1,H2,.. for
explicit candidates; each a whole number of steps) and of constants (--fit NAME,...: an
unknown parameter, model.b, observation.b or NAME.intensity, estimated by maximum
likelihood, Nelder-Mead; --list shows them for the scenario: a name may stand in any
coefficient, and a name outside model.a0/a_delay needs [parameters.NAME] value = ...).
model.b and observation.b are *multipliers* of the noise factors, not the noise. The
delay estimate is the best candidate, refined by a parabola
only where both its neighbours lie within the threshold, with the 95 % likelihood-ratio
interval {h : 2 (l(h^) - l(h)) <= 3.84} (it always holds the estimate); constants get Wald
intervals from the numerical Hessian (on the log scale for scales and intensities). An
optimum on the edge of what the estimator accepts names the constraint and has no
standard error; refused evaluations are counted.
Unknown parameters not in --fit stay in the extended state and are reported as their
filtered estimate at T (method \"online\"). Warnings name what the record does not
identify: a flat profile, a grid too coarse for its peak, a singular Hessian, correlations beyond 0.95, a constant that
moves with the delay (docs/identification.md).";

const COMPARE_HELP: &str = "\
R independent truths and observation records (run r has seed splitmix64(seed + r)),
every chosen estimator (names: see --filters) on the same records, parallel over
runs. Reported per filter and component: RMSE over runs at --times and over the horizon,
mean and spread of the final estimate, NEES (consistency of the reported variance;
N for a consistent filter), the fraction of diverged runs, and the wall time per run.
Output is deterministic for a given seed whatever the thread count, except wall times.";

const SIMULATE_HELP: &str = "\
Euler–Maruyama on t_k = t0 + k dt, k = 0..K, K = round(horizon/dt); the delay must be
a whole number of steps. CSV columns, in order:
  t, x1..xn, <true value of each parameter, by name>, y1..ym,
  m_x1..m_xn, m_<param>.., var_x1..var_xn, var_<param>..   (var = diagonal of P)
Row k: y is the sample for [t_k, t_k + dt) (sampled-derivative form, Δy = y dt);
m uses y_0..y_{k-1}. Floats are written in shortest round-trip form.";

const FILTER_HELP: &str = "\
OBS.csv has a header with t and y1..ym, in any order (other columns are ignored, so the
output of `simulate` is valid input). The times must lie on the grid t0 + k dt (t0 the
first row's time, dt the scenario's [run] dt) in increasing order; a grid time without a
row, or an empty, NA or NaN cell, is missing (no information at that step; docs/model.md
§10). Output: one row per grid time, t, m_x1.., m_<param>.., var_x1.., var_<param>.., loglik";

const EXTEND_HELP: &str = "\
Prints the parameter order, c0, a1, a1d, the non-zero a2 terms (1-based: row i of the
drift gets c · z_j(t) · z_k(t-h)), G = diag[b, sqrt(q) I] and the observation matrix
[A, 0]. --json prints the same as one JSON object (0-based a2 indices).";

const PLOT_HELP: &str = "\
Panels: the estimation error x_i - m_i of every state, and every parameter's estimate
(with ±2σ from var_) against its true value on the whole horizon and on the last
0.01 time units — the layout of the paper's Figs. 1 and 2.";

/// `tdfilter simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The scenario (TOML).
    pub scenario: PathBuf,
    /// Output CSV (default: standard output).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Seed of the simulation (overrides `[run]` seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// The estimator and its options.
    #[command(flatten)]
    pub est: EstimatorArgs,
    /// Also draw the paper's figure layout to this SVG file.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Append the covariance diagnostics as columns: `ptd_bound_ratio`
    /// (max |Ptd_ij| / sqrt(P_ii(t) P_jj(t-h)); above 1 violates the bound) and `min_eig_p`.
    #[arg(long)]
    pub diagnostics: bool,
}

/// The estimators' options: one `--NAME N` flag per line of the library's table
/// ([`EstimatorOption`]), each bounded by its range; an option for an estimator that is
/// not run is refused where the estimators are known.
#[derive(Debug, Clone, Copy, Default)]
pub struct OptionArgs(pub EstimatorOptions);

impl clap::FromArgMatches for OptionArgs {
    fn from_arg_matches(m: &clap::ArgMatches) -> Result<Self, clap::Error> {
        let mut options = EstimatorOptions::default();
        for &option in EstimatorOption::ALL {
            if let Some(&v) = m.get_one::<usize>(option.name()) {
                options.set(option, v).map_err(|e| {
                    clap::Error::raw(clap::error::ErrorKind::ValueValidation, format!("--{e}\n"))
                })?;
            }
        }
        Ok(Self(options))
    }
    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

impl clap::Args for OptionArgs {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        EstimatorOption::ALL.iter().fold(cmd, |cmd, &option| {
            let (lo, hi) = option.range();
            cmd.arg(
                clap::Arg::new(option.name())
                    .long(option.name())
                    .value_name("N")
                    .help(option.help())
                    .value_parser(move |s: &str| bounded(s, lo, hi)),
            )
        })
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// The options of `simulate` and `filter` that choose and bound the estimator.
#[derive(Debug, Args)]
pub struct EstimatorArgs {
    /// The estimator, overriding the scenario's `[filter] variant` (default paper).
    #[arg(long, value_name = "NAME", visible_alias = "variant")]
    pub estimator: Option<Estimator>,
    #[command(flatten)]
    pub options: OptionArgs,
    /// The most memory one estimator may take (bytes, or with K, M, G; default the
    /// scenario's `[run] max_memory`, else 4G): refused before anything is allocated.
    #[arg(long, value_name = "BYTES", value_parser = bytes)]
    pub max_memory: Option<u64>,
    /// Stop (with an error) at the first row whose P is not positive semi-definite; without
    /// it that is a warning on stderr (the paper's equations do this on the paper's example).
    #[arg(long)]
    pub strict: bool,
}

/// `tdfilter filter`.
#[derive(Debug, Args)]
pub struct FilterArgs {
    /// The scenario (TOML); `[truth]` is not used.
    pub scenario: PathBuf,
    /// Observations: CSV with columns t, y1..ym.
    #[arg(long, value_name = "OBS.csv")]
    pub observations: PathBuf,
    /// The estimator and its options.
    #[command(flatten)]
    pub est: EstimatorArgs,
    /// Output CSV (default: standard output).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
}

/// `tdfilter fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The scenario (TOML); `[truth]` is not used.
    pub scenario: PathBuf,
    /// Observations: CSV with columns t, y1..ym (the record format of `filter`).
    #[arg(long, value_name = "OBS.csv", required_unless_present = "list")]
    pub observations: Option<PathBuf>,
    /// List what --fit can name for the scenario (each name and where it stands, the noise
    /// scales, the intensities), then exit.
    #[arg(long)]
    pub list: bool,
    /// The estimator and its options.
    #[command(flatten)]
    pub est: EstimatorArgs,
    /// Candidate delays: a range `LO:HI[:STEP]` (default STEP: the scenario's dt) or a
    /// list `H1,H2,..`, of the state delay `h`; `NAME=..` names the delay: `h` (or `h1`,
    /// `model.delay`), `h2`, `h3`, .. (the `[[model.delayed]]` terms, model.md §3). Given
    /// for two delays, the joint profile over both grids and their 95 % region.
    #[arg(long, value_name = "[NAME=]LO:HI[:STEP]|H1,H2,..")]
    pub delay: Vec<String>,
    /// Candidate dead times `τ` of the known input (model.md §12), profiled like --delay
    /// (the state delay then held at the scenario's); with --delay too, the joint profile
    /// over both grids.
    #[arg(long, value_name = "LO:HI[:STEP]|T1,T2,..")]
    pub input_delay: Option<String>,
    /// Quantities to estimate as constants by maximum likelihood.
    #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
    pub fit: Vec<String>,
    /// Write the profile (delay, loglik, one column per fitted constant) as CSV.
    #[arg(short, long, value_name = "PROFILE.csv")]
    pub output: Option<PathBuf>,
    /// Write the fitted model: the scenario with the fitted delays and constants in place
    /// and their uncertainty in a `[fit]` table (model.md §9, "The fitted model"), for
    /// `filter`, `forecast`, `simulate` and `fit` to run on (`-` is standard output).
    #[arg(long, value_name = "FITTED.toml")]
    pub save: Option<PathBuf>,
    /// Draw the delay profile with its interval and the LR threshold (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Print exactly one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Check the normalised innovations at the estimate (the best candidate delay, the
    /// constants' MLE): their mean, variance and the Ljung–Box test of their
    /// autocorrelations (model.md §11).
    #[arg(long)]
    pub residuals: bool,
    /// Also fit the model without the delayed term of TERM (`--without-delay` or
    /// `--without-delay=h`: `a_delay`; `--without-delay=h2`, ..: a `[[model.delayed]]` term's) set to zero (the names only it held dropped)
    /// and report its criteria and the likelihood-ratio statistic of the term (model.md
    /// §9 "Model choice").
    #[arg(long, value_name = "TERM", num_args = 0..=1, default_missing_value = "h", require_equals = true)]
    pub without_delay: Option<String>,
}

/// `tdfilter forecast`.
#[derive(Debug, Args)]
pub struct ForecastArgs {
    /// The scenario (TOML); `[truth]` is not used.
    pub scenario: PathBuf,
    /// Observations: CSV with columns t, y1..ym (the record format of `filter`).
    #[arg(long, value_name = "OBS.csv")]
    pub observations: PathBuf,
    /// How far past the record's end, in the scenario's time unit (a whole number of
    /// steps of dt).
    #[arg(long, value_name = "H")]
    pub horizon: f64,
    /// The estimator and its options.
    #[command(flatten)]
    pub est: EstimatorArgs,
    /// Constants at given values (e.g. a fit's estimates): NAME=VALUE,...
    #[arg(long, value_name = "NAME=VALUE,...", value_delimiter = ',')]
    pub set: Vec<String>,
    /// The delay (default the scenario's).
    #[arg(long, value_name = "H")]
    pub delay: Option<f64>,
    /// Output CSV (default: standard output).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Draw the record's samples and the forecast of each with its ±2σ band (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// `tdfilter extend`.
#[derive(Debug, Args)]
pub struct ExtendArgs {
    /// The scenario (TOML).
    pub scenario: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `tdfilter compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The scenario (TOML), with a `[truth]` table.
    pub scenario: PathBuf,
    /// Number of independent runs, 1 to 1,000,000,000 (memory does not grow with it).
    #[arg(long, default_value_t = 100, value_parser = runs)]
    pub runs: usize,
    /// Comma-separated estimators.
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = tdfilter::studies::compare::DEFAULT_ESTIMATORS.to_vec(),
        value_name = "NAME,..."
    )]
    pub filters: Vec<Estimator>,
    #[command(flatten)]
    pub options: OptionArgs,
    /// Times at which to report the RMSE (default: t0 + h and the end).
    #[arg(long, value_delimiter = ',')]
    pub times: Vec<f64>,
    /// Base seed (overrides `[run]` seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Summary CSV.
    #[arg(short, long, value_name = "SUMMARY.csv")]
    pub output: Option<PathBuf>,
    /// SVG of the RMSE(t) of the (first) parameter estimate for each filter.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// `tdfilter plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A CSV written by `simulate`.
    pub run: PathBuf,
    /// The SVG file to write.
    #[arg(short, long, value_name = "FIG.svg")]
    pub output: PathBuf,
}

/// A count in `lo..=hi`, for clap.
fn bounded(s: &str, lo: usize, hi: usize) -> Result<usize, String> {
    let v: usize = s
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number"))?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside {lo}..={hi}"))
    }
}

fn runs(s: &str) -> Result<usize, String> {
    bounded(s, 1, 1_000_000_000)
}

/// A size in bytes: a whole number, optionally with K, M or G (binary: 1K = 1024).
fn bytes(s: &str) -> Result<u64, String> {
    let (digits, unit) = match s.trim().char_indices().find(|(_, c)| !c.is_ascii_digit()) {
        Some((i, _)) => s.trim().split_at(i),
        None => (s.trim(), ""),
    };
    let shift = match unit
        .trim()
        .to_ascii_uppercase()
        .trim_end_matches("IB")
        .trim_end_matches('B')
    {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        other => return Err(format!("unknown unit `{other}` (expected K, M or G)")),
    };
    let v: u64 = digits
        .parse()
        .map_err(|_| format!("`{s}` is not a size in bytes"))?;
    v.checked_mul(1 << shift)
        .ok_or_else(|| format!("`{s}` is too large"))
}
