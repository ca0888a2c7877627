//! The joint profile over two delays — the state delay and an input's dead time (h, τ),
//! two state delays (h, h2) — the grid, its holes, each delay's profile with the other
//! maximised out, and the pair's 95 % region (model.md §9, "Several delays").

use super::*;

/// The rounds of [`Problem::joint_from_rows`]'s consistency over the grid's columns and
/// rows: each raises some cells strictly; the bound guards a cycle of refits that an
/// optimiser's tolerance could make.
const GRID_PASSES: usize = 4;

/// The most candidates a profile takes: on each axis, and the pairs of a joint profile.
pub const MAX_CANDIDATES: usize = 1_000_000;

/// The 95 % quantile of the χ² law with two degrees of freedom, `−2 ln 0.05`: the joint
/// region of two delays is where `ℓ` is within half of it of the peak (model.md §9).
pub const CHI2_2_95: f64 = 5.991_464_547_107_979;

/// The joint profile over two delays — the state delay `h` (the first, [`Report::profiled`]
/// of its report) and a second ([`JointProfile::second`]: the input's dead time `τ` of
/// model.md §12, or a further state delay of model.md §3): `ℓ` maximised over the
/// constants at every pair, the best pair, each delay's own profile with the other
/// maximised out (its interval from that profile), and the pair's 95 % region.
#[derive(Debug, Clone)]
pub struct JointProfile {
    /// The candidates of the first delay (the grid's columns).
    pub delays: Vec<f64>,
    /// Which delay the second is (the grid's rows).
    pub second: DelayKind,
    /// Its candidates.
    pub second_delays: Vec<f64>,
    /// `ℓ` at each pair: `loglik[i][j]` at `(first_j, second_i)` (−∞ where the estimator
    /// failed).
    pub loglik: Vec<Vec<f64>>,
    /// The report of the first delay's profile at the best pair's row (its constants'
    /// estimates), with `delay` replaced by the first delay's profile over the pairs with
    /// the second maximised out.
    pub report: Report,
    /// The second delay's profile with the first maximised out, and what it says.
    pub second_delay: Option<DelayEstimate>,
    /// Its profile values (the maximum over the first of each row).
    pub second_loglik: Vec<f64>,
    /// The test of one delay's term, if asked for ([`FitRequest::without_delay`]).
    pub without_delay: Option<DelayTest>,
}

impl JointProfile {
    /// As the fit's JSON gives it: the report of the best pair ([`Report::to_json`]) with
    /// `profiled` the two delays' columns (`"delay,input_delay"`, `"delay,delay2"`), the
    /// second's estimate next to `delay` under its column's name, and the grid as `joint`
    /// (`delays`, the second's candidates, `loglik[i][j]`, the region's threshold).
    pub fn to_json(&self, evaluations: usize, seconds: f64) -> serde_json::Value {
        FitJson::of_joint(self, evaluations, seconds).to_value()
    }

    /// The highest `ℓ` of the grid.
    pub fn peak(&self) -> f64 {
        self.loglik
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The joint 95 % likelihood-ratio region's threshold: the pairs with `ℓ >= peak −
    /// χ²₂(0.95)/2` (model.md §9, "Several delays").
    pub fn region_threshold(&self) -> f64 {
        self.peak() - CHI2_2_95 / 2.0
    }

    /// Whether the pair `(first, second)` — the candidates nearest them — lies in the
    /// joint 95 % region; `None` outside the grid or where that cell failed.
    pub fn in_region(&self, first: f64, second: f64) -> Option<bool> {
        let nearest = |grid: &[f64], v: f64| {
            let step = grid
                .windows(2)
                .map(|w| w[1] - w[0])
                .fold(f64::INFINITY, f64::min);
            let (i, d) = grid
                .iter()
                .enumerate()
                .map(|(i, g)| (i, (g - v).abs()))
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            (grid.len() == 1 || d <= step / 2.0 + 1e-9).then_some(i)
        };
        let (j, i) = (
            nearest(&self.delays, first)?,
            nearest(&self.second_delays, second)?,
        );
        let l = *self.loglik.get(i)?.get(j)?;
        l.is_finite().then(|| l >= self.region_threshold())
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

/// The joint grid of `delays` candidates of the delay `first` by `input_delays` of
/// `second`: an error above [`MAX_CANDIDATES`] pairs, before anything runs.
pub fn check_joint_grid(
    (first, delays): (DelayKind, usize),
    (second, input_delays): (DelayKind, usize),
) -> Result<usize> {
    let plural = |k: DelayKind| match k {
        DelayKind::Input => "dead times".to_owned(),
        _ => format!("delays {}", k.symbol()),
    };
    delays
        .checked_mul(input_delays)
        .filter(|&cells| cells <= MAX_CANDIDATES)
        .ok_or_else(|| Error::Invalid {
            what: "fit (the joint profile)".into(),
            message: format!(
                "{delays} {} × {input_delays} {} = {} candidate pairs ({}, {}), more than {}: coarsen a grid or profile one delay at a time",
                if first == DelayKind::State { "delays".to_owned() } else { plural(first) },
                plural(second),
                Num(delays as f64 * input_delays as f64),
                first.symbol(),
                second.symbol(),
                Num(MAX_CANDIDATES as f64)
            ),
        })
}

impl Problem {
    /// The same problem with the delay `kind` held at `value` (its cancel flag and the
    /// profiled delay kept): a joint profile's row, a fitted model's forecast and
    /// residuals.
    pub fn at_delay(&self, kind: DelayKind, value: f64) -> Result<Self> {
        check_has_delay(&self.system, kind)?;
        let mut system = self.system.clone();
        set_delay(&mut system, kind, value);
        let mut at = Self::new(
            system,
            self.prior.clone(),
            self.record.clone(),
            self.spec,
            self.constants.clone(),
        )?;
        at.cancel = self.cancel.clone();
        at.counters = self.counters.clone();
        at.no_signal_memo = self.no_signal_memo.clone();
        at.profiled = self.profiled;
        Ok(at)
    }

    /// The joint profile over `delays` (of the profiled delay, [`Problem::profiled`]) and
    /// `input_delays` (of the delay `second`): the rows ([`Problem::joint_rows`]), then
    /// the best pair and each delay's profile with the other maximised out
    /// ([`Problem::joint_from_rows`]). An error unless the model has the second delay, or
    /// if it is the profiled one.
    pub fn joint_profile(
        &self,
        delays: &[f64],
        second: DelayKind,
        input_delays: &[f64],
    ) -> Result<JointProfile> {
        let rows = self.joint_rows(delays, second, input_delays)?;
        self.joint_from_rows(delays, second, input_delays, rows)
    }

    /// The joint grid's checks: the model has the second delay, it is not the profiled
    /// one, the pairs are not too many; the pair's name `(h, h2)`.
    fn check_joint(&self, delays: usize, second: DelayKind, input_delays: usize) -> Result<String> {
        check_has_delay(&self.system, second)?;
        if second == self.profiled {
            return Err(Error::Invalid {
                what: "fit".into(),
                message: format!("{} is both delays of a joint profile", second.noun()),
            });
        }
        check_joint_grid((self.profiled, delays), (second, input_delays))?;
        Ok(format!("({}, {})", self.profiled.symbol(), second.symbol()))
    }

    /// The rows of the joint profile at the second delay's candidates `input_delays` (all
    /// of them, or a block of consecutive ones — a worker's share of the grid,
    /// [`crate::studies::fit::Fit::run_rows`]), in turn: the first row the warm-started
    /// profile over the first delay ([`Problem::profile`]), each later one started from
    /// the row before ([`Problem::profile_from`]), the cells of a row in parallel. The
    /// result does not depend on the number of threads.
    pub fn joint_rows(
        &self,
        delays: &[f64],
        second: DelayKind,
        input_delays: &[f64],
    ) -> Result<Vec<ProfileRow>> {
        self.check_joint(delays.len(), second, input_delays.len())?;
        let mut rows: Vec<ProfileRow> = Vec::with_capacity(input_delays.len());
        for &tau in input_delays {
            self.check_cancel()?;
            let at = self.at_delay(second, tau)?;
            let row = match rows.last() {
                Some(previous) => at.profile_from(delays, previous)?,
                None => at.profile(delays)?,
            };
            rows.push(row);
        }
        Ok(rows)
    }

    /// The grid `rows` made the maximum over the modes its cells found, in two dimensions
    /// (model.md §9, "The profile over several modes"): each column (one candidate of the
    /// first delay, the second's candidates down it) made consistent as a profile is —
    /// a cell where a neighbour's optimum is more likely is maximised again from there —
    /// then each row again, for at most [`GRID_PASSES`] rounds or until a round changes
    /// nothing. A mode one row found (a row's first cell is started afresh too) spreads
    /// down and up the columns as far as it is the higher. A grid whose cells agree costs
    /// an evaluation per pair of neighbours a round.
    fn consistent_grid(
        &self,
        delays: &[f64],
        second: DelayKind,
        input_delays: &[f64],
        mut rows: Vec<ProfileRow>,
    ) -> Result<Vec<ProfileRow>> {
        if self.constants.is_empty() || rows.len() < 2 {
            return Ok(rows);
        }
        let loglik = |r: &Result<Mle>| {
            r.as_ref()
                .map_or(f64::NEG_INFINITY, |m| m.evaluation.loglik)
        };
        for _ in 0..GRID_PASSES {
            let mut changed = false;
            for (j, &h) in delays.iter().enumerate() {
                let down = self.at_delay(self.profiled, h)?.profiling(second)?;
                let column: ProfileRow = rows
                    .iter()
                    .zip(input_delays)
                    .map(|(r, &tau)| (tau, r[j].1.clone()))
                    .collect();
                for (i, (_, r)) in down.profile_consistent(column)?.into_iter().enumerate() {
                    if loglik(&r) != loglik(&rows[i][j].1) {
                        changed = true;
                        rows[i][j].1 = r;
                    }
                }
            }
            if !changed {
                break;
            }
            let mut again = false;
            for (row, &tau) in rows.iter_mut().zip(input_delays) {
                let before: Vec<f64> = row.iter().map(|(_, r)| loglik(r)).collect();
                *row = self
                    .at_delay(second, tau)?
                    .profile_consistent(std::mem::take(row))?;
                again |= row.iter().zip(&before).any(|((_, r), b)| loglik(r) != *b);
            }
            if !again {
                break;
            }
        }
        Ok(rows)
    }

    /// The joint profile from its rows `all_rows` (one per candidate of `input_delays`,
    /// [`Problem::joint_rows`], whole or in blocks): the best pair, its report, each
    /// delay's profile with the other maximised out, the constants' envelope.
    pub fn joint_from_rows(
        &self,
        delays: &[f64],
        second: DelayKind,
        input_delays: &[f64],
        all_rows: Vec<ProfileRow>,
    ) -> Result<JointProfile> {
        let pair = self.check_joint(delays.len(), second, input_delays.len())?;
        let first_kind = self.profiled;
        if all_rows.len() != input_delays.len() || all_rows.iter().any(|r| r.len() != delays.len())
        {
            return Err(Error::Invalid {
                what: "fit (the joint profile)".into(),
                message: format!(
                    "{} rows for {} candidates of {}, or a row without one cell per candidate of {}",
                    all_rows.len(),
                    input_delays.len(),
                    second.symbol(),
                    first_kind.symbol()
                ),
            });
        }
        let all_rows = self.consistent_grid(delays, second, input_delays, all_rows)?;
        let mut rows = Vec::with_capacity(input_delays.len());
        // every row's profile: the constants' envelope runs over all of them
        let mut profiles: Vec<Vec<(f64, Result<Mle>)>> = Vec::with_capacity(input_delays.len());
        // (row, its highest ℓ)
        let mut best: Option<(usize, f64)> = None;
        // the cells where the estimator failed, started again from the scenario's values
        // too ([`Problem::profile`]): (h, τ) and the first one's reason
        let mut holes: Vec<(f64, f64)> = Vec::new();
        let mut first_hole: Option<String> = None;
        for (i, (&tau, points)) in input_delays.iter().zip(all_rows).enumerate() {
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
                message: format!("the estimator failed at every candidate pair {pair}"),
            })?;
        let at_best = self.at_delay(second, input_delays[i])?;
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
                    "{} of {cells} candidate pairs {pair} failed even started from the scenario's values, at {}{}: {reason}; the best pair and both intervals rest on a grid with these holes (their log-likelihood is unknown, not low)",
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
            delay_warnings(d, delays, dt, first_kind, &mut slice);
            report.warnings.retain(|w| !slice.contains(w));
        }
        if delays.len() > 1 {
            report.delay = match first_kind {
                DelayKind::Input => dead_time_estimate(delays, &h_profile),
                _ => delay_estimate(delays, &h_profile),
            };
            report.loglik = h_profile;
            if let Some(d) = &report.delay {
                delay_warnings(d, delays, dt, first_kind, &mut report.warnings);
            }
        }
        let input_delay = (input_delays.len() > 1)
            .then(|| match second {
                DelayKind::Input => dead_time_estimate(input_delays, &input_loglik),
                _ => delay_estimate(input_delays, &input_loglik),
            })
            .flatten();
        if second == DelayKind::Input
            && self.constant_input()
            && !report.warnings.iter().any(|w| w.message == CONSTANT_INPUT)
        {
            report
                .warnings
                .push(Warning::new(WarningKind::Identification, CONSTANT_INPUT));
        }
        if let Some(d) = &input_delay {
            let mut w = Vec::new();
            delay_warnings(d, input_delays, dt, second, &mut w);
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
                let (first_noun, second_noun) = (first_kind.short_noun(), second.short_noun());
                at_best.envelope_over(
                    &mut report.mle,
                    level,
                    &both,
                    &format!("{first_noun} or {second_noun}"),
                    &mut report.warnings,
                );
                let bounds = [
                    (delays.len() > 1).then(|| marginal::range_bound(&along_h, level, &first_noun)),
                    marginal::range_bound(&along_tau, level, &second_noun).into(),
                ];
                report
                    .warnings
                    .extend(bounds.into_iter().flatten().flatten());
            }
        } else if coarse_tau {
            report.warnings.push(Warning::new(WarningKind::Identification, format!("the constants' intervals are conditional on the {}: the grid does not resolve its peak, so they do not carry its uncertainty (model.md §9); profile a finer grid around it", second.short_noun())));
        }
        // the pair counts as two fitted quantities when both are profiled
        if input_delays.len() > 1 {
            report.fitted += 1;
        }
        Ok(JointProfile {
            delays: delays.to_vec(),
            second,
            second_delays: input_delays.to_vec(),
            loglik: rows,
            report,
            second_delay: input_delay,
            second_loglik: input_loglik,
            without_delay: None,
        })
    }
}
