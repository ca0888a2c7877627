//! The user's linear delay system (model.md §3): the state and observation equations as
//! written, each entry a number or a name ([`Entry`]), the names' values and intensities,
//! and what a name may stand for ([`NameRole`]). [`extend`](super::extend) builds Theorem
//! 2's extended model from it.

use crate::error::{Error, Result};
use std::collections::BTreeMap;

/// An entry of `a0`, `a` or `a_delay`: a known number or a named unknown parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// A known coefficient.
    Known(f64),
    /// An unknown parameter, by name.
    Unknown(String),
}

/// A number, or the name of an unknown parameter (a non-empty string).
#[cfg(feature = "scenario")]
impl<'de> serde::Deserialize<'de> for Entry {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Entry;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number or a parameter's name (a string)")
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<Entry, E> {
                Ok(Entry::Known(v))
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<Entry, E> {
                Ok(Entry::Known(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<Entry, E> {
                Ok(Entry::Known(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Entry, E> {
                if v.trim().is_empty() {
                    return Err(E::custom("a parameter's name must not be empty"));
                }
                Ok(Entry::Unknown(v.to_owned()))
            }
        }
        d.deserialize_any(V)
    }
}

impl Entry {
    /// Known numbers as entries (a vector written in code).
    pub fn known(values: impl IntoIterator<Item = f64>) -> Vec<Entry> {
        values.into_iter().map(Entry::Known).collect()
    }

    /// Rows of known numbers as entries (a matrix written in code).
    pub fn known_rows(rows: impl IntoIterator<Item = Vec<f64>>) -> Vec<Vec<Entry>> {
        rows.into_iter().map(Entry::known).collect()
    }
}

impl From<f64> for Entry {
    fn from(v: f64) -> Self {
        Entry::Known(v)
    }
}

impl From<&str> for Entry {
    fn from(name: &str) -> Self {
        Entry::Unknown(name.to_owned())
    }
}

/// The state equation `dx = (a0 + a x(t) + a_delay x(t-h)) dt + b dW1` (model.md §3):
/// a scenario's `[model]` table.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "scenario",
    derive(serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct StateEquation {
    /// The delay `h > 0`; `None` without delayed feedback (no `a_delay`): the model
    /// then carries a delay of one step of the record's grid, which no term reads
    /// ([`LinearDelaySystem::state_delay`]).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub delay: Option<f64>,
    /// `a0` (length `n`); numbers or parameter names. Empty: zeros (`n` from `a`).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub a0: Vec<Entry>,
    /// `a` (`n x n`), the undelayed matrix; numbers or names of constants.
    pub a: Vec<Vec<Entry>>,
    /// `a_delay` (`n x n`); numbers or parameter names. Empty: no delayed term (a zero
    /// matrix).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub a_delay: Vec<Vec<Entry>>,
    /// `b` (`n x q`), the state noise factor; numbers or names of constants.
    pub b: Vec<Vec<Entry>>,
    /// `bu` (`n x L`): the known input `u(t)` in the drift (model.md §12); numbers or names
    /// of constants. Empty: no input term.
    #[cfg_attr(feature = "scenario", serde(default))]
    pub bu: Vec<Vec<Entry>>,
    /// `bu_delay` (`n x L`): the input `u(t - τ)` after its dead time (model.md §12).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub bu_delay: Vec<Vec<Entry>>,
    /// The input's dead time `τ >= 0`, a whole number of steps (with `bu_delay`).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub input_delay: Option<f64>,
    /// Further state delays, each with its own matrix: the drift gets `a_delay_i x(t -
    /// h_i)` for each (model.md §3, "Several delays"); a scenario's `[[model.delayed]]`.
    /// Empty: the one delay `delay` of `a_delay`, the paper's model.
    #[cfg_attr(feature = "scenario", serde(default))]
    pub delayed: Vec<DelayedTerm>,
}

/// A further delayed term of the state equation, `a_delay x(t - delay)` (model.md §3,
/// "Several delays"): one `[[model.delayed]]` table of a scenario.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "scenario",
    derive(serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct DelayedTerm {
    /// Its delay `h_i > 0`.
    pub delay: f64,
    /// Its matrix (`n x n`); numbers or parameter names, as in `model.a_delay`.
    pub a_delay: Vec<Vec<Entry>>,
}

/// The observation equation `dy = (a0 + a x) dt + b dW2` (model.md §3): a scenario's
/// `[observation]` table.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "scenario",
    derive(serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct ObservationEquation {
    /// `A0` (length `m`); numbers or names of constants. Empty: zeros (`m` from `a`).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub a0: Vec<Entry>,
    /// `A` (`m x n`); numbers or names of constants.
    pub a: Vec<Vec<Entry>>,
    /// `B` (`m x r`); `B Bᵀ` must be positive definite. Numbers or names of constants.
    /// Empty when the noise is given per sample ([`ObservationEquation::noise_std`]).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub b: Vec<Vec<Entry>>,
    /// The noise per sample instead of `b`: `y_k = A0 + A x_k + v_k` with
    /// `v_k ~ N(0, diag(noise_std²))`, i.e. `B = diag(noise_std) sqrt(dt)` (model.md §4,
    /// "Noise per sample"); numbers or names of constants. Empty when `b` is given.
    #[cfg_attr(feature = "scenario", serde(default))]
    pub noise_std: Vec<Entry>,
    /// What a sample is (model.md §4): the derivative over its interval (the paper's form,
    /// the default) or the state at its time ("point", a record's reading).
    #[cfg_attr(feature = "scenario", serde(default))]
    pub samples: Sampling,
    /// `du` (`m x L`): the known input read by the observation, `A0 + du u(t)` (model.md
    /// §12); numbers or names of constants.
    #[cfg_attr(feature = "scenario", serde(default))]
    pub du: Vec<Vec<Entry>>,
}

/// What a sample `y_k` of a record stands for (model.md §4, "Point samples"): the
/// `[observation] samples` of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[non_exhaustive]
pub enum Sampling {
    /// `y_k` is the derivative of the observation process over `[t_k, t_k + dt)`, the form
    /// of the paper's example (25): the Theorem 1 filters integrate `Δy_k = y_k dt`. The
    /// default.
    #[default]
    Derivative,
    /// `y_k = A0 + A x(t_k) + v_k`, `Cov v_k = R / dt`, a point sample: the Theorem 1
    /// filters integrate their moment equations between samples in sub-steps chosen by
    /// accuracy and update `m`, `P` and `P(t,t-h)` at each sample. The `ekf`, the chain
    /// and the particle filter read every sample this way already.
    Point,
}

crate::names::named!(Sampling, "samples" {
    Derivative => "derivative", "y_k is the derivative of the observation over [t_k, t_k + dt) (the paper's form)";
    Point => "point", "y_k = A0 + A x(t_k) + v_k: the Theorem 1 filters integrate between samples in sub-steps and update at each (model.md §4)";
});

/// The user's linear delay system with unknown entries (model.md §3), as written: the
/// state and observation equations (a scenario's `[model]` and `[observation]`, the same
/// types) and the intensity of each parameter's Wiener model.
///
/// Matrices are lists of rows. [`extend`](super::extend) validates everything.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearDelaySystem {
    /// The state equation.
    pub state: StateEquation,
    /// The observation equation.
    pub observation: ObservationEquation,
    /// Intensity `q > 0` of each parameter's Wiener model, by name (default 1).
    pub intensities: BTreeMap<String, f64>,
    /// The known value of a name: wherever it stands it is that constant (and `fit` may
    /// estimate it from there). A name in `a0` or `a_delay` without a value is an unknown
    /// parameter of the extended state; anywhere else a name needs one.
    pub values: BTreeMap<String, f64>,
    /// The sampling interval `dt` of the records, needed (and only used) when the
    /// observation noise is given per sample ([`ObservationEquation::noise_std`]).
    pub sample_dt: Option<f64>,
    /// The integration grid's steps per sample interval, `n >= 1` (model.md §4, "The
    /// integration grid"): the model is integrated on `dt / n` between point samples; 1
    /// integrates on the record's grid. A scenario resolves `[run] substeps` into it
    /// ([`integration_steps`](super::integration_steps)).
    pub substeps: usize,
}

impl LinearDelaySystem {
    /// The paper's example (Section 5, eqs (24)-(26)) with delay `h`:
    /// `dx1 = x2 dt`, `dx2 = θ x2(t-h) dt + dW1`, `dy = x1 dt + dW2`, `dθ = dW3`.
    pub fn paper_example(delay: f64) -> Self {
        let k = Entry::Known;
        Self {
            state: StateEquation {
                delay: Some(delay),
                a0: vec![k(0.0), k(0.0)],
                a: vec![vec![k(0.0), k(1.0)], vec![k(0.0), k(0.0)]],
                a_delay: vec![
                    vec![k(0.0), k(0.0)],
                    vec![k(0.0), Entry::Unknown("theta".into())],
                ],
                b: vec![vec![k(0.0)], vec![k(1.0)]],
                bu: vec![],
                bu_delay: vec![],
                input_delay: None,
                delayed: vec![],
            },
            observation: ObservationEquation {
                a0: vec![k(0.0)],
                a: vec![vec![k(1.0), k(0.0)]],
                b: vec![vec![k(1.0)]],
                noise_std: vec![],
                samples: Sampling::Derivative,
                du: vec![],
            },
            intensities: BTreeMap::new(),
            values: BTreeMap::new(),
            sample_dt: None,
            substeps: 1,
        }
    }
}

/// Where a name stands in a [`LinearDelaySystem`] (model.md §3, "Names"), which says how
/// it can be estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum NameRole {
    /// Only in `model.a0`, `model.a_delay` and `model.a`: without a value, an unknown
    /// parameter of the extended state (estimated online, or fitted as a constant; in `a`
    /// online by the `ekf`, the `erlang-chain` and the `pf` only).
    Parameter,
    /// In a coefficient the extended state cannot hold (`observation.a0`,
    /// `observation.a`): a constant, fitted by maximum likelihood.
    Coefficient,
    /// Only in noise factors (`model.b`, `observation.b`, `observation.noise_std`): a
    /// constant whose sign does not matter, fitted on the log scale.
    NoiseFactor,
}

impl LinearDelaySystem {
    /// The state delay `h` the model carries: `model.delay`, or, without it and without
    /// `a_delay` (no delayed feedback), one step `sample_dt` of the record's grid, which
    /// no term reads (a whole number of steps of the integration grid under it as well,
    /// where the estimators that run on either count it). `a_delay` without a delay is an
    /// error naming `model.delay`; so is no delay and no `sample_dt`.
    pub fn state_delay(&self) -> Result<f64> {
        let missing = |message: &str| Error::Invalid {
            what: "model.delay".into(),
            message: format!("missing field `delay`: {message}"),
        };
        match (self.state.delay, self.sample_dt) {
            (Some(h), _) => Ok(h),
            (None, _) if !self.state.a_delay.is_empty() => Err(missing(
                "model.a_delay is given, and its delayed term a_delay x(t - h) needs the delay h > 0 (leave a_delay out for a model without delayed feedback)",
            )),
            (None, Some(dt)) if dt.is_finite() && dt > 0.0 => Ok(dt),
            (None, Some(dt)) => Err(Error::NotPositive {
                what: "run.dt".into(),
                value: dt,
            }),
            (None, None) => Err(missing(
                "without a delayed term the model carries a delay of one step of the record's grid, and the system has no sample_dt: give the delay, or sample_dt",
            )),
        }
    }
}

impl LinearDelaySystem {
    /// Every name in the system, in the order of first appearance (`model.a0`, `a`,
    /// `a_delay`, `b`, then the observation's `a0`, `a`, `b`, `noise_std`), with its role.
    pub fn names(&self) -> Vec<(String, NameRole)> {
        let (st, obs) = (&self.state, &self.observation);
        let groups: [(NameRole, Vec<&Entry>); 3] = [
            (
                NameRole::Parameter,
                st.a0
                    .iter()
                    .chain(st.a_delay.iter().flatten())
                    .chain(st.delayed.iter().flat_map(|t| t.a_delay.iter().flatten()))
                    .chain(st.a.iter().flatten())
                    .collect(),
            ),
            (
                NameRole::Coefficient,
                obs.a0
                    .iter()
                    .chain(obs.a.iter().flatten())
                    .chain(st.bu.iter().flatten())
                    .chain(st.bu_delay.iter().flatten())
                    .chain(obs.du.iter().flatten())
                    .collect(),
            ),
            (
                NameRole::NoiseFactor,
                st.b.iter()
                    .flatten()
                    .chain(obs.b.iter().flatten())
                    .chain(&obs.noise_std)
                    .collect(),
            ),
        ];
        let mut out: Vec<(String, NameRole)> = Vec::new();
        for (role, entries) in groups {
            for e in entries {
                if let Entry::Unknown(name) = e {
                    match out.iter_mut().find(|(n, _)| n == name) {
                        // a coefficient anywhere makes it one; a noise factor and a
                        // parameter together are a coefficient too (it needs a sign)
                        Some((_, r)) if *r != role => *r = NameRole::Coefficient,
                        Some(_) => {}
                        None => out.push((name.clone(), role)),
                    }
                }
            }
        }
        out
    }

    /// Every field that can hold a name, by its scenario key, as rows of entries (a vector
    /// is one row; `true` for a matrix): `model.a0`, `a`, `a_delay`, each
    /// `model.delayed[i].a_delay`, `b`, `bu`, `bu_delay`, `observation.a0`, `a`, `b`,
    /// `noise_std`, `du`.
    fn fields(&self) -> Vec<(String, bool, Vec<&[Entry]>)> {
        fn rows(m: &[Vec<Entry>]) -> Vec<&[Entry]> {
            m.iter().map(Vec::as_slice).collect()
        }
        let (st, obs) = (&self.state, &self.observation);
        let head = [
            ("model.a0", false, vec![st.a0.as_slice()]),
            ("model.a", true, rows(&st.a)),
            ("model.a_delay", true, rows(&st.a_delay)),
        ];
        let tail = [
            ("model.b", true, rows(&st.b)),
            ("model.bu", true, rows(&st.bu)),
            ("model.bu_delay", true, rows(&st.bu_delay)),
            ("observation.a0", false, vec![obs.a0.as_slice()]),
            ("observation.a", true, rows(&obs.a)),
            ("observation.b", true, rows(&obs.b)),
            (
                "observation.noise_std",
                false,
                vec![obs.noise_std.as_slice()],
            ),
            ("observation.du", true, rows(&obs.du)),
        ];
        let delayed = st.delayed.iter().enumerate().map(|(i, term)| {
            (
                format!("model.delayed[{i}].a_delay"),
                true,
                rows(&term.a_delay),
            )
        });
        head.into_iter()
            .map(|(key, matrix, rows)| (key.to_owned(), matrix, rows))
            .chain(delayed)
            .chain(
                tail.into_iter()
                    .map(|(key, matrix, rows)| (key.to_owned(), matrix, rows)),
            )
            .collect()
    }

    /// The fields where `name` stands, by their scenario keys (`"model.a_delay"`,
    /// `"model.bu"`, `"observation.noise_std"`, …), in the order `model.a0`, `a`,
    /// `a_delay`, `b`, `bu`, `bu_delay`, then the observation's `a0`, `a`, `b`,
    /// `noise_std`, `du`.
    pub fn places(&self, name: &str) -> Vec<String> {
        let is = |e: &Entry| matches!(e, Entry::Unknown(n) if n == name);
        self.fields()
            .into_iter()
            .filter(|(_, _, rows)| rows.iter().any(|r| r.iter().any(is)))
            .map(|(key, _, _)| key)
            .collect()
    }

    /// Where `name` first stands, as a field and an index (`model.bu_delay[0][0]`), in the
    /// same order; `None` if it stands nowhere.
    pub fn position_of(&self, name: &str) -> Option<String> {
        let is = |e: &Entry| matches!(e, Entry::Unknown(n) if n == name);
        self.fields().into_iter().find_map(|(key, matrix, rows)| {
            rows.iter().enumerate().find_map(|(i, row)| {
                row.iter().position(is).map(|j| {
                    if matrix {
                        format!("{key}[{i}][{j}]")
                    } else {
                        format!("{key}[{j}]")
                    }
                })
            })
        })
    }

    /// The system with `name` the known constant `value` wherever it stands (its value and
    /// intensity, if any, dropped): what `fit` evaluates at each candidate.
    pub fn with_constant(&self, name: &str, value: f64) -> Self {
        let mut s = self.clone();
        let set = |e: &mut Entry| {
            if matches!(e, Entry::Unknown(n) if n == name) {
                *e = Entry::Known(value);
            }
        };
        let (st, obs) = (&mut s.state, &mut s.observation);
        st.a0.iter_mut().for_each(set);
        st.a.iter_mut().flatten().for_each(set);
        st.a_delay.iter_mut().flatten().for_each(set);
        for term in &mut st.delayed {
            term.a_delay.iter_mut().flatten().for_each(set);
        }
        st.b.iter_mut().flatten().for_each(set);
        st.bu.iter_mut().flatten().for_each(set);
        st.bu_delay.iter_mut().flatten().for_each(set);
        obs.du.iter_mut().flatten().for_each(set);
        obs.a0.iter_mut().for_each(set);
        obs.a.iter_mut().flatten().for_each(set);
        obs.b.iter_mut().flatten().for_each(set);
        obs.noise_std.iter_mut().for_each(set);
        s.values.remove(name);
        s.intensities.remove(name);
        s
    }
}
