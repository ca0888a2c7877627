//! `tdfilter compare`: Monte Carlo comparison of estimators on the same records.
//!
//! Run `r` simulates an independent truth and observation record with the seed
//! `splitmix64(scenario seed + r)`; every chosen estimator filters that same record.
//! Runs execute in parallel (rayon) and are combined in run order, so the output is
//! the same for a given seed whatever the thread count — except the measured wall
//! times. NEES and the covariance diagnostics are evaluated at the 200 report times
//! (not every step), so that the measured time per run is the estimator's own.

use crate::args::CompareArgs;
use crate::csv::Writer;
use crate::output::{Output, Target, check_distinct};
use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::Write as _;
use std::time::Instant;
use tdfilter::diagnostics::{Worst, covariance_diagnostics};
use tdfilter::run::{Recorded, Row, Sink, Thinning, run as run_rows};
use tdfilter::scenario::Validated;
use tdfilter::{Estimator, EstimatorSpec};

/// Number of points of the RMSE(t) curves.
const CURVE_POINTS: usize = 200;

/// splitmix64: the seed of run `r`.
pub fn run_seed(seed: u64, r: u64) -> u64 {
    let mut z = seed.wrapping_add(r.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What one estimator did on one run.
#[derive(Debug, Clone, Default)]
struct RunResult {
    diverged: bool,
    /// Squared error per curve point and component.
    sq: Vec<Vec<f64>>,
    /// Sum over all steps of the squared error per component.
    sq_sum: Vec<f64>,
    steps: usize,
    final_m: Vec<f64>,
    /// NEES at the curve points (NaN where P is not positive definite).
    nees: Vec<f64>,
    seconds: f64,
    worst: Worst,
}

fn nees(e: &[f64], p: &[f64]) -> f64 {
    let n = e.len();
    let pm = nalgebra::DMatrix::from_column_slice(n, n, p);
    match pm.cholesky() {
        Some(c) => {
            let ev = nalgebra::DVector::from_column_slice(e);
            let x = c.solve(&ev);
            ev.dot(&x)
        }
        None => f64::NAN,
    }
}

/// The Monte Carlo accumulator, a [`Sink`]: squared errors at every step, and at the
/// curve points a copy of the error and the covariances. Everything is allocated before
/// the run; NEES and the covariance diagnostics (which factorise matrices) are computed
/// afterwards, outside the timed loop.
struct Accumulator<'a> {
    n: usize,
    points: &'a [usize],
    next: usize,
    sq_sum: Vec<f64>,
    /// Per curve point: `t`, then `e` (n), `P` (n²), `Ptd` (n², NaN if absent), `P(t-h)` (n²).
    snapshots: Vec<f64>,
    final_m: Vec<f64>,
}

impl<'a> Accumulator<'a> {
    fn new(n: usize, points: &'a [usize]) -> Self {
        Self {
            n,
            points,
            next: 0,
            sq_sum: vec![0.0; n],
            snapshots: Vec::with_capacity(points.len() * Self::width(n)),
            final_m: vec![f64::NAN; n],
        }
    }

    fn width(n: usize) -> usize {
        1 + n + 3 * n * n
    }

    /// NEES and diagnostics from the snapshots, after the timed run.
    fn finish(self, diverged: bool, steps: usize, seconds: f64) -> RunResult {
        let n = self.n;
        let mut out = RunResult {
            diverged,
            sq_sum: self.sq_sum,
            steps,
            final_m: self.final_m,
            seconds,
            ..Default::default()
        };
        for s in self.snapshots.chunks_exact(Self::width(n)) {
            let (t, rest) = (s[0], &s[1..]);
            let (e, rest) = rest.split_at(n);
            let (p, rest) = rest.split_at(n * n);
            let (ptd, pd) = rest.split_at(n * n);
            let (ptd, pd) = (present(ptd), present(pd));
            out.sq.push(e.iter().map(|v| v * v).collect());
            out.nees.push(nees(e, p));
            out.worst.add(t, &covariance_diagnostics(n, p, ptd, pd));
        }
        out
    }
}

impl Sink for Accumulator<'_> {
    type Error = tdfilter::Error;
    fn row(&mut self, row: &Row<'_>) -> tdfilter::Result<()> {
        let (Some(f), Some(z)) = (row.estimate(0), row.truth) else {
            return Ok(());
        };
        for ((s, zi), mi) in self.sq_sum.iter_mut().zip(z).zip(f.m()) {
            *s += (zi - mi) * (zi - mi);
        }
        if self.points.get(self.next) == Some(&row.k) {
            self.next += 1;
            let nn = self.n * self.n;
            let snap = &mut self.snapshots;
            snap.push(row.t);
            snap.extend(z.iter().zip(f.m()).map(|(a, b)| a - b));
            snap.extend_from_slice(f.p());
            let absent = std::iter::repeat_n(f64::NAN, nn);
            match f.ptd() {
                Some(x) => snap.extend_from_slice(x),
                None => snap.extend(absent.clone()),
            }
            match f.p_delayed() {
                Some(x) => snap.extend_from_slice(x),
                None => snap.extend(absent),
            }
        }
        if self.points.last() == Some(&row.k) {
            self.final_m.copy_from_slice(f.m());
        }
        Ok(())
    }
}

/// A snapshot's matrix, unless it was recorded as absent (NaN).
fn present(x: &[f64]) -> Option<&[f64]> {
    x.first().is_some_and(|v| !v.is_nan()).then_some(x)
}

/// Every chosen estimator on one simulated record. An estimator that cannot be built
/// (e.g. `--particles 1`) is an error, not a divergence.
fn run_once(
    v: &Validated,
    seed: u64,
    choices: &[Estimator],
    (particles, stages): (usize, usize),
    points: &[usize],
) -> Result<Vec<RunResult>> {
    let steps = v.run.steps;
    let mut record = Recorded::new(v.model.dim(), v.model.obs_dim(), true);
    run_rows::<_, _, tdfilter::Error>(&mut v.simulation(seed)?, &mut [], steps, &mut record)
        .context("the simulation failed")?;
    choices
        .iter()
        .map(|&estimator| {
            let spec = EstimatorSpec::new(estimator, seed)
                .particles(particles)
                .stages(stages)
                .horizon(steps)
                .max_memory(v.run.max_memory);
            let mut filters = [v
                .estimator(spec)
                .with_context(|| format!("cannot build the {estimator} estimator"))?];
            let mut acc = Accumulator::new(v.model.dim(), points);
            let start = Instant::now();
            let outcome =
                run_rows::<_, _, tdfilter::Error>(&mut record, &mut filters, steps, &mut acc)?;
            let seconds = start.elapsed().as_secs_f64();
            let diverged = outcome.failures[0].is_some();
            Ok(acc.finish(diverged, steps + 1, seconds))
        })
        .collect()
}

/// Per-estimator summary over the runs that did not diverge.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Estimator name.
    pub name: String,
    /// Runs that did not diverge.
    pub ok_runs: usize,
    /// Fraction of runs that diverged.
    pub diverged: f64,
    /// RMSE at the curve points, per component.
    pub rmse_t: Vec<Vec<f64>>,
    /// RMSE over all steps and runs, per component.
    pub rmse_horizon: Vec<f64>,
    /// Mean and standard deviation of the final estimate, per component.
    pub final_mean: Vec<f64>,
    /// Standard deviation of the final estimate over runs.
    pub final_sd: Vec<f64>,
    /// Mean NEES at the final time (runs with positive definite P).
    pub nees_final: f64,
    /// Mean NEES over the curve points.
    pub nees_mean: f64,
    /// Runs whose final P was not positive definite.
    pub not_pd_final: usize,
    /// Mean wall time per run, seconds.
    pub seconds: f64,
    /// Median over runs of the worst `|Ptd_ij| / sqrt(P_ii P_jj(t-h))` (NaN without `Ptd`).
    pub ptd_ratio_median: f64,
    /// Fraction of runs in which that ratio exceeded 1.
    pub ptd_violated: f64,
    /// The smallest eigenvalue of `P` over all runs and times.
    pub min_eig_p: f64,
}

/// The statistics of one estimator over the runs, accumulated in run order (so the
/// result is the same whatever the thread count): memory independent of the number of
/// runs, except one number per run for the median of the worst `Ptd` ratio.
struct Stats {
    runs: usize,
    ok: usize,
    sq_t: Vec<Vec<f64>>,
    horizon: Vec<f64>,
    /// Welford's running mean and sum of squared deviations of the final estimate.
    final_mean: Vec<f64>,
    final_m2: Vec<f64>,
    nees_final: (f64, usize),
    nees_all: (f64, usize),
    seconds: f64,
    ptd_ratios: Vec<f64>,
    ptd_violated: usize,
    min_eig_p: f64,
}

impl Stats {
    fn new(n: usize, points: usize) -> Self {
        Self {
            runs: 0,
            ok: 0,
            sq_t: vec![vec![0.0; n]; points],
            horizon: vec![0.0; n],
            final_mean: vec![0.0; n],
            final_m2: vec![0.0; n],
            nees_final: (0.0, 0),
            nees_all: (0.0, 0),
            seconds: 0.0,
            ptd_ratios: Vec::new(),
            ptd_violated: 0,
            min_eig_p: f64::INFINITY,
        }
    }

    fn add(&mut self, r: &RunResult) {
        self.runs += 1;
        self.seconds += r.seconds;
        if !r.worst.ptd_bound_ratio.0.is_nan() {
            self.ptd_ratios.push(r.worst.ptd_bound_ratio.0);
        }
        if r.worst.ptd_bound_ratio.0 > 1.0 {
            self.ptd_violated += 1;
        }
        self.min_eig_p = self.min_eig_p.min(r.worst.min_eig_p.0);
        if r.diverged {
            return;
        }
        self.ok += 1;
        for (acc, sq) in self.sq_t.iter_mut().zip(&r.sq) {
            for (a, v) in acc.iter_mut().zip(sq) {
                *a += v;
            }
        }
        for (h, s) in self.horizon.iter_mut().zip(&r.sq_sum) {
            *h += s / r.steps as f64;
        }
        let k = self.ok as f64;
        for ((mean, m2), x) in self
            .final_mean
            .iter_mut()
            .zip(&mut self.final_m2)
            .zip(&r.final_m)
        {
            let delta = x - *mean;
            *mean += delta / k;
            *m2 += delta * (x - *mean);
        }
        if let Some(last) = r.nees.last().filter(|v| v.is_finite()) {
            self.nees_final.0 += last;
            self.nees_final.1 += 1;
        }
        for v in r.nees.iter().filter(|v| v.is_finite()) {
            self.nees_all.0 += v;
            self.nees_all.1 += 1;
        }
    }

    fn summary(self, name: &str) -> Summary {
        // No surviving run: every statistic over them is 0 / 0 = NaN ("no value"), never 0.
        let cnt = self.ok as f64;
        let nan_if_none = |v: f64| if self.ok == 0 { f64::NAN } else { v };
        let mean = |(sum, count): (f64, usize)| {
            if count == 0 {
                f64::NAN
            } else {
                sum / count as f64
            }
        };
        let runs = self.runs.max(1) as f64;
        Summary {
            name: name.to_owned(),
            ok_runs: self.ok,
            diverged: (self.runs - self.ok) as f64 / runs,
            rmse_t: self
                .sq_t
                .iter()
                .map(|p| p.iter().map(|s| (s / cnt).sqrt()).collect())
                .collect(),
            rmse_horizon: self.horizon.iter().map(|s| (s / cnt).sqrt()).collect(),
            final_mean: self.final_mean.iter().map(|&m| nan_if_none(m)).collect(),
            final_sd: self
                .final_m2
                .iter()
                .map(|m2| nan_if_none((m2 / (cnt - 1.0).max(1.0)).sqrt()))
                .collect(),
            nees_final: mean(self.nees_final),
            nees_mean: mean(self.nees_all),
            not_pd_final: self.ok - self.nees_final.1,
            seconds: self.seconds / runs,
            ptd_ratio_median: median(self.ptd_ratios),
            ptd_violated: self.ptd_violated as f64 / runs,
            min_eig_p: self.min_eig_p,
        }
    }
}

/// Runs are simulated in parallel in batches of this many, then added to the statistics
/// in run order and dropped.
const BATCH: u64 = 256;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// Run the command.
pub fn run(args: &CompareArgs) -> Result<()> {
    // Every output checked before any work; none may be the scenario or each other.
    let plan =
        |p: &Option<std::path::PathBuf>| p.as_deref().map(|p| Target::plan(Some(p))).transpose();
    let (csv, plot) = (plan(&args.output)?, plan(&args.plot)?);
    let outputs: Vec<(&str, &Target)> = [("-o", csv.as_ref()), ("--plot", plot.as_ref())]
        .into_iter()
        .filter_map(|(w, t)| t.map(|t| (w, t)))
        .collect();
    check_distinct(&[("scenario", &args.scenario)], &outputs)?;
    let v = crate::load_scenario(&args.scenario)?;
    let file = args.scenario.display().to_string();
    if v.truth.is_none() {
        bail!("{file}: compare needs a [truth] table");
    }
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    let choices = &args.filters;
    if choices.is_empty() {
        bail!("--filters: name at least one estimator");
    }
    let seed = args.seed.unwrap_or(v.run.seed);
    let steps = v.run.steps;
    let points = Thinning::new(steps, CURVE_POINTS).points();
    let end = v.run.t0 + steps as f64 * v.run.dt;
    let times = if args.times.is_empty() {
        let h = v.run.t0 + v.model.delay;
        if h < end { vec![h, end] } else { vec![end] }
    } else {
        args.times.clone()
    };
    let at: Vec<usize> = times
        .iter()
        .map(|t| {
            let k = ((t - v.run.t0) / v.run.dt).round();
            if !(0.0..=steps as f64).contains(&k) {
                bail!("--times: t = {t} is outside [t0, t0 + horizon]");
            }
            // the nearest curve point
            let k = k as usize;
            Ok(points
                .iter()
                .enumerate()
                .min_by_key(|(_, p)| p.abs_diff(k))
                .map_or(0, |(i, _)| i))
        })
        .collect::<Result<_>>()?;

    let bar = indicatif::ProgressBar::new(args.runs as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs ({eta} left)",
        )
        .map_err(|e| anyhow!("{e}"))?,
    );
    let wall = Instant::now();
    let n = v.model.dim();
    let mut stats: Vec<Stats> = choices
        .iter()
        .map(|_| Stats::new(n, points.len()))
        .collect();
    let runs = args.runs as u64;
    for first in (0..runs).step_by(BATCH as usize) {
        let batch: Vec<Result<Vec<RunResult>>> = (first..(first + BATCH).min(runs))
            .into_par_iter()
            .map(|r| {
                let s = run_seed(seed, r);
                let res = run_once(&v, s, choices, (args.particles, args.stages), &points)
                    .with_context(|| format!("run {r} (seed {s})"))?;
                bar.inc(1);
                Ok(res)
            })
            .collect();
        for results in batch {
            for (st, r) in stats.iter_mut().zip(&results?) {
                st.add(r);
            }
        }
    }
    bar.finish_and_clear();
    let total = wall.elapsed().as_secs_f64();

    let names = v.model.state_names();
    let summaries: Vec<Summary> = choices
        .iter()
        .zip(stats)
        .map(|(c, st)| st.summary(c.name()))
        .collect();
    let times: Vec<f64> = at
        .iter()
        .map(|&i| v.run.t0 + points[i] as f64 * v.run.dt)
        .collect();

    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(
            report(
                &file, &v, args, seed, &names, &summaries, &times, &at, total,
            )
            .as_bytes(),
        )
        .and_then(|()| stdout.flush())
        .context("standard output: cannot write")?;
    if let Some(csv) = &csv {
        let mut out = Output::open(csv)?;
        let mut header: Vec<String> = ["filter", "component"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend(times.iter().map(|t| format!("rmse_t={t}")));
        header.extend(
            [
                "rmse_horizon",
                "final_mean",
                "final_sd",
                "nees_final",
                "nees_mean",
                "diverged_fraction",
                "ptd_bound_ratio_median",
                "ptd_bound_violated_fraction",
                "min_eig_p",
                "seconds_per_run",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        let mut w = Writer::new(out.writer());
        w.header(&header)?;
        for s in &summaries {
            for (i, name) in names.iter().enumerate() {
                w.text(&s.name)?;
                w.text(name)?;
                let mut row: Vec<f64> = at.iter().map(|&p| s.rmse_t[p][i]).collect();
                row.extend([
                    s.rmse_horizon[i],
                    s.final_mean[i],
                    s.final_sd[i],
                    s.nees_final,
                    s.nees_mean,
                    s.diverged,
                    s.ptd_ratio_median,
                    s.ptd_violated,
                    s.min_eig_p,
                    s.seconds,
                ]);
                w.row(&row)?;
            }
        }
        w.flush()?;
        drop(w);
        out.finish()?;
    }
    if let Some(plot) = &plot {
        let first_param = v.model.n.min(n - 1);
        let curves: Vec<(String, Vec<f64>)> = summaries
            .iter()
            .map(|s| {
                (
                    s.name.clone(),
                    s.rmse_t.iter().map(|r| r[first_param]).collect(),
                )
            })
            .collect();
        let t: Vec<f64> = points
            .iter()
            .map(|&k| v.run.t0 + k as f64 * v.run.dt)
            .collect();
        let what = &names[first_param];
        crate::plot::draw_curves(
            plot,
            &format!("RMSE of {what} over {} runs ({file})", args.runs),
            &format!("RMSE({what})"),
            &t,
            &curves,
        )?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn report(
    file: &str,
    v: &Validated,
    args: &CompareArgs,
    seed: u64,
    names: &[String],
    summaries: &[Summary],
    times: &[f64],
    at: &[usize],
    total: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{file}: {} runs x {} steps (dt = {}, d = {}), seed {seed}, {} particles for pf; wall {total:.2} s",
        args.runs, v.run.steps, v.run.dt, v.run.delay_steps, args.particles
    );
    let truth = v
        .truth
        .as_ref()
        .map(|t| t.parameters.clone())
        .unwrap_or_default();
    for (p, val) in v.model.parameters.iter().zip(&truth) {
        let _ = writeln!(s, "  true {p} = {val}");
    }
    for sm in summaries {
        let _ = writeln!(
            s,
            "\n[{}] diverged {:.0}% | NEES final {:.3} (N = {}), mean {:.3}; final P not PD in {} runs | {:.4} s/run",
            sm.name,
            100.0 * sm.diverged,
            sm.nees_final,
            names.len(),
            sm.nees_mean,
            sm.not_pd_final,
            sm.seconds
        );
        let _ = writeln!(
            s,
            "  covariance: worst |Ptd_ij|/sqrt(P_ii P_jj(t-h)) median {:.3}, > 1 in {:.0}% of runs; min eigenvalue of P {:.4e}",
            sm.ptd_ratio_median,
            100.0 * sm.ptd_violated,
            sm.min_eig_p
        );
        let mut head = format!("  {:<10}", "component");
        for t in times {
            let _ = write!(head, " {:>12}", format!("rmse t={t}"));
        }
        let _ = write!(
            head,
            " {:>12} {:>12} {:>12}",
            "rmse all", "final mean", "final sd"
        );
        let _ = writeln!(s, "{head}");
        for (i, name) in names.iter().enumerate() {
            let mut line = format!("  {name:<10}");
            for &p in at {
                let _ = write!(line, " {:>12.5}", sm.rmse_t[p][i]);
            }
            let _ = write!(
                line,
                " {:>12.5} {:>12.5} {:>12.5}",
                sm.rmse_horizon[i], sm.final_mean[i], sm.final_sd[i]
            );
            let _ = writeln!(s, "{line}");
        }
    }
    s
}
