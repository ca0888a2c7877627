//! Candidate delays: grids and lists in a record's steps, for a state delay and for a dead
//! time (`DelayKind`), and their parsing from `lo:hi:step` or a list.

use super::*;

/// The candidate delays `lo, lo + step, .., hi` on the grid of step `dt`: each a whole
/// number of steps (model.md §4), `0 < lo <= hi`, at most a million of them.
pub fn candidates(lo: f64, hi: f64, step: f64, dt: f64) -> Result<Vec<f64>> {
    let whole = |v: f64, what: &str| {
        crate::model::delay_steps(v, dt).map_err(|e| Error::Invalid {
            what: format!("delay {what}"),
            message: e.to_string(),
        })
    };
    let (a, b, s) = (whole(lo, "lo")?, whole(hi, "hi")?, whole(step, "step")?);
    if a == 0 || b < a || s == 0 {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "need 0 < lo <= hi and step > 0 (lo = {lo}, hi = {hi}, step = {step})"
            ),
        });
    }
    let count = (b - a) / s + 1;
    if count > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!("{count} candidates, more than 1,000,000"),
        });
    }
    Ok((0..count).map(|i| (a + i * s) as f64 * dt).collect())
}

/// Explicit candidate delays (`--delay 1.2,1.3,1.4`, a 1-D array in Python): each a
/// positive whole number of steps `dt`, returned in increasing order; a repeated delay (on
/// the grid of `dt`) is an error, as is an empty list or more than a million.
pub fn candidate_list(values: &[f64], dt: f64) -> Result<Vec<f64>> {
    if values.is_empty() || values.len() > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "{} candidates: expected between 1 and 1,000,000",
                values.len()
            ),
        });
    }
    let mut steps = Vec::with_capacity(values.len());
    for (i, &h) in values.iter().enumerate() {
        let d = crate::model::delay_steps(h, dt).map_err(|e| Error::Invalid {
            what: format!("delay candidate {i} ({h})"),
            message: e.to_string(),
        })?;
        if d == 0 {
            return Err(Error::Invalid {
                what: format!("delay candidate {i}"),
                message: format!("{h} is not positive"),
            });
        }
        steps.push((d, h));
    }
    steps.sort_by_key(|&(d, _)| d);
    if let Some(w) = steps.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::Invalid {
            what: "delay".into(),
            message: format!(
                "{} and {} are the same candidate ({} steps of dt = {dt})",
                w[0].1, w[1].1, w[0].0
            ),
        });
    }
    Ok(steps.into_iter().map(|(d, _)| d as f64 * dt).collect())
}

/// Which delay a grid of candidates is for, and so what values it may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DelayKind {
    /// The state's delay `h` (`model.delay`): positive whole numbers of steps (model.md §4).
    State,
    /// The known input's dead time `τ`: any `τ >= 0`, a fraction of a step included
    /// (model.md §12, "A dead time between samples").
    Input,
    /// The further state delay `h_{i+2}` of `[[model.delayed]]` number `i` (0-based,
    /// model.md §3 "Several delays"): whole steps, as `h`.
    Further(usize),
}

impl DelayKind {
    /// Whether it is a state delay (`h` or a further one): candidates in whole steps.
    pub const fn is_state(self) -> bool {
        matches!(self, DelayKind::State | DelayKind::Further(_))
    }

    /// Its symbol: `h`, `τ`, `h2`, `h3`, ...
    pub fn symbol(self) -> String {
        match self {
            DelayKind::State => "h".into(),
            DelayKind::Input => "τ".into(),
            DelayKind::Further(i) => format!("h{}", i + 2),
        }
    }

    /// The name `fit` takes it by (`--delay NAME=..`, Python's `delay={NAME: ..}`): `h`
    /// (or `h1`), `h2`, ...; the dead time is `--input-delay`.
    pub fn parse_name(name: &str) -> Option<Self> {
        match name.trim() {
            "h" | "h1" | "delay" => Some(DelayKind::State),
            "tau" | "τ" | "input_delay" => Some(DelayKind::Input),
            other => other
                .strip_prefix('h')
                .or_else(|| other.strip_prefix("delay"))
                .and_then(|i| i.parse::<usize>().ok())
                .filter(|&i| i >= 2)
                .map(|i| DelayKind::Further(i - 2)),
        }
    }

    /// What it is called in sentences and on a figure's axis.
    pub fn noun(self) -> String {
        match self {
            DelayKind::State => "the delay h".into(),
            DelayKind::Input => "the input's dead time τ".into(),
            DelayKind::Further(_) => format!("the delay {}", self.symbol()),
        }
    }

    /// Its name without the article, as a sentence's object: `delay h`, `dead time τ`,
    /// `delay h2`.
    pub fn short_noun(self) -> String {
        match self {
            DelayKind::Input => "dead time τ".into(),
            _ => format!("delay {}", self.symbol()),
        }
    }

    /// The option of `fit` that gives its candidates (Python's keyword of the same name
    /// without the dashes, `-` as `_`).
    pub fn option(self) -> String {
        match self {
            DelayKind::State => "--delay".into(),
            DelayKind::Input => "--input-delay".into(),
            DelayKind::Further(_) => format!("--delay {}=", self.symbol()),
        }
    }

    /// The name of its column in a profile table (`fit -o`) and its key in the JSON:
    /// `delay`, `input_delay`, `delay2`, ...
    pub fn column(self) -> String {
        match self {
            DelayKind::State => crate::run::Column::Delay.name().into(),
            DelayKind::Input => crate::run::Column::InputDelay.name().into(),
            DelayKind::Further(i) => crate::run::Column::FurtherDelay.numbered(i + 2),
        }
    }
}

/// The candidate dead times `lo, lo + step, .., hi` of a known input (model.md §12):
/// `0 <= lo <= hi`, `step > 0`, at most a million. Where `lo`, `hi` and `step` are whole
/// numbers of steps `dt` the candidates are those of [`candidates`] (multiples of `dt`),
/// else `lo + i step`.
pub fn dead_time_candidates(lo: f64, hi: f64, step: f64, dt: f64) -> Result<Vec<f64>> {
    let whole = |v: f64| crate::model::delay_steps(v, dt).is_ok();
    if lo > 0.0 && whole(lo) && whole(hi) && whole(step) {
        return candidates(lo, hi, step, dt);
    }
    if !(lo >= 0.0 && hi >= lo && step > 0.0 && hi.is_finite() && step.is_finite()) {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!(
                "need 0 <= lo <= hi and step > 0 (lo = {lo}, hi = {hi}, step = {step})"
            ),
        });
    }
    let count = ((hi - lo) / step * (1.0 + 1e-9)).floor() + 1.0;
    if count > 1e6 {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!("{count} candidates, more than 1,000,000"),
        });
    }
    // decimals as typed (`1.4:1.6:0.05` holds 1.55, not 1.5499999999999998): with lo and
    // step whole multiples of 10^-p, each candidate is one correctly rounded division
    let decimal = (0..=9).map(|p| 10f64.powi(p)).find(|&scale| {
        [lo, step].iter().all(|v| {
            let x = v * scale;
            (x - x.round()).abs() <= 1e-9 * x.abs().max(1.0) && x.abs() < 1e15
        })
    });
    Ok((0..count as usize)
        .map(|i| match decimal {
            Some(scale) => ((lo * scale).round() + i as f64 * (step * scale).round()) / scale,
            None => lo + i as f64 * step,
        })
        .collect())
}

/// Explicit candidate dead times of a known input: each finite and `>= 0` (a whole
/// number of steps `dt` is taken as that multiple of `dt`), returned in increasing order;
/// a repeated one is an error, as is an empty list or more than a million.
pub fn dead_time_candidate_list(values: &[f64], dt: f64) -> Result<Vec<f64>> {
    if values.is_empty() || values.len() > MAX_CANDIDATES {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!(
                "{} candidates: expected between 1 and 1,000,000",
                values.len()
            ),
        });
    }
    let mut out = Vec::with_capacity(values.len());
    for (i, &tau) in values.iter().enumerate() {
        let (steps, frac) = crate::model::dead_time_steps(tau, dt).map_err(|e| Error::Invalid {
            what: format!("input delay candidate {i} ({tau})"),
            message: e.to_string(),
        })?;
        out.push(if frac == 0.0 { steps as f64 * dt } else { tau });
    }
    out.sort_by(f64::total_cmp);
    if let Some(w) = out.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::Invalid {
            what: "input delay".into(),
            message: format!("{} is given twice", w[0]),
        });
    }
    Ok(out)
}

/// The candidate delays of a text, as `fit --delay` (`kind` [`DelayKind::State`]) and
/// `fit --input-delay` ([`DelayKind::Input`]) take it: a range `LO:HI[:STEP]` (default
/// `STEP`: `dt`; [`candidates`], [`dead_time_candidates`]) or a list `H1,H2,..` (one
/// number is a list of one; [`candidate_list`], [`dead_time_candidate_list`]).
pub fn parse_delays(text: &str, dt: f64, kind: DelayKind) -> Result<Vec<f64>> {
    let bad = |message: String| Error::Invalid {
        what: format!("delay `{}`", crate::error::printable(text)),
        message,
    };
    let num = |s: &str, what: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                bad(format!(
                    "{what} `{}` is not a finite number",
                    crate::error::printable(s.trim())
                ))
            })
    };
    if text.contains(':') {
        if text.contains(',') {
            return Err(bad(
                "give a range LO:HI[:STEP] or a list H1,H2,.., not both".into(),
            ));
        }
        let parts: Vec<&str> = text.split(':').collect();
        let (lo, hi, step) = match parts.as_slice() {
            [lo, hi] => (num(lo, "LO")?, num(hi, "HI")?, dt),
            [lo, hi, step] => (num(lo, "LO")?, num(hi, "HI")?, num(step, "STEP")?),
            _ => return Err(bad("expected LO:HI, LO:HI:STEP or H1,H2,..".into())),
        };
        return match kind {
            DelayKind::Input => dead_time_candidates(lo, hi, step, dt),
            _ => candidates(lo, hi, step, dt),
        };
    }
    let values = text
        .split(',')
        .map(|s| num(s, "candidate"))
        .collect::<Result<Vec<f64>>>()?;
    match kind {
        DelayKind::Input => dead_time_candidate_list(&values, dt),
        _ => candidate_list(&values, dt),
    }
}
