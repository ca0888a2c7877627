//! The fit's results as serde types: their serialised form *is* the JSON of `tdfilter fit
//! --json` and Python's `FitResult.to_dict()` (docs/identification.md). [`FitJson::of`]
//! builds it from a [`Fitted`] (or [`FitJson::of_report`] from a [`Report`] alone); numbers
//! that are not finite are `null`.

use super::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// The JSON object of a fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitJson {
    /// The estimator's name.
    pub estimator: &'static str,
    /// `ℓ` at the best candidate.
    pub loglik: f64,
    /// The delay's estimate, where a range of candidates was profiled.
    pub delay: Option<DelayJson>,
    /// Each fitted constant, and each parameter estimated online, by name.
    pub parameters: BTreeMap<String, ParameterJson>,
    /// The constants' correlation matrix from the observed information.
    pub correlation: Option<CorrelationJson>,
    /// The samples the log-likelihood counts.
    pub nobs: usize,
    /// The quantities fitted.
    pub fitted: usize,
    /// `2 k − 2 ℓ`.
    pub aic: f64,
    /// `k ln(nobs) − 2 ℓ`.
    pub bic: f64,
    /// The law of the initial data (model.md §2).
    pub start: &'static str,
    /// The leading samples the log-likelihood leaves out.
    pub burn_in: usize,
    /// What was profiled, by column: `delay`, `input_delay`, `delay2`, or a joint
    /// profile's two (`delay,input_delay`, `delay,delay2`).
    pub profiled: String,
    /// Likelihood evaluations.
    pub evaluations: usize,
    /// Wall time in seconds.
    pub seconds: f64,
    /// The warnings' sentences.
    pub warnings: Vec<String>,
    /// Each warning's kind.
    pub warning_kinds: Vec<WarningKind>,
    /// The residuals' checks (`--residuals`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residuals: Option<crate::studies::predictive::ResidualsJson>,
    /// The test of the delayed term (`--without-delay`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub without_delay: Option<DelayTest>,
    /// A joint profile's second delay under its column's name (`input_delay`, `delay2`;
    /// `null` where its profile has no finite value).
    #[serde(flatten)]
    pub second_delay: BTreeMap<String, Option<DelayJson>>,
    /// A joint profile's grid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<JointJson>,
}

/// A delay's estimate and its profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayJson {
    /// The estimate (refined between candidates where the grid allows).
    pub estimate: f64,
    /// The ends of the 95 % LR interval (`null`: open at the grid's end).
    pub ci95: [Option<f64>; 2],
    /// The best candidate.
    pub grid_best: GridBestJson,
    /// Whether a parabola refined the estimate.
    pub refined: bool,
    /// Whether the profile is flat.
    pub flat: bool,
    /// Whether the grid is too coarse for the peak.
    pub coarse: bool,
    /// The candidates.
    pub grid: Vec<f64>,
    /// `ℓ` at each (`null` where the estimator failed).
    pub loglik: Vec<Option<f64>>,
}

/// The best candidate of a profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridBestJson {
    /// Its delay.
    pub delay: f64,
    /// Its `ℓ`.
    pub loglik: f64,
}

/// A fitted constant or a parameter estimated online.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterJson {
    /// The estimate.
    pub estimate: f64,
    /// Its standard error.
    pub se: Option<f64>,
    /// Its 95 % interval.
    pub ci95: Option<[f64; 2]>,
    /// `mle` (a constant) or `online` (filtered at the record's end).
    pub method: &'static str,
    /// `log` (a scale or an intensity, fitted on the log scale) or `linear`.
    pub scale: &'static str,
    /// The constraint an optimum lies on, if it does (constants only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary: Option<Option<String>>,
}

/// The constants' correlation matrix.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrelationJson {
    /// The constants, in the rows' order.
    pub names: Vec<String>,
    /// Its rows.
    pub matrix: Vec<Vec<f64>>,
}

/// A joint profile's grid: `loglik[i][j]` at `(first_j, second_i)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointJson {
    /// The candidates of the first delay (`h`).
    pub delays: Vec<f64>,
    /// The candidates of the second, under its column's plural (`input_delays`,
    /// `delay2s`).
    #[serde(flatten)]
    pub second_delays: BTreeMap<String, Vec<f64>>,
    /// `ℓ` at each pair (`null` where the estimator failed).
    pub loglik: Vec<Vec<Option<f64>>>,
    /// The joint 95 % region: the pairs with `ℓ >=` this (the peak less `χ²₂(0.95)/2`).
    pub region95: Option<f64>,
}

/// `v` where it is finite.
fn finite(v: &[f64]) -> Vec<Option<f64>> {
    v.iter().map(|l| l.is_finite().then_some(*l)).collect()
}

impl DelayJson {
    /// `d` with its profile `loglik` over `grid`.
    pub fn of(d: &DelayEstimate, grid: &[f64], loglik: &[f64]) -> Self {
        Self {
            estimate: d.estimate,
            ci95: [d.ci95.0, d.ci95.1],
            grid_best: GridBestJson {
                delay: d.grid_best.0,
                loglik: d.grid_best.1,
            },
            refined: d.refined,
            flat: d.flat,
            coarse: d.coarse,
            grid: grid.to_vec(),
            loglik: finite(loglik),
        }
    }
}

impl FitJson {
    /// A report's JSON, with the fit's `evaluations` and `seconds`.
    pub fn of_report(r: &Report, evaluations: usize, seconds: f64) -> Self {
        let mle = &r.mle;
        let mut parameters = BTreeMap::new();
        for (i, name) in r.names.iter().enumerate() {
            let log = r.log_scale.get(i).copied().unwrap_or(false);
            parameters.insert(
                name.clone(),
                ParameterJson {
                    estimate: mle.values[i],
                    se: mle.se.get(i).copied().flatten(),
                    ci95: mle.ci95.get(i).copied().flatten().map(|(a, b)| [a, b]),
                    method: "mle",
                    scale: if log { "log" } else { "linear" },
                    boundary: Some(mle.boundary.get(i).cloned().flatten()),
                },
            );
        }
        for (name, m, var) in &mle.evaluation.online {
            let sd = var.max(0.0).sqrt();
            parameters.insert(
                name.clone(),
                ParameterJson {
                    estimate: *m,
                    se: Some(sd),
                    ci95: Some([m - 1.96 * sd, m + 1.96 * sd]),
                    method: "online",
                    scale: "linear",
                    boundary: None,
                },
            );
        }
        Self {
            estimator: r.estimator,
            loglik: mle.evaluation.loglik,
            delay: r
                .delay
                .as_ref()
                .map(|d| DelayJson::of(d, &r.delays, &r.loglik)),
            parameters,
            // the constants' correlation matrix (rows in the order of the names fitted),
            // from the observed information: what a derived quantity's interval needs
            correlation: mle.correlation.as_ref().map(|c| CorrelationJson {
                names: r.names.clone(),
                matrix: c
                    .row_iter()
                    .map(|row| row.iter().copied().collect())
                    .collect(),
            }),
            nobs: r.nobs,
            fitted: r.fitted,
            aic: r.aic(),
            bic: r.bic(),
            start: r.start.name(),
            burn_in: r.burn_in,
            profiled: r.profiled.column(),
            evaluations,
            seconds,
            warnings: r.warnings.iter().map(|w| w.message.clone()).collect(),
            warning_kinds: r.warnings.iter().map(|w| w.kind).collect(),
            residuals: None,
            without_delay: None,
            second_delay: BTreeMap::new(),
            joint: None,
        }
    }

    /// A joint profile's JSON: the report of the best pair with `profiled` the two
    /// delays' columns, the second's estimate next to `delay` under its column's name, and
    /// the grid as `joint`.
    pub fn of_joint(j: &JointProfile, evaluations: usize, seconds: f64) -> Self {
        let column = j.second.column();
        Self {
            profiled: format!("{},{column}", j.report.profiled.column()),
            second_delay: BTreeMap::from([(
                column.clone(),
                j.second_delay
                    .as_ref()
                    .map(|d| DelayJson::of(d, &j.second_delays, &j.second_loglik)),
            )]),
            joint: Some(JointJson {
                delays: j.delays.clone(),
                second_delays: BTreeMap::from([(format!("{column}s"), j.second_delays.clone())]),
                loglik: j.loglik.iter().map(|r| finite(r)).collect(),
                region95: Some(j.region_threshold()).filter(|v| v.is_finite()),
            }),
            without_delay: j.without_delay.clone(),
            ..Self::of_report(&j.report, evaluations, seconds)
        }
    }

    /// A fit's JSON: its report, and the residuals' checks and the test of the delayed
    /// term where they were asked for.
    #[cfg(feature = "optimise")]
    pub fn of(fitted: &Fitted, evaluations: usize, seconds: f64) -> Self {
        match fitted {
            Fitted::Joint(j) => Self::of_joint(j, evaluations, seconds),
            Fitted::Profile {
                report,
                residuals,
                without_delay,
                ..
            } => Self {
                residuals: residuals.as_ref().map(|(at, r)| r.summary(*at)),
                without_delay: without_delay.clone(),
                ..Self::of_report(report, evaluations, seconds)
            },
        }
    }

    /// As a JSON value.
    pub fn to_value(&self) -> serde_json::Value {
        // (a derived Serialize of plain numbers, strings and maps cannot fail)
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}
