//! What a fit warns of, by kind (identification, boundary, grid, approximation,
//! misspecification, notice), and the sentences that say it.

use super::*;

/// What a warning of `fit` says about the estimates: the JSON's `warning_kinds`, and the
/// Python warning class of the same name (`IdentificationWarning`, …; `FitNotice` for
/// [`WarningKind::Notice`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum WarningKind {
    /// The record does not identify a quantity (flat profile, confounded or correlated
    /// quantities, a singular information matrix, a constant input).
    Identification,
    /// An interval open at an end of the candidates, or an optimum on a constraint's edge.
    Boundary,
    /// The candidate grid is too coarse, or has holes where the estimator failed.
    Grid,
    /// The likelihood is only approximate (a Theorem 1 filter's, a Monte Carlo estimate,
    /// moments no Gaussian law has).
    Approximation,
    /// The model misses structure the record has (autocorrelated normalised
    /// innovations): its estimates answer a question about the wrong model.
    Misspecification,
    /// How the fit went, not a doubt about its estimates (evaluations the optimiser's
    /// simplex stepped onto and the estimator refused).
    Notice,
}

crate::names::named!(WarningKind, "warning kind" {
    Identification => "identification", "the record does not identify a quantity";
    Boundary => "boundary", "an interval open at an end, or an optimum on a constraint's edge";
    Grid => "grid", "the candidate grid is too coarse or has holes";
    Approximation => "approximation", "the likelihood used is approximate";
    Misspecification => "misspecification", "the residual checks find structure the model misses";
    Notice => "notice", "how the fit went, not a doubt about its estimates";
});

/// One of `fit`'s warnings: its sentence and what kind of doubt it raises.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// What it says about the estimates.
    pub kind: WarningKind,
    /// The sentence.
    pub message: String,
}

impl Warning {
    /// A warning of `kind` saying `message`.
    pub fn new(kind: WarningKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// What the profile says plainly: flat, or its interval open at an end of the range.
pub(super) fn delay_warnings(
    d: &DelayEstimate,
    delays: &[f64],
    dt: f64,
    kind: DelayKind,
    warnings: &mut Vec<Warning>,
) {
    let (lo, hi) = (Time(delays[0]), Time(delays[delays.len() - 1]));
    let one_step = |h: f64| (h - dt).abs() <= 1e-9 * dt;
    if d.flat {
        warnings.push(Warning::new(WarningKind::Identification, format!(
            "{} is not identified: the profile is flat within the 95 % likelihood-ratio threshold across {lo}..{hi} (the estimate is only the highest point)",
            kind.noun()
        )));
        return;
    }
    let best = delays.iter().position(|&h| h == d.grid_best.0);
    let neighbours_one_step_away = best.is_some_and(|i| {
        let gap = |a: f64, b: f64| ((a - b).abs() - dt).abs() <= 1e-9 * dt;
        (i == 0 || gap(delays[i], delays[i - 1]))
            && (i + 1 == delays.len() || gap(delays[i], delays[i + 1]))
    });
    if d.coarse && neighbours_one_step_away && kind == DelayKind::Input {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the profile of {} falls by more than the 95 % threshold within one step of the best candidate {}: profile a grid finer than dt = {} around it (a dead time may lie between samples, model.md §12)",
            kind.noun(),
            Time(d.grid_best.0),
            Time(dt)
        )));
    } else if d.coarse && neighbours_one_step_away {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the profile of {} falls by more than the 95 % threshold within one step of the best candidate {}: the delay is resolved only to the step dt = {} (a finer grid needs a finer dt, with the record's samples missing in between)",
            kind.noun(),
            Time(d.grid_best.0),
            Time(dt)
        )));
    } else if d.coarse {
        warnings.push(Warning::new(WarningKind::Grid, format!(
            "the candidate grid is too coarse to locate the peak of the profile of {}: neither neighbour of the best candidate {} lies within the 95 % threshold, so the interval holds one candidate; profile a finer grid around it",
            kind.noun(),
            Time(d.grid_best.0)
        )));
    }
    if d.ci95.0.is_none() && one_step(delays[0]) && kind == DelayKind::State {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of the delay is open at one step (dt = {lo}), the shortest delay the grid has: the record may prefer a shorter delay or none (fit --without-delay compares the model without the delayed term)"
        )));
    } else if d.ci95.0.is_none() {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of {} is open at the lower end of the range ({lo}): it may extend below; widen the range of candidates ({})",
            kind.noun(),
            kind.option()
        )));
    }
    if d.ci95.1.is_none() {
        warnings.push(Warning::new(WarningKind::Boundary, format!(
            "the 95 % interval of {} is open at the upper end of the range ({hi}): it may extend above; widen the range of candidates ({})",
            kind.noun(),
            kind.option()
        )));
    }
}

#[cfg(feature = "optimise")]
impl Problem {
    /// How this problem's fit can leave out a first sample that carries a constant's
    /// information: the `ekf`'s diffuse start (model.md §2, "The start"), named for the
    /// estimator at hand or as the `ekf`'s; `None` once the start is diffuse (the first
    /// sample after its burn-in is an ordinary one).
    pub(super) fn first_sample_remedy(&self) -> Option<&'static str> {
        let every_start = self.spec.estimator.descriptor().supports().every_start;
        match (self.prior.start(), every_start) {
            (crate::model::Start::Diffuse, _) => None,
            (_, true) => Some("[filter] start = \"diffuse\""),
            (_, false) => Some("the ekf's diffuse start ([filter] start = \"diffuse\")"),
        }
    }
}

/// The constants whose observed information rests on one sample (model.md §9,
/// "Information that rests on one sample"): more than [`ONE_SAMPLE_SHARE`] of it in the
/// sample of `shares`, so that the standard error says what that sample says, not the
/// record.
#[cfg(feature = "optimise")]
pub(super) fn one_sample_warnings(
    names: &[String],
    mle: &Mle,
    shares: &[Option<InformationShare>],
    remedy: Option<&str>,
    warnings: &mut Vec<Warning>,
) {
    for (i, name) in names.iter().enumerate() {
        let Some(s) = shares.get(i).copied().flatten() else {
            continue;
        };
        if mle.se.get(i).is_none_or(Option::is_none) || s.share <= ONE_SAMPLE_SHARE {
            continue;
        }
        let how_much = if s.share >= 1.0 {
            "all of its observed information (the rest of the record is flat in it or curves the other way)".to_string()
        } else {
            format!("{:.0} % of its observed information", 100.0 * s.share)
        };
        let what_to_do = match remedy.filter(|_| s.first) {
            Some(remedy) => format!(
                "; it is the first sample, which the start's law alone predicts (with a small p0 it measures {name} by itself): {remedy} leaves it out of the likelihood, or fix {name}"
            ),
            None => format!("; fix {name}, or see whether that sample is an outlier"),
        };
        warnings.push(Warning::new(WarningKind::Identification, format!(
            "{name} = {} rests on one sample: the sample at t = {} carries {how_much} (the curvature of the log-likelihood in {name}, the others held, model.md §9), so its standard error is that sample's, not the record's, and the other constants' intervals take {name} as located{what_to_do}",
            Num(mle.values[i]),
            Num(s.time),
        )));
    }
}

/// A singular Hessian, correlated constants, and constants (or online estimates) that move
/// with the delay inside its interval: the record cannot separate them.
pub(super) fn identifiability_warnings(
    names: &[String],
    mle: &Mle,
    points: &[(f64, Result<Mle>)],
    delay: &Option<DelayEstimate>,
    warnings: &mut Vec<Warning>,
) {
    let refused: usize = points
        .iter()
        .filter_map(|(_, r)| r.as_ref().ok())
        .map(|m| m.refused.0)
        .sum();
    if refused > 0 {
        let first = points
            .iter()
            .filter_map(|(_, r)| r.as_ref().ok())
            .find_map(|m| m.refused.1.clone())
            .unwrap_or_default();
        warnings.push(Warning::new(WarningKind::Notice, format!(
            "{refused} likelihood evaluations of the optimiser were refused or diverged (counted as infinitely unlikely), first: {first}"
        )));
    }
    for (i, name) in names.iter().enumerate() {
        if let Some(Some(why)) = mle.boundary.get(i) {
            warnings.push(Warning::new(WarningKind::Boundary, format!(
                "{name} = {} is on a boundary, not at an interior optimum: {why}; it has no standard error",
                Num(mle.values[i])
            )));
        }
    }
    if mle.noisy && !names.is_empty() {
        warnings.push(Warning::new(WarningKind::Approximation, format!(
            "the particle filter's log-likelihood is a Monte Carlo estimate, noisy in the constants: its curvature gives no standard error for {} (use ekf or erlang-chain for intervals)",
            names.join(", ")
        )));
    }
    // interior constants (not on a boundary) left without a standard error
    let lacking: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|&(i, _)| {
            mle.boundary.get(i).is_none_or(Option::is_none)
                && mle.se.get(i).is_none_or(Option::is_none)
        })
        .map(|(_, n)| n.as_str())
        .collect();
    if !mle.noisy && !lacking.is_empty() {
        warnings.push(Warning::new(WarningKind::Identification, format!(
            "the observed information (-Hessian of the log-likelihood) at the optimum is not positive definite in {}: not identified by this record (no standard errors)",
            lacking.join(", ")
        )));
    }
    if let Some(c) = &mle.correlation {
        for i in 0..names.len() {
            for j in 0..i {
                if c[(i, j)].abs() > 0.95 && c[(i, j)].is_finite() {
                    warnings.push(Warning::new(WarningKind::Identification, format!(
                        "{} and {} are correlated {:.3}: the record barely separates them (only a combination is well determined)",
                        names[j], names[i], c[(i, j)]
                    )));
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
            warnings.push(Warning::new(WarningKind::Identification, format!(
                "{name} and the delay are confounded: over the delay's 95 % interval the best {name} moves from {lo:.4} to {hi:.4}, more than twice its own uncertainty ({sd:.4}); the record identifies a combination of the two (docs/identification.md)"
            )));
        }
    };
    for (i, name) in names.iter().enumerate() {
        if let Some(Some(se)) = mle.se.get(i) {
            moves(name, &|m: &Mle| m.values[i], *se);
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

impl Problem {
    /// Why this problem's likelihood is not the exact one, if it is not
    /// (docs/identification.md, "Which estimator"): a Theorem 1 filter's or the chain's on a
    /// model whose exact filter is the `ekf`, or any estimator's where parameters are
    /// estimated online (the `ekf` then linearises `θ x`, model.md §8). The particle
    /// filter's Monte Carlo likelihood has a warning of its own.
    pub(super) fn approximate_likelihood(&self) -> Option<Warning> {
        let e = self.spec.estimator;
        let online = online_parameters(&self.parameters, &self.constants);
        let descriptor = e.descriptor();
        let message = if !online.is_empty() {
            if descriptor.likelihood() == Likelihood::MonteCarlo {
                return None;
            }
            format!(
                "{} {} estimated online in the extended state, so the {e} likelihood is approximate (a linearisation of θ x or the paper's moment equations, model.md §8; docs/identification.md): fit {} as {} (--fit {}) for the exact likelihood of the ekf",
                online.join(", "),
                if online.len() == 1 { "is" } else { "are" },
                if online.len() == 1 { "it" } else { "them" },
                if online.len() == 1 {
                    "a constant"
                } else {
                    "constants"
                },
                online.join(",")
            )
        } else {
            let mut message = descriptor.approximation(&self.spec)?;
            if descriptor.theorem1().is_some() && self.system.substeps > 1 {
                // a coarse record (model.md §4): how far the point form is, measured
                message.push_str(&format!(
                    "; on this record, coarse against the model's rates ({} integration steps a sample), its point form is measured at 0.125 standard deviations (root mean square) from the exact filter on a yearly delayed oscillator (model.md §4, \"Point samples\"), yet the gaussian-closure's 95 % intervals fitted there covered a and s in 1 of 20 records (mean a = −0.80 against −0.5), σ_v in 10 and b in 18, and on first-order plants sampled once a time constant the dead time and a in 7 of 10 (docs/identification.md, \"Coarse records\"; the ekf's: 94–95 %), while the ekf is the exact filter of the integration grid",
                    self.system.substeps
                ));
            }
            message
        };
        Some(Warning::new(WarningKind::Approximation, message))
    }
}
