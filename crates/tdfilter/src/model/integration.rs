//! The integration grid under the record's grid (model.md §4, "The integration grid"):
//! how many steps of Euler–Maruyama a sample interval is cut into, by accuracy or as
//! given, so that a coarse record (monthly, yearly, a plant logged once a second) is read
//! as the continuous model it samples, not as the Euler step of its own spacing.

use super::{ExtendedModel, Prior, delay_steps};
use crate::error::{Error, Num, Result};
use nalgebra::{DMatrix, Dyn};

/// The accuracy the integration grid is chosen for: `ρ δ <= INTEGRATION_ACCURACY`, `ρ`
/// the [`rate_bound`] and `δ = dt / n` the inner step (model.md §4, "The integration
/// grid"): Euler's factor over a step is then within `(ρ δ)² / 2 <= 5e-5` of the exact
/// one, and a rate is biased by at most about `ρ δ / 2 = 0.5 %` of itself.
pub const INTEGRATION_ACCURACY: f64 = 1e-2;

/// The most integration steps per sample (a larger need is refused, naming it).
pub const MAX_INTEGRATION_STEPS: usize = 100_000;

/// The rate bound of the moment equations,
///
/// ```text
/// ρ = ‖a1‖∞ + Σ_i ‖a1d_i‖∞ + 2 Σ |a2_ijk| · max_i (|m0_i| + 3 sqrt(P0_ii))
/// ```
///
/// (the row-sum norms of the linear drift, every delayed term's included, and the
/// bilinear terms at three standard deviations of the prior, with the paper's factor 2;
/// model.md §4, "Point samples").
pub fn rate_bound(model: &ExtendedModel, prior: &Prior<Dyn>) -> f64 {
    let prior = prior.resolved(model.n);
    let norm = |a: &DMatrix<f64>| {
        a.row_iter()
            .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let (m0, p0) = (prior.m0(), prior.p0());
    let scale = (0..m0.len())
        .map(|i| m0[i].abs() + 3.0 * p0[(i, i)].max(0.0).sqrt())
        .fold(0.0, f64::max);
    let terms = model
        .a2
        .iter()
        .chain(model.extra_delays.iter().flat_map(|t| t.a2.terms()));
    let bilinear: f64 = terms.map(|t| t.c.abs()).sum::<f64>() * 2.0 * scale;
    let delayed: f64 = model.extra_delays.iter().map(|t| norm(&t.a1d)).sum();
    norm(&model.a1) + norm(&model.a1d) + delayed + bilinear
}

/// `n = ceil(ρ dt / accuracy)` steps per sample, at least 1, at most
/// [`MAX_INTEGRATION_STEPS`] (else an error naming `what`).
pub fn steps_for_accuracy(rate: f64, dt: f64, accuracy: f64, what: &str) -> Result<usize> {
    let n = (rate * dt / accuracy).ceil().max(1.0);
    if n.is_nan() || n > MAX_INTEGRATION_STEPS as f64 {
        return Err(Error::Invalid {
            what: what.into(),
            message: format!(
                "samples {} apart need {} steps each (rate bound ρ = {}), more than {MAX_INTEGRATION_STEPS}: the model's rates are too fast for its record's spacing",
                Num(dt),
                Num(n),
                Num(rate)
            ),
        });
    }
    Ok(n as usize)
}

/// The integration grid's steps per sample for a record of spacing `dt` (model.md §4,
/// "The integration grid"), `given` or, when `None`, chosen: the fewest `n >=`
/// [`steps_for_accuracy`] at [`INTEGRATION_ACCURACY`] for which every state delay is a
/// whole number of inner steps `dt / n` (`h / dt = p / q` needs `n` a multiple of `q`;
/// searched up to 64 times the accuracy's `n`). A given `n` must make `h` whole too.
/// Derivative samples (the paper's form) integrate on the record's grid: `n = 1`, and a
/// given `n > 1` is refused.
pub fn integration_steps(
    model: &ExtendedModel,
    prior: &Prior<Dyn>,
    dt: f64,
    given: Option<usize>,
) -> Result<usize> {
    let h = model.delays.state;
    // every state delay a whole number of inner steps
    let delays = model.state_delays();
    let whole = |n: usize| {
        delays
            .iter()
            .all(|&h| delay_steps(h, dt / n as f64).is_ok())
    };
    if model.samples != super::Sampling::Point {
        return match given {
            Some(n) if n > 1 => Err(Error::Invalid {
                what: "run.substeps".into(),
                message: "a derivative sample stands for its whole interval (model.md §4): the record is integrated on its own grid; integration steps between samples need point samples ([observation] samples = \"point\")".into(),
            }),
            _ => Ok(1),
        };
    }
    if !(h.is_finite() && h > 0.0) {
        return Ok(given.unwrap_or(1)); // the delay's own check names it
    }
    if let Some(n) = given {
        if n == 0 || n > MAX_INTEGRATION_STEPS {
            return Err(Error::Invalid {
                what: "run.substeps".into(),
                message: format!(
                    "{n} integration steps per sample: expected 1 to {MAX_INTEGRATION_STEPS}"
                ),
            });
        }
        let bad = delays
            .iter()
            .position(|&h| delay_steps(h, dt / n as f64).is_err());
        return match bad {
            None => Ok(n),
            Some(i) => Err(Error::Invalid {
                what: "run.substeps".into(),
                message: format!(
                    "the delay {} = {} is not a whole number of integration steps dt / {n} = {}",
                    if i == 0 {
                        "h".to_owned()
                    } else {
                        format!("h{} (model.delayed[{}].delay)", i + 1, i - 1)
                    },
                    Num(delays[i]),
                    Num(dt / n as f64)
                ),
            }),
        };
    }
    let least = steps_for_accuracy(
        rate_bound(model, prior),
        dt,
        INTEGRATION_ACCURACY,
        "run.substeps",
    )?;
    let most = least.saturating_mul(64).min(MAX_INTEGRATION_STEPS);
    (least..=most).find(|&n| whole(n)).ok_or_else(|| Error::Invalid {
        what: "run.substeps".into(),
        message: format!(
            "the delay{} {} not a whole number of steps dt / n for any n from {least} (the accuracy's) to {most}: give [run] substeps, or a delay on a finer grid",
            if delays.len() > 1 { "s" } else { " h =" },
            if delays.len() > 1 {
                format!("{} are", delays.iter().map(|h| Num(*h).to_string()).collect::<Vec<_>>().join(", "))
            } else {
                format!("{} is", Num(h))
            }
        ),
    })
}
