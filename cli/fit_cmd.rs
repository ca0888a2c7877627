//! `tdfilter fit`: the delay and constant parameters from a record, with their uncertainty
//! and plain warnings where the record does not identify them (docs/identification.md).

use crate::args::FitArgs;
use crate::csv::Writer;
use crate::filter_cmd::Record as CsvRecord;
use crate::output::{Output, Target, check_distinct};
use anyhow::{Context, Result, anyhow, bail};
use serde_json::{Value, json};
use tdfilter::fit::{Constant, DelayEstimate, HALF_CHI2_95, Mle, Problem, Record, delay_estimate};

/// Run the command.
pub fn run(args: &FitArgs) -> Result<()> {
    let csv = args
        .output
        .as_deref()
        .map(|p| Target::plan(Some(p)))
        .transpose()?;
    let plot = args
        .plot
        .as_deref()
        .map(|p| Target::plan(Some(p)))
        .transpose()?;
    let mut outputs = Vec::new();
    if let Some(c) = &csv {
        outputs.push(("-o", c));
    }
    if let Some(p) = &plot {
        outputs.push(("--plot", p));
    }
    check_distinct(
        &[
            ("scenario", &args.scenario),
            ("observation file", &args.observations),
        ],
        &outputs,
    )?;
    let started = std::time::Instant::now();
    let (scenario, v) = crate::load_scenario_source(&args.scenario)?;
    let obs = &args.observations;
    let (mut source, steps) = CsvRecord::open(obs, &v)?;
    let (t0, dt) = source.grid();
    let y = source.read_all(steps)?;
    source.report_missing(obs, steps);
    let record = Record::new(t0, dt, v.model.obs_dim(), y)?;
    let constants: Vec<Constant> = args
        .fit
        .iter()
        .map(|s| s.parse())
        .collect::<tdfilter::Result<_>>()?;
    let spec = crate::estimator_spec(
        &v,
        args.est.estimator,
        args.est.particles,
        v.run.seed,
        steps,
        args.est.max_memory,
        args.est.stages,
    );
    let problem = Problem::new(&scenario, record, spec, constants.clone())
        .with_context(|| format!("{}", args.scenario.display()))?;
    let delays = match &args.delay {
        Some(range) => candidates(range, dt)?,
        None => vec![v.model.delay],
    };

    let stop = std::sync::atomic::AtomicBool::new(false);
    let points = std::thread::scope(|scope| {
        scope.spawn(|| progress(&problem, &stop, delays.len()));
        let points = problem.profile(&delays);
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        points
    })?;

    let mut warnings = Vec::new();
    let loglik: Vec<f64> = points
        .iter()
        .map(|(_, r)| {
            r.as_ref()
                .map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)
        })
        .collect();
    let failed: Vec<(f64, String)> = points
        .iter()
        .filter_map(|(h, r)| r.as_ref().err().map(|e| (*h, e.to_string())))
        .collect();
    if let Some((h, e)) = failed.first() {
        warnings.push(format!(
            "{} of {} candidate delays: the estimator failed (log-likelihood -inf), first at h = {h}: {e}",
            failed.len(),
            delays.len()
        ));
    }
    let Some(best) = (0..loglik.len())
        .filter(|&i| loglik[i].is_finite())
        .max_by(|&a, &b| loglik[a].total_cmp(&loglik[b]))
    else {
        bail!(
            "the estimator failed at every candidate delay: {}",
            failed.first().map_or("", |f| f.1.as_str())
        );
    };
    let mle: &Mle = points[best].1.as_ref().map_err(|e| anyhow!("{e}"))?;
    let delay = args
        .delay
        .as_ref()
        .and_then(|_| delay_estimate(&delays, &loglik));
    if let Some(d) = &delay {
        delay_warnings(d, &delays, &mut warnings);
    }
    let names: Vec<String> = constants.iter().map(ToString::to_string).collect();
    identifiability_warnings(&names, mle, &points, &delay, &mut warnings);

    // The parameters: fitted constants (MLE, Wald intervals) and the online estimates.
    let mut parameters = serde_json::Map::new();
    for (i, name) in names.iter().enumerate() {
        let se = mle.se.as_ref().map(|s| s[i]);
        parameters.insert(
            name.clone(),
            json!({
                "estimate": mle.values[i],
                "se": se,
                "ci95": se.map(|s| [mle.values[i] - 1.96 * s, mle.values[i] + 1.96 * s]),
                "method": "mle",
            }),
        );
    }
    for (name, m, var) in &mle.evaluation.online {
        let sd = var.max(0.0).sqrt();
        parameters.insert(
            name.clone(),
            json!({
                "estimate": m,
                "se": sd,
                "ci95": [m - 1.96 * sd, m + 1.96 * sd],
                "method": "online",
            }),
        );
    }
    let estimator = spec.estimator.name();
    let seconds = started.elapsed().as_secs_f64();
    let report = json!({
        "estimator": estimator,
        "loglik": mle.evaluation.loglik,
        "delay": delay.as_ref().map(|d| json!({
            "estimate": d.estimate,
            "ci95": [d.ci95.0, d.ci95.1],
            "grid": delays,
            "loglik": loglik.iter().map(|l| if l.is_finite() { json!(l) } else { Value::Null }).collect::<Vec<_>>(),
        })),
        "parameters": parameters,
        "evaluations": problem.evaluations(),
        "seconds": seconds,
    });

    if let Some(target) = &csv {
        write_profile(target, &names, &points)?;
    }
    if let (Some(target), Some(d)) = (&plot, &delay) {
        let title = format!(
            "{estimator}: profile log-likelihood of the delay ({})",
            obs.display()
        );
        crate::plot::draw_profile(target, &title, &delays, &loglik, d)?;
    } else if plot.is_some() {
        warnings.push("--plot draws the delay profile: give --delay LO:HI".into());
    }
    if args.json {
        println!("{report}");
    } else {
        print_table(&report, &delay, &delays, steps, dt, obs);
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{estimator}: log-likelihood {} at {}, {} evaluations in {seconds:.2} s",
        mle.evaluation.loglik,
        delay
            .as_ref()
            .map_or(format!("h = {}", v.model.delay), |d| format!(
                "h^ = {}",
                d.estimate
            )),
        problem.evaluations()
    );
    Ok(())
}

/// `LO:HI[:STEP]` as candidate delays, each a whole number of steps `dt`.
fn candidates(range: &str, dt: f64) -> Result<Vec<f64>> {
    let parts: Vec<&str> = range.split(':').collect();
    let num = |s: &str, what: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| anyhow!("--delay {range}: {what} `{s}` is not a number"))
    };
    let (lo, hi, step) = match parts.as_slice() {
        [lo, hi] => (num(lo, "LO")?, num(hi, "HI")?, dt),
        [lo, hi, step] => (num(lo, "LO")?, num(hi, "HI")?, num(step, "STEP")?),
        _ => bail!("--delay {range}: expected LO:HI or LO:HI:STEP"),
    };
    tdfilter::fit::candidates(lo, hi, step, dt).with_context(|| format!("--delay {range}"))
}

/// What the profile says plainly: flat, or its interval open at an end of the range.
fn delay_warnings(d: &DelayEstimate, delays: &[f64], warnings: &mut Vec<String>) {
    let (lo, hi) = (delays[0], delays[delays.len() - 1]);
    if d.flat {
        warnings.push(format!(
            "the delay is not identified: the profile is flat within the 95 % likelihood-ratio threshold across {lo}..{hi} (the estimate is only the highest point)"
        ));
        return;
    }
    if d.ci95.0.is_none() {
        warnings.push(format!(
            "the 95 % interval of the delay is open at the lower end of the range ({lo}): it may extend below; widen --delay"
        ));
    }
    if d.ci95.1.is_none() {
        warnings.push(format!(
            "the 95 % interval of the delay is open at the upper end of the range ({hi}): it may extend above; widen --delay"
        ));
    }
}

/// A singular Hessian, correlated constants, and constants (or online estimates) that move
/// with the delay inside its interval: the record cannot separate them.
fn identifiability_warnings(
    names: &[String],
    mle: &Mle,
    points: &[(f64, tdfilter::Result<Mle>)],
    delay: &Option<DelayEstimate>,
    warnings: &mut Vec<String>,
) {
    if !names.is_empty() && mle.se.is_none() {
        warnings.push(format!(
            "the observed information (-Hessian of the log-likelihood) at the optimum is not positive definite: {} not identified by this record (no standard errors)",
            names.join(", ")
        ));
    }
    if let Some(c) = &mle.correlation {
        for i in 0..names.len() {
            for j in 0..i {
                if c[(i, j)].abs() > 0.95 {
                    warnings.push(format!(
                        "{} and {} are correlated {:.3}: the record barely separates them (only a combination is well determined)",
                        names[j], names[i], c[(i, j)]
                    ));
                }
            }
        }
    }
    let Some(d) = delay.as_ref().filter(|d| !d.flat) else {
        return;
    };
    let cut = d.loglik - HALF_CHI2_95;
    let inside: Vec<&Mle> = points
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .filter(|m| m.evaluation.loglik >= cut)
        .collect();
    let mut moves = |name: &str, value: &dyn Fn(&Mle) -> f64, sd: f64| {
        let (lo, hi) = inside
            .iter()
            .map(|m| value(m))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if hi - lo > 2.0 * sd && sd > 0.0 {
            warnings.push(format!(
                "{name} and the delay are confounded: over the delay's 95 % interval the best {name} moves from {lo:.4} to {hi:.4}, more than twice its own uncertainty ({sd:.4}); the record identifies a combination of the two (docs/identification.md)"
            ));
        }
    };
    for (i, name) in names.iter().enumerate() {
        if let Some(se) = &mle.se {
            moves(name, &|m: &Mle| m.values[i], se[i]);
        }
    }
    for (j, (name, _, var)) in mle.evaluation.online.iter().enumerate() {
        moves(
            name,
            &|m: &Mle| m.evaluation.online[j].1,
            var.max(0.0).sqrt(),
        );
    }
}

fn write_profile(
    target: &Target,
    names: &[String],
    points: &[(f64, tdfilter::Result<Mle>)],
) -> Result<()> {
    let mut out = Output::open(target)?;
    let name = target.name();
    {
        let mut w = Writer::new(out.writer());
        let mut header = vec!["delay".to_string(), "loglik".to_string()];
        header.extend(names.iter().cloned());
        w.header(&header)?;
        for (h, r) in points {
            let mut row = vec![*h];
            match r {
                Ok(m) => {
                    row.push(m.evaluation.loglik);
                    row.extend(&m.values);
                }
                Err(_) => row.extend(std::iter::repeat_n(f64::NAN, names.len() + 1)),
            }
            w.row(&row)
                .with_context(|| format!("{name}: cannot write"))?;
        }
        w.flush().with_context(|| format!("{name}: cannot write"))?;
    }
    out.finish()
}

fn print_table(
    report: &Value,
    delay: &Option<DelayEstimate>,
    delays: &[f64],
    steps: usize,
    dt: f64,
    obs: &std::path::Path,
) {
    let f = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.6}"));
    println!(
        "fit: {} on {} ({steps} steps of dt = {dt})",
        report["estimator"].as_str().unwrap_or(""),
        obs.display()
    );
    if let Some(d) = delay {
        let end =
            |e: Option<f64>, edge: f64| e.map_or(format!("open ({edge})"), |v| format!("{v:.6}"));
        println!(
            "delay          {:.6}   95% LR interval [{}, {}]   ({} candidates {}..{})",
            d.estimate,
            end(d.ci95.0, delays[0]),
            end(d.ci95.1, delays[delays.len() - 1]),
            delays.len(),
            delays[0],
            delays[delays.len() - 1]
        );
    }
    if let Some(params) = report["parameters"].as_object() {
        for (name, p) in params {
            let ci = p["ci95"]
                .as_array()
                .map_or("-".to_string(), |c| format!("[{}, {}]", f(&c[0]), f(&c[1])));
            println!(
                "{name:<14} {}   se {}   95% {ci}   {}",
                f(&p["estimate"]),
                f(&p["se"]),
                match p["method"].as_str() {
                    Some("online") => "online (filtered at T)",
                    _ => "maximum likelihood",
                }
            );
        }
    }
    println!(
        "loglik         {}   ({} evaluations, {:.2} s)",
        f(&report["loglik"]),
        report["evaluations"],
        report["seconds"].as_f64().unwrap_or(0.0)
    );
}

/// A spinner with the count of evaluations on stderr (a terminal only) for fits that take
/// more than a second, until `stop`.
fn progress(problem: &Problem, stop: &std::sync::atomic::AtomicBool, candidates: usize) {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return;
    }
    let start = std::time::Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
        if start.elapsed().as_secs_f64() < 1.0 {
            continue;
        }
        let b = bar.get_or_insert_with(|| {
            let b = indicatif::ProgressBar::new_spinner();
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} {spinner} {pos} likelihood evaluations ({msg})",
            ) {
                b.set_style(style);
            }
            b.set_message(format!("{candidates} candidate delays"));
            b
        });
        b.set_position(problem.evaluations() as u64);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}
