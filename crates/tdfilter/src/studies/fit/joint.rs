//! The joint profile over a state delay and an input's dead time (h, τ): the grid, its
//! holes, and each delay's profile with the other maximised out.

use super::*;

/// The most candidates a profile takes: on each axis, and the pairs of a joint profile.
pub const MAX_CANDIDATES: usize = 1_000_000;

/// The joint profile over the state delay `h` and the input's dead time `τ` (model.md
/// §12): `ℓ` maximised over the constants at every pair, the best pair, and each delay's
/// own profile with the other maximised out (its interval from that profile).
#[derive(Debug, Clone)]
pub struct JointProfile {
    /// The candidates of `h`.
    pub delays: Vec<f64>,
    /// The candidates of `τ`.
    pub input_delays: Vec<f64>,
    /// `ℓ` at each pair: `loglik[i][j]` at `(h_j, τ_i)` (−∞ where the estimator failed).
    pub loglik: Vec<Vec<f64>>,
    /// The best candidate pair's row `i` (its `τ`), and the report of the `h` profile at it
    /// (its constants' estimates), with `delay` replaced by `h`'s profile over the pairs
    /// with `τ` maximised out.
    pub report: Report,
    /// `τ`'s profile with `h` maximised out, and what it says.
    pub input_delay: Option<DelayEstimate>,
    /// `τ`'s profile values (the maximum over `h` of each row).
    pub input_loglik: Vec<f64>,
}

impl JointProfile {
    /// As the fit's JSON gives it: the report of the best pair ([`Report::to_json`]) with
    /// `profiled` `"delay,input_delay"`, `input_delay` next to `delay`, and the grid as
    /// `joint` (`delays`, `input_delays`, `loglik[i][j]` at `(h_j, τ_i)`).
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        FitJson::of_joint(self, evaluations, seconds).to_value()
    }
}

/// Each delay's profile from a joint grid `loglik[i][j]` at `(h_j, τ_i)` (`delays` values
/// of `h` a row), the other delay maximised out: `h`'s (the maximum of each column) and
/// `τ`'s (of each row), `−∞` where every cell is. What [`Problem::joint_profile`] takes
/// the intervals from.
pub fn joint_profiles(loglik: &[Vec<f64>], delays: usize) -> (Vec<f64>, Vec<f64>) {
    let cell = |r: &Vec<f64>, j: usize| r.get(j).copied().unwrap_or(f64::NEG_INFINITY);
    let h = (0..delays)
        .map(|j| {
            loglik
                .iter()
                .map(|r| cell(r, j))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let tau = loglik
        .iter()
        .map(|r| {
            (0..delays)
                .map(|j| cell(r, j))
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    (h, tau)
}

/// The joint grid of `h` candidates by `τ` candidates: an error above [`MAX_CANDIDATES`]
/// pairs, before anything runs.
pub fn check_joint_grid(delays: usize, input_delays: usize) -> Result<usize> {
    delays
        .checked_mul(input_delays)
        .filter(|&cells| cells <= MAX_CANDIDATES)
        .ok_or_else(|| Error::Invalid {
            what: "fit (the joint profile)".into(),
            message: format!(
                "{delays} delays × {input_delays} dead times = {} candidate pairs (h, τ), more than {}: coarsen a grid or profile one delay at a time",
                Num(delays as f64 * input_delays as f64),
                Num(MAX_CANDIDATES as f64)
            ),
        })
}

impl Problem {
    /// The same problem with the input's dead time held at `tau` (its cancel flag kept):
    /// a joint profile's row, a fitted model's forecast and residuals.
    pub fn at_input_delay(&self, tau: f64) -> Result<Self> {
        let mut system = self.system.clone();
        system.state.input_delay = Some(tau);
        let mut at = Self::new(
            system,
            self.prior.clone(),
            self.record.clone(),
            self.spec,
            self.constants.clone(),
        )?;
        at.cancel = self.cancel.clone();
        at.counters = self.counters.clone();
        Ok(at)
    }

    /// The joint profile over `delays` (`h`) and `input_delays` (`τ`): for each `τ` the
    /// profile over `h` ([`Problem::profile`], parallel within), then the best pair and each
    /// delay's profile with the other maximised out. An error unless the model has a delayed
    /// input term.
    pub fn joint_profile(&self, delays: &[f64], input_delays: &[f64]) -> Result<JointProfile> {
        if self.system.state.bu_delay.is_empty() {
            return Err(Error::Invalid {
                what: "--input-delay".into(),
                message: "the model has no delayed input term (bu_delay, model.md §12)".into(),
            });
        }
        check_joint_grid(delays.len(), input_delays.len())?;
        let mut rows = Vec::with_capacity(input_delays.len());
        // every row's profile: the constants' envelope runs over all of them
        let mut profiles: Vec<Vec<(f64, Result<Mle>)>> = Vec::with_capacity(input_delays.len());
        // (row, its highest ℓ)
        let mut best: Option<(usize, f64)> = None;
        // the cells where the estimator failed, started again from the scenario's values
        // too ([`Problem::profile`]): (h, τ) and the first one's reason
        let mut holes: Vec<(f64, f64)> = Vec::new();
        let mut first_hole: Option<String> = None;
        for (i, &tau) in input_delays.iter().enumerate() {
            self.check_cancel()?;
            let at = self.at_input_delay(tau)?;
            let points = at.profile(delays)?;
            for (h, r) in &points {
                if let Err(e) = r {
                    if matches!(e, Error::Cancelled) {
                        return Err(Error::Cancelled);
                    }
                    holes.push((*h, tau));
                    first_hole.get_or_insert_with(|| e.to_string());
                }
            }
            let row = profile_loglik(&points);
            let top = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if best.as_ref().is_none_or(|b| top > b.1) {
                best = Some((i, top));
            }
            rows.push(row);
            profiles.push(points);
        }
        let (i, _) = best
            .filter(|b| b.1.is_finite())
            .ok_or_else(|| Error::Invalid {
                what: "fit".into(),
                message: "the estimator failed at every candidate pair (h, τ)".into(),
            })?;
        let at_best = self.at_input_delay(input_delays[i])?;
        let mut report = at_best.report(delays, &profiles[i])?;
        // the slice's count of failed candidates gives way to the grid's
        report
            .warnings
            .retain(|w| !w.message.contains("candidate delays: the estimator failed"));
        if let Some(reason) = &first_hole {
            let cells = delays.len() * input_delays.len();
            let listed: Vec<String> = holes
                .iter()
                .take(5)
                .map(|(h, tau)| format!("({}, {})", Time(*h), Time(*tau)))
                .collect();
            report.warnings.push(Warning::new(
                WarningKind::Grid,
                format!(
                    "{} of {cells} candidate pairs (h, τ) failed even started from the scenario's values, at {}{}: {reason}; the best pair and both intervals rest on a grid with these holes (their log-likelihood is unknown, not low)",
                    holes.len(),
                    listed.join(", "),
                    if holes.len() > listed.len() { ", …" } else { "" }
                ),
            ));
        }
        let (h_profile, input_loglik) = joint_profiles(&rows, delays.len());
        let dt = self.record.dt();
        if let Some(d) = &report.delay {
            // the slice's own delay warnings give way to those of the maximised profile
            let mut slice = Vec::new();
            delay_warnings(d, delays, dt, DelayKind::State, &mut slice);
            report.warnings.retain(|w| !slice.contains(w));
        }
        if delays.len() > 1 {
            report.delay = delay_estimate(delays, &h_profile);
            report.loglik = h_profile;
            if let Some(d) = &report.delay {
                delay_warnings(d, delays, dt, DelayKind::State, &mut report.warnings);
            }
        }
        let input_delay = (input_delays.len() > 1)
            .then(|| dead_time_estimate(input_delays, &input_loglik))
            .flatten();
        if self.constant_input() && !report.warnings.iter().any(|w| w.message == CONSTANT_INPUT) {
            report
                .warnings
                .push(Warning::new(WarningKind::Identification, CONSTANT_INPUT));
        }
        if let Some(d) = &input_delay {
            let mut w = Vec::new();
            delay_warnings(d, input_delays, dt, DelayKind::Input, &mut w);
            report.warnings.extend(w);
        }
        // the constants' intervals with both delays' uncertainty: the envelope along every
        // row (h) and every column (τ) of the grid at the level of the joint peak (model.md
        // §9); the slice's intervals carried only h's, and its warnings about them give way
        let coarse_tau = input_delay.as_ref().is_some_and(|d| d.coarse);
        if input_delays.len() > 1 && !coarse_tau && !report.mle.noisy {
            let level = report
                .delay
                .as_ref()
                .map(|d| d.loglik)
                .into_iter()
                .chain(input_delay.as_ref().map(|d| d.loglik))
                .fold(f64::NEG_INFINITY, f64::max);
            if level.is_finite() {
                report
                    .warnings
                    .retain(|w| !w.message.contains("the constants' intervals"));
                let along_h: Vec<&[(f64, Result<Mle>)]> =
                    profiles.iter().map(Vec::as_slice).collect();
                let columns: Vec<Vec<(f64, Result<Mle>)>> = (0..delays.len())
                    .map(|j| {
                        profiles
                            .iter()
                            .zip(input_delays)
                            .map(|(row, &tau)| (tau, row[j].1.clone()))
                            .collect()
                    })
                    .collect();
                let along_tau: Vec<&[(f64, Result<Mle>)]> =
                    columns.iter().map(Vec::as_slice).collect();
                let both: Vec<&[(f64, Result<Mle>)]> =
                    along_h.iter().chain(&along_tau).copied().collect();
                at_best.envelope_over(
                    &mut report.mle,
                    level,
                    &both,
                    "delay h or dead time τ",
                    &mut report.warnings,
                );
                let bounds = [
                    (delays.len() > 1).then(|| marginal::range_bound(&along_h, level, "delay h")),
                    marginal::range_bound(&along_tau, level, "dead time τ").into(),
                ];
                report
                    .warnings
                    .extend(bounds.into_iter().flatten().flatten());
            }
        } else if coarse_tau {
            report.warnings.push(Warning::new(WarningKind::Identification, "the constants' intervals are conditional on the dead time τ: the grid does not resolve its peak, so they do not carry its uncertainty (model.md §9); profile a finer grid around it"));
        }
        // the pair counts as two fitted quantities when both are profiled
        if input_delays.len() > 1 {
            report.fitted += 1;
        }
        Ok(JointProfile {
            delays: delays.to_vec(),
            input_delays: input_delays.to_vec(),
            loglik: rows,
            report,
            input_delay,
            input_loglik,
        })
    }
}
