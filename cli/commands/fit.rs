//! `tdfilter fit`: the delay and constant parameters from a record, with their uncertainty
//! and plain warnings where the record does not identify them (docs/identification.md).

use crate::args::FitArgs;
use crate::csv::ObservationFile;
use crate::csv::Writer;
use crate::output::{Output, Target, check_distinct};
use anyhow::{Context, Result};
use serde_json::Value;
use tdfilter::studies::fit::{
    DelayEstimate, DelayKind, Fit, FitRequest, Fitted, Mle, Warning, WarningKind, parse_delays,
};

/// Run the command.
pub fn run(args: &FitArgs) -> Result<()> {
    if args.list {
        let (_, scenario, _) = crate::load_scenario_source(&args.scenario)?;
        let list = tdfilter::studies::fit::fittable(&scenario.system())?;
        use std::io::Write;
        let mut stdout = std::io::stdout().lock();
        for (name, what) in &list {
            writeln!(stdout, "{name:<20} {what}").context("standard output: cannot write")?;
        }
        return Ok(());
    }
    let Some(obs) = args.observations.as_deref() else {
        anyhow::bail!("--observations OBS.csv is needed (or --list)");
    };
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
    let save = args
        .save
        .as_deref()
        .map(|p| Target::plan(Some(p)))
        .transpose()?;
    let mut outputs = Vec::new();
    if let Some(c) = &csv {
        outputs.push(("-o", c));
    }
    if let Some(s) = &save {
        outputs.push(("--save", s));
    }
    if let Some(p) = &plot {
        outputs.push(("--plot", p));
    }
    check_distinct(
        &[("scenario", &args.scenario), ("observation file", obs)],
        &outputs,
    )?;
    // standard output carries one thing: a CSV or the fitted model there, not the table too
    let stdout_taken = outputs.iter().find(|(_, t)| **t == Target::Stdout);
    if let (Some((flag, _)), true) = (stdout_taken, args.json) {
        anyhow::bail!("--json and {flag} - both write standard output: give {flag} a file");
    }
    let started = std::time::Instant::now();
    let (text, _, v) = crate::load_scenario_source(&args.scenario)?;
    let (mut source, steps) = ObservationFile::open(obs, &v)?;
    let record_dt = source.grid().1;
    let dt = v.delay_step(record_dt);
    let record = source.read_record()?;
    source.report_missing();
    let mut delays = args
        .delay
        .iter()
        .map(|text| {
            let (kind, spec) = named_delay(text)?;
            Ok((kind, parse_delays(spec, dt, kind)?))
        })
        .collect::<Result<Vec<_>>>()?;
    if let Some(tau) = &args.input_delay {
        delays.push((DelayKind::Input, parse_delays(tau, dt, DelayKind::Input)?));
    }
    let request = FitRequest {
        constants: args
            .fit
            .iter()
            .map(|s| s.parse())
            .collect::<tdfilter::Result<_>>()?,
        delays,
        residuals: args.residuals,
        without_delay: args
            .without_delay
            .as_deref()
            .map(|term| match DelayKind::parse_name(term) {
                Some(k) if k.is_state() => Ok(k),
                _ => Err(anyhow::anyhow!(
                    "--without-delay {term}: expected a state delay's term, h or h2, h3, .."
                )),
            })
            .transpose()?,
        estimator_named: args.est.estimator.is_some() || v.estimator_named,
    };
    if request.delays.len() > 1 {
        for (given, flag) in [
            (args.output.is_some(), "-o"),
            (args.plot.is_some(), "--plot"),
        ] {
            if given {
                anyhow::bail!(
                    "{flag} is not available with a joint profile of two delays yet: profile one delay at a time for it"
                );
            }
        }
    }
    let spec = crate::estimator_spec(&v, &args.est, v.run.seed, steps)?;
    let fit = request
        .prepare(&v, record, spec)
        .with_context(|| format!("{}", args.scenario.display()))?;
    let stop = std::sync::atomic::AtomicBool::new(false);
    let fitted = std::thread::scope(|scope| {
        scope.spawn(|| progress(&fit, &stop));
        let fitted = fit.run();
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        fitted
    })?;
    let evaluations = fit.problem().evaluations();
    let seconds = started.elapsed().as_secs_f64();
    let report = fitted.to_json(evaluations, seconds);
    if let Some(target) = &save {
        let fitted_text =
            tdfilter::io::fitted::fitted_scenario(&text, &fit.model(&fitted), &report)
                .with_context(|| format!("{}", args.scenario.display()))?;
        let mut out = Output::open(target)?;
        out.writer()
            .write_all(fitted_text.as_bytes())
            .with_context(|| format!("{}: cannot write", target.name()))?;
        out.finish()?;
    }
    let delays = fit.delays();
    let summary = fitted.report();
    let mut warnings = summary.warnings.clone();
    let kind = fit.kind();
    if let Fitted::Profile { points, .. } = &fitted {
        if let Some(target) = &csv {
            write_profile(target, kind, &summary.names, points)?;
        }
        if let (Some(target), Some(d)) = (&plot, &summary.delay) {
            let title = format!(
                "{}: profile log-likelihood of {} ({})",
                summary.estimator,
                kind.noun(),
                obs.display()
            );
            crate::figure::draw_profile(target, &title, kind, delays, &summary.loglik, d)?;
        } else if plot.is_some() {
            warnings.push(Warning::new(
                WarningKind::Notice,
                "--plot draws the delay profile: give --delay LO:HI or --input-delay LO:HI",
            ));
        }
    }
    {
        use std::io::Write;
        let mut stdout = std::io::stdout().lock();
        if stdout_taken.is_some() {
            Ok(())
        } else if args.json {
            writeln!(stdout, "{report}")
        } else {
            print_table(&mut stdout, &report, &summary.delay, delays, steps, record_dt, obs).and_then(
                |()| match (&fitted, fit.second()) {
                    (Fitted::Joint(joint), Some((second, taus))) => match &joint.second_delay {
                        Some(d) => writeln!(
                            stdout,
                            "{:<14} {:.6}   95% LR interval [{}, {}]   ({} candidates, {} maximised out; the pair's 95% region: loglik >= {:.6})",
                            if second == DelayKind::Input { "input delay".to_owned() } else { format!("delay {}", second.symbol()) },
                            d.estimate,
                            d.ci95.0.map_or(format!("open ({})", taus[0]), |v| format!("{v:.6}")),
                            d.ci95.1.map_or(format!("open ({})", taus[taus.len() - 1]), |v| format!("{v:.6}")),
                            taus.len(),
                            kind.symbol(),
                            joint.region_threshold()
                        ),
                        None => Ok(()),
                    },
                    _ => Ok(()),
                },
            )
        }
        .and_then(|()| stdout.flush())
        .context("standard output: cannot write")?;
    }
    for w in &warnings {
        crate::note!("warning: {w}");
    }
    let at = match (&fitted, fit.second()) {
        (Fitted::Joint(joint), Some((second, taus))) => format!(
            "({}, {}) = ({}, {})",
            kind.symbol(),
            second.symbol(),
            // the grid's times, to the digits that are its own
            tdfilter::error::Time(summary.delay.as_ref().map_or(delays[0], |d| d.grid_best.0)),
            tdfilter::error::Time(
                joint
                    .second_delay
                    .as_ref()
                    .map_or(taus[0], |d| d.grid_best.0)
            )
        ),
        _ => {
            let symbol = kind.symbol();
            match &summary.delay {
                Some(d) => format!("{symbol}^ = {}", d.estimate),
                // one candidate: the delay held there
                None => format!("{symbol} = {}", delays[0]),
            }
        }
    };
    crate::note!(
        "{}: log-likelihood {} at {at}, {evaluations} evaluations in {seconds:.2} s",
        summary.estimator,
        summary.mle.evaluation.loglik,
    );
    Ok(())
}

/// `--delay [NAME=]CANDIDATES`: the delay it names (`h` without a name) and its candidates' text.
fn named_delay(text: &str) -> Result<(DelayKind, &str)> {
    match text.split_once('=') {
        None => Ok((DelayKind::State, text)),
        Some((name, spec)) => match DelayKind::parse_name(name) {
            Some(kind) if kind.is_state() => Ok((kind, spec)),
            _ => anyhow::bail!(
                "--delay {text}: `{name}` names no state delay (h, or h2, h3, .. for the [[model.delayed]] terms; the dead time is --input-delay)"
            ),
        },
    }
}

fn write_profile(
    target: &Target,
    kind: DelayKind,
    names: &[String],
    points: &[(f64, tdfilter::Result<Mle>)],
) -> Result<()> {
    let mut out = Output::open(target)?;
    let name = target.name();
    {
        let mut w = Writer::new(out.writer());
        let mut header = vec![kind.column().to_string(), "loglik".to_string()];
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
    out: &mut dyn std::io::Write,
    report: &Value,
    delay: &Option<DelayEstimate>,
    delays: &[f64],
    steps: usize,
    dt: f64,
    obs: &std::path::Path,
) -> std::io::Result<()> {
    let f = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.6}"));
    writeln!(
        out,
        "fit: {} on {} ({steps} samples of dt = {dt})",
        report["estimator"].as_str().unwrap_or(""),
        obs.display()
    )?;
    if let Some(d) = delay {
        use tdfilter::error::Time; // a grid's times, to the digits that are its own
        let end = |e: Option<f64>, edge: f64| {
            e.map_or(format!("open ({})", Time(edge)), |v| format!("{v:.6}"))
        };
        writeln!(
            out,
            "{}    {:.6}   95% LR interval [{}, {}]   ({} candidates {}..{}; best candidate {} at loglik {:.6}{})",
            match report["profiled"].as_str() {
                Some("input_delay") => "input delay".to_owned(),
                Some(p) if p.starts_with("delay") && p.len() > 5 && !p.contains(',') =>
                    format!("delay h{:<4}", &p[5..]),
                _ => "delay      ".to_owned(),
            },
            d.estimate,
            end(d.ci95.0, delays[0]),
            end(d.ci95.1, delays[delays.len() - 1]),
            delays.len(),
            Time(delays[0]),
            Time(delays[delays.len() - 1]),
            Time(d.grid_best.0),
            d.grid_best.1,
            if d.refined {
                ", refined by a parabola"
            } else {
                ""
            }
        )?;
    }
    if let Some(params) = report["parameters"].as_object() {
        for (name, p) in params {
            let ci = p["ci95"]
                .as_array()
                .map_or("-".to_string(), |c| format!("[{}, {}]", f(&c[0]), f(&c[1])));
            writeln!(
                out,
                "{name:<14} {}   se {}   95% {ci}   {}",
                f(&p["estimate"]),
                f(&p["se"]),
                match (p["method"].as_str(), p["boundary"].as_str()) {
                    (Some("online"), _) => "online (filtered at T)".to_string(),
                    (_, Some(b)) => format!("maximum likelihood, ON A BOUNDARY: {b}"),
                    _ => "maximum likelihood".to_string(),
                }
            )?;
        }
    }
    writeln!(
        out,
        "loglik         {}   ({} samples{}; {} evaluations, {:.2} s)",
        f(&report["loglik"]),
        report["nobs"],
        match report["burn_in"].as_u64() {
            Some(b) if b > 0 => format!(", the first {b} left out (diffuse start)"),
            _ => String::new(),
        },
        report["evaluations"],
        report["seconds"].as_f64().unwrap_or(0.0)
    )?;
    writeln!(
        out,
        "aic            {}   bic {}   ({} fitted quantities; start {})",
        f(&report["aic"]),
        f(&report["bic"]),
        report["fitted"],
        report["start"].as_str().unwrap_or("")
    )?;
    let w = &report["without_delay"];
    if w.is_object() {
        writeln!(
            out,
            "without delay  loglik {}   aic {}   bic {}   ({} fitted{})   LR 2(l - l0) = {} on {} df, p {} {} {}",
            f(&w["loglik"]),
            f(&w["aic"]),
            f(&w["bic"]),
            w["fitted"],
            w["profiled_again"]
                .as_f64()
                .map(|v| (w["again"].as_str().unwrap_or("delay").to_owned(), v))
                .or_else(|| w["input_delay"]
                    .as_f64()
                    .map(|v| ("input_delay".to_owned(), v)))
                .map_or(String::new(), |(again, v)| format!(
                    ", {} profiled again: {v}",
                    again.replace('_', " ")
                )),
            f(&w["lr_statistic"]),
            w["df"],
            if w["approximate"] == true { "≈" } else { "=" },
            w["p_value"]
                .as_f64()
                .map_or("-".into(), |p| format!("{p:.3e}")),
            if w["approximate"] == true {
                "(approximate: the delay is not identified without its delayed term)"
            } else {
                ""
            }
        )?;
    }
    if let Some(components) = report["residuals"]["components"].as_array() {
        for (c, r) in components.iter().enumerate() {
            writeln!(
                out,
                "residuals y{}   mean {} (se {:.4})   variance {} (se {:.4})   Ljung-Box Q({}) = {} p = {}",
                c + 1,
                f(&r["mean"]),
                1.0 / r["n"].as_f64().unwrap_or(1.0).sqrt(),
                f(&r["variance"]),
                (2.0 / r["n"].as_f64().unwrap_or(1.0)).sqrt(),
                report["residuals"]["lags"],
                f(&r["ljung_box"]),
                f(&r["p_value"])
            )?;
        }
    }
    Ok(())
}

/// A progress bar on stderr (a terminal only, as `simulate`'s) for fits that take more than
/// a second: the candidates done of the fit's total and the likelihood evaluations so far,
/// until `stop`.
fn progress(fit: &Fit, stop: &std::sync::atomic::AtomicBool) {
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
            let b = indicatif::ProgressBar::new(fit.total() as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} candidates, {msg} likelihood evaluations ({eta} left)",
            ) {
                b.set_style(style);
            }
            b
        });
        b.set_position(fit.candidates_done() as u64);
        b.set_message(fit.problem().evaluations().to_string());
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}
