//! The extended-state construction of Theorem 2 (paper Section 4, proof; model.md §3).
//!
//! The user's model is linear with unknown entries:
//!
//! ```text
//! dx = (a0(θ) + a x(t) + a_delay(θ) x(t-h)) dt + b dW1,    x ∈ R^n
//! dy = (A0 + A x) dt + B dW2
//! dθ = sqrt(q) dW3                                           θ ∈ R^p
//! ```
//!
//! [`extend`] builds the bilinear system of Theorem 1 for `z = [x, θ] ∈ R^(n+p)`:
//!
//! 1. known `a0_i` → `c0_i = a0_i`; unknown `a0_i = θ_k` → `a1[i][n+k] = 1`;
//! 2. known `a_ij` → `a1[i][j]`; known `a_delay_ij` → `a1d[i][j]`;
//!    unknown `a_delay_ij = θ_k` → `a2[i][n+k][j] = 1` (the drift gets `θ_k(t) x_j(t-h)`);
//! 3. unknown `a_ij = θ_k` → `a2_now[i][n+k][j] = 1` (the drift gets `θ_k(t) x_j(t)`, a
//!    bilinear term in the *current* state that Theorem 1 does not have: only the `ekf`,
//!    the `erlang-chain` and the `pf` take it, model.md §3);
//! 4. everything else is zero; parameters are numbered unknowns of `a0` first (by
//!    index), then unknowns of `a_delay` row by row, then those of `a` row by row; a name
//!    that appears in several entries is one parameter, and each entry gets its 1.
//!
//! `G = diag[b, sqrt(q) I_p]` and the observation matrix of `z` is `[A, 0_{m×p}]`.
//!
//! A name may stand in any coefficient (model.md §3, "Names"): with a known value
//! ([`LinearDelaySystem::values`]) it is that constant; without one, in `a0`, `a_delay`
//! or `a` it is an unknown parameter of the extended state. Elsewhere — the observation's
//! `a0` and `a`, the noise factors — it would need a bilinear observation or a
//! state-dependent noise: there a name must have a value (and `fit` may estimate it as a
//! constant).

use super::Delays;
use super::system::*;
use crate::error::{Error, Num, Result};
use crate::model::{
    A2Term, Alloc, Bilinear, ConstantCoefficients, DelayModel, ExtraDelay, MatrixOf, VectorOf,
};
use crate::validate;
use nalgebra::{Const, DefaultAllocator, Dim, Dyn, U1};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// The system of Theorem 1 that [`extend`] built, in runtime dimensions: inspect it,
/// print it (`tdfilter extend`), or turn it into a fixed-size [`DelayModel`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExtendedModel {
    /// Dimension `n` of the original state `x`.
    pub n: usize,
    /// The parameters, in the order of their components in `z = [x, θ]`.
    pub parameters: Vec<String>,
    /// `c0` (length `N = n + p`).
    pub c0: DVector<f64>,
    /// `a1` (`N x N`).
    pub a1: DMatrix<f64>,
    /// `a1d` (`N x N`).
    pub a1d: DMatrix<f64>,
    /// The non-zero terms of `a2` (0-based).
    pub a2: Vec<A2Term>,
    /// The non-zero terms of the bilinear tensor in the current state, `c z_j(t) z_k(t)`
    /// (an unknown in `a`; 0-based): not a term of Theorem 1 (model.md §3).
    pub a2_now: Vec<A2Term>,
    /// `G = diag[b, sqrt(q) I_p]` (`N x (q_b + p)`).
    pub g: DMatrix<f64>,
    /// The observation's `A0` (length `M`).
    pub obs_a0: DVector<f64>,
    /// The observation matrix of `z`, `[A, 0]` (`M x N`).
    pub obs_a: DMatrix<f64>,
    /// The observation's `B` (`M x r`).
    pub obs_b: DMatrix<f64>,
    /// The delays: the state delay `h` and the known input's dead time `τ`.
    pub delays: Delays,
    /// The further state delays with their terms (model.md §3, "Several delays"), over
    /// `z`; empty for one delay.
    pub extra_delays: Vec<ExtraDelay<Dyn>>,
    /// What a sample stands for (model.md §4, "Point samples").
    pub samples: Sampling,
    /// Whether the observation noise was given per sample (`observation.noise_std`,
    /// model.md §4 "Noise per sample"): then `R = diag(noise_std²) dt` scales with `dt`.
    pub noise_per_sample: bool,
    /// The known input's coefficients, if the model has an input (model.md §12).
    pub input: Option<InputModel>,
    /// The integration grid's steps per sample, `n >= 1` (model.md §4, "The integration
    /// grid"; [`LinearDelaySystem::substeps`]).
    pub substeps: usize,
    /// The steps of this model's grid per sample: 1 on a record's grid; `n` for the model
    /// on its integration grid ([`ExtendedModel::on_integration_grid`]), whose samples fall
    /// every `n` steps with nothing observed between (what lets the `ekf`'s steady state be
    /// periodic, model.md §8).
    pub sampled_every: usize,
}

/// How a known input `u(t) ∈ R^L` enters the extended model (model.md §12): the drift gets
/// `bu u(t) + bu_delay u(t - τ)`, the observation's `A0` gets `du u(t)` — a known,
/// time-varying `c0(t)` and `A0(t)`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputModel {
    /// `L`, the number of inputs.
    pub inputs: usize,
    /// `bu` over `z` (`N x L`; zero in the parameters' rows).
    pub bu: DMatrix<f64>,
    /// `bu_delay` over `z` (`N x L`).
    pub bu_delay: DMatrix<f64>,
    /// `du` (`M x L`).
    pub du: DMatrix<f64>,
}

/// How the true parameters evolve in a simulation (model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParameterModel {
    /// Held at their true values: the paper's simulation. The default.
    #[default]
    Constant,
    /// Wiener processes `dθ = sqrt(q) dW3`, as the filter's model has them.
    Wiener,
}

crate::names::named!(ParameterModel, "parameter model" {
    Constant => "constant", "the true parameters are held constant (the paper's simulation)";
    Wiener => "wiener", "the true parameters follow the filter's model dθ = sqrt(q) dW3";
});

/// The value of an entry where a name can only be a known constant: a number, or a
/// name's [`LinearDelaySystem::values`] entry; a name without one is refused, saying where
/// it stands (model.md §3, "Names").
pub(super) fn constant(
    values: &BTreeMap<String, f64>,
    what: &str,
    index: String,
    e: &Entry,
) -> Result<f64> {
    match e {
        Entry::Known(v) => known(what, index, *v),
        Entry::Unknown(name) => match values.get(name) {
            Some(&v) => known(&format!("value of `{name}`"), String::new(), v),
            None => Err(Error::ConstantOnly {
                name: name.clone(),
                position: format!("{what}{index}"),
            }),
        },
    }
}

/// A matrix written as rows of entries that can only be constants (`ncols` columns, or
/// as many as the first row has, at least one).
pub(super) fn rows_to_matrix(
    what: &str,
    rows: &[Vec<Entry>],
    nrows: usize,
    ncols: Option<usize>,
    values: &BTreeMap<String, f64>,
) -> Result<DMatrix<f64>> {
    let cols = ncols.unwrap_or_else(|| rows.first().map_or(0, Vec::len));
    if ncols.is_none() && cols == 0 {
        return Err(Error::Shape {
            what: what.into(),
            expected_rows: nrows,
            expected_cols: 1,
            found_rows: rows.len(),
            found_cols: rows.iter().map(Vec::len).find(|&c| c != 0).unwrap_or(0),
        });
    }
    validate::rows(what, rows, nrows, cols)?;
    let mut m = DMatrix::zeros(nrows, cols);
    for (i, row) in rows.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            m[(i, j)] = constant(values, what, format!("[{i}][{j}]"), e)?;
        }
    }
    Ok(m)
}

/// The known input's coefficients and its dead time `τ` (model.md §12), `None` when no
/// `bu`, `bu_delay` or `du` is given: every one given has `L` columns, and `input_delay`
/// comes with `bu_delay`.
pub(super) fn input_model(
    sys: &LinearDelaySystem,
    n: usize,
    big_n: usize,
    m: usize,
) -> Result<Option<(InputModel, f64)>> {
    let (st, obs) = (&sys.state, &sys.observation);
    // (what, rows, rows written, rows over z)
    let given = [
        ("model.bu", &st.bu, n, big_n),
        ("model.bu_delay", &st.bu_delay, n, big_n),
        ("observation.du", &obs.du, m, m),
    ];
    let Some(inputs) = given
        .iter()
        .find(|(_, rows, _, _)| !rows.is_empty())
        .map(|(_, rows, _, _)| rows.first().map_or(0, Vec::len))
    else {
        if st.input_delay.is_some() {
            return Err(Error::Invalid {
                what: "model.input_delay".into(),
                message:
                    "a dead time without an input term: give bu_delay (and the record's u columns)"
                        .into(),
            });
        }
        return Ok(None);
    };
    if inputs == 0 {
        return Err(Error::Invalid {
            what: "model.bu".into(),
            message: "an input term with no columns (one column per input u1..uL)".into(),
        });
    }
    let matrix = |(what, rows, r, over): (&str, &Vec<Vec<Entry>>, usize, usize)| {
        let mut out = DMatrix::zeros(over, inputs);
        if !rows.is_empty() {
            let known = rows_to_matrix(what, rows, r, Some(inputs), &sys.values)?;
            out.view_mut((0, 0), (r, inputs)).copy_from(&known);
        }
        Ok::<_, Error>(out)
    };
    let [bu, bu_delay, du] = given;
    let delay = match (st.bu_delay.is_empty(), st.input_delay) {
        (true, None) => 0.0,
        (true, Some(_)) => {
            return Err(Error::Invalid {
                what: "model.input_delay".into(),
                message: "a dead time without bu_delay, the term u(t - τ) it delays".into(),
            });
        }
        (false, None) => {
            return Err(Error::Invalid {
                what: "model.input_delay".into(),
                message: "missing: bu_delay needs the input's dead time τ".into(),
            });
        }
        (false, Some(tau)) if tau.is_finite() && tau >= 0.0 => tau,
        (false, Some(tau)) => {
            return Err(Error::Invalid {
                what: "model.input_delay".into(),
                message: format!(
                    "{} is not a dead time: τ must be finite and >= 0 (0: no dead time)",
                    Num(tau)
                ),
            });
        }
    };
    Ok(Some((
        InputModel {
            inputs,
            bu: matrix(bu)?,
            bu_delay: matrix(bu_delay)?,
            du: matrix(du)?,
        },
        delay,
    )))
}

/// The observation's noise factor `B`: `observation.b` as written, or from the noise per
/// sample, `B = diag(noise_std) sqrt(dt)` (model.md §4, "Noise per sample").
pub(super) fn observation_noise(sys: &LinearDelaySystem, m: usize) -> Result<DMatrix<f64>> {
    let obs = &sys.observation;
    match (obs.b.is_empty(), obs.noise_std.is_empty()) {
        (false, true) => rows_to_matrix("observation.b", &obs.b, m, None, &sys.values),
        (true, false) => {
            if obs.noise_std.len() != m {
                return Err(Error::Length {
                    what: "observation.noise_std".into(),
                    expected: m,
                    found: obs.noise_std.len(),
                });
            }
            let dt = sys.sample_dt.ok_or_else(|| Error::Invalid {
                what: "observation.noise_std".into(),
                message: "the noise per sample needs the sampling interval dt (run.dt)".into(),
            })?;
            if !(dt.is_finite() && dt > 0.0) {
                return Err(Error::NotPositive {
                    what: "run.dt".into(),
                    value: dt,
                });
            }
            let mut b = DMatrix::zeros(m, m);
            for (i, e) in obs.noise_std.iter().enumerate() {
                let sigma = constant(&sys.values, "observation.noise_std", format!("[{i}]"), e)?;
                if sigma.is_nan() || sigma <= 0.0 {
                    return Err(Error::NotPositive {
                        what: format!("observation.noise_std[{i}]"),
                        value: sigma,
                    });
                }
                b[(i, i)] = sigma * dt.sqrt();
            }
            Ok(b)
        }
        (false, false) => Err(Error::Invalid {
            what: "observation".into(),
            message: "give the noise as b or per sample as noise_std, not both".into(),
        }),
        (true, true) => Err(Error::Invalid {
            what: "observation".into(),
            message: "the noise is missing: give b (the factor of dW2) or noise_std (per sample)"
                .into(),
        }),
    }
}

pub(super) fn check_entry_rows(what: &str, rows: &[Vec<Entry>], n: usize) -> Result<()> {
    validate::rows(what, rows, n, n)
}

pub(super) fn known(what: &str, index: String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite {
            what: what.into(),
            index,
            value,
        })
    }
}

/// The parameter names for a message: comma separated, or `(none)`.
pub(crate) fn known_list(parameters: &[String]) -> String {
    if parameters.is_empty() {
        "(none)".into()
    } else {
        parameters.join(", ")
    }
}

/// A parameter's name must be an identifier (`[A-Za-z_][A-Za-z0-9_]*`: it becomes the
/// column names `NAME`, `m_NAME`, `var_NAME`) of none of the kinds of column the library's
/// tables have ([`Column::clash`](crate::columns::Column::clash): `t`, `x1..`, `y1..`, `u1..`,
/// `m_*`, `var_*`, `loglik`, the diagnostics, `delay`, `input_delay`), so that every table
/// written for the model reads back as written. `position` is where the name stands
/// (`model.bu_delay[0][0]`), for the message.
pub fn check_parameter_name(name: &str, position: &str) -> Result<()> {
    let identifier = name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !identifier {
        return Err(Error::Invalid {
            what: format!("parameter `{}` in {position}", crate::error::printable(name)),
            message: "a parameter's name must be an identifier ([A-Za-z_][A-Za-z0-9_]*): it names output columns".into(),
        });
    }
    match crate::columns::Column::clash(name) {
        Some(column) => Err(Error::ReservedName {
            name: name.to_owned(),
            position: position.to_owned(),
            column: column.family(),
            holds: column.help(),
        }),
        None => Ok(()),
    }
}

/// The largest condition number of `R = B Bᵀ` accepted: above it `R⁻¹` has too few
/// correct digits for the gain `P Aᵀ R⁻¹`.
pub const MAX_CONDITION: f64 = 1e12;

/// Build the extended bilinear system of Theorem 2 from `sys`, validating it.
pub fn extend(sys: &LinearDelaySystem) -> Result<ExtendedModel> {
    let st = &sys.state;
    // n from a0, or from a where a0 is left out (zeros)
    let (n, n_from) = match st.a0.len() {
        0 => (st.a.len(), "model.a"),
        n => (n, "model.a0"),
    };
    if n == 0 {
        return Err(Error::Length {
            what: n_from.into(),
            expected: 1,
            found: 0,
        });
    }
    let delay = sys.state_delay()?;
    if !(delay.is_finite() && delay > 0.0) {
        return Err(Error::NotPositive {
            what: "model.delay".into(),
            value: delay,
        });
    }
    check_entry_rows("model.a", &st.a, n)?;
    if !st.a_delay.is_empty() {
        check_entry_rows("model.a_delay", &st.a_delay, n)?;
    }
    if !st.delayed.is_empty() && st.a_delay.is_empty() {
        return Err(Error::Invalid {
            what: "model.delayed".into(),
            message: "further delayed terms need the first one: give model.delay and model.a_delay (the term a_delay x(t - h)) before [[model.delayed]]".into(),
        });
    }
    for (t, term) in st.delayed.iter().enumerate() {
        if !(term.delay.is_finite() && term.delay > 0.0) {
            return Err(Error::NotPositive {
                what: format!("model.delayed[{t}].delay"),
                value: term.delay,
            });
        }
        check_entry_rows(&format!("model.delayed[{t}].a_delay"), &term.a_delay, n)?;
    }
    let values = &sys.values;
    for (name, &v) in values {
        if !sys.names().iter().any(|(n, _)| n == name) {
            return Err(Error::UnusedParameter {
                what: "parameters (a value)".into(),
                name: name.clone(),
                known: known_list(&sys.names().into_iter().map(|(n, _)| n).collect::<Vec<_>>()),
            });
        }
        known(&format!("parameters.{name}.value"), String::new(), v)?;
    }
    let b = rows_to_matrix("model.b", &st.b, n, None, values)?;
    let (m, m_from) = match sys.observation.a0.len() {
        0 => (sys.observation.a.len(), "observation.a"),
        m => (m, "observation.a0"),
    };
    if m == 0 {
        return Err(Error::Length {
            what: m_from.into(),
            expected: 1,
            found: 0,
        });
    }
    let obs_a0 = if sys.observation.a0.is_empty() {
        DVector::zeros(m)
    } else {
        DVector::from_iterator(
            m,
            sys.observation
                .a0
                .iter()
                .enumerate()
                .map(|(i, e)| constant(values, "observation.a0", format!("[{i}]"), e))
                .collect::<Result<Vec<f64>>>()?,
        )
    };
    let obs_a = rows_to_matrix("observation.a", &sys.observation.a, m, Some(n), values)?;
    let obs_b = observation_noise(sys, m)?;
    for (what, f) in [("model.b", &b), ("observation.b", &obs_b)] {
        let q = f * f.transpose();
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                what: what.into(),
                message: format!(
                    "b bᵀ has the entry {} at [{}][{}]: the noise intensity overflows double precision",
                    Num(q[i]),
                    i % q.nrows(),
                    i / q.nrows()
                ),
            });
        }
    }
    let r = &obs_b * obs_b.transpose();
    if r.clone().cholesky().is_none() {
        return Err(Error::NotPositiveDefinite {
            what: "observation.b bᵀ (R)".into(),
        });
    }
    // A numerically singular R passes Cholesky by rounding and fails mid-run instead.
    let eig = r.symmetric_eigenvalues();
    let (lo, hi) = eig.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &l| {
        (lo.min(l), hi.max(l))
    });
    let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    if condition > MAX_CONDITION {
        return Err(Error::Invalid {
            what: "observation.b".into(),
            message: format!(
                "b bᵀ (R) has condition number {}, above {}: the observation noise is singular to working precision",
                Num(condition),
                Num(MAX_CONDITION)
            ),
        });
    }

    // Parameter order (rule 3): unknowns of a0 by index, then of a_delay row by row; a
    // name with a value is that constant, not a parameter.
    let mut parameters: Vec<String> = Vec::new();
    let mut index_of = |name: &str| match parameters.iter().position(|p| p == name) {
        Some(k) => k,
        None => {
            parameters.push(name.to_owned());
            parameters.len() - 1
        }
    };
    let unknown = |e: &Entry| match e {
        Entry::Unknown(name) if !values.contains_key(name) => Some(name.clone()),
        _ => None,
    };
    let mut a0_unknown = Vec::new();
    for (i, e) in st.a0.iter().enumerate() {
        if let Some(name) = unknown(e) {
            a0_unknown.push((i, index_of(&name)));
        }
    }
    let mut ad_unknown = Vec::new();
    for (i, row) in st.a_delay.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            if let Some(name) = unknown(e) {
                ad_unknown.push((i, j, index_of(&name)));
            }
        }
    }
    let mut extra_unknown = Vec::new();
    for (t, term) in st.delayed.iter().enumerate() {
        for (i, row) in term.a_delay.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                if let Some(name) = unknown(e) {
                    extra_unknown.push((t, i, j, index_of(&name)));
                }
            }
        }
    }
    let mut a_unknown = Vec::new();
    for (i, row) in st.a.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            if let Some(name) = unknown(e) {
                a_unknown.push((i, j, index_of(&name)));
            }
        }
    }
    for (name, _) in sys.names() {
        let position = sys.position_of(&name).unwrap_or_default();
        check_parameter_name(&name, &position)?;
    }
    let mut a1_known = DMatrix::zeros(n, n);
    for (row, r) in st.a.iter().enumerate() {
        for (col, e) in r.iter().enumerate() {
            if unknown(e).is_none() {
                a1_known[(row, col)] = constant(values, "model.a", format!("[{row}][{col}]"), e)?;
            }
        }
    }
    for (name, &q) in &sys.intensities {
        if !parameters.contains(name) {
            return Err(Error::UnusedParameter {
                what: "parameters".into(),
                name: name.clone(),
                known: known_list(&parameters),
            });
        }
        if !(q.is_finite() && q > 0.0) {
            return Err(Error::NotPositive {
                what: format!("parameters.{name}.intensity"),
                value: q,
            });
        }
    }

    let p = parameters.len();
    let big_n = n + p;
    let mut c0 = DVector::zeros(big_n);
    let mut a1 = DMatrix::zeros(big_n, big_n);
    let mut a1d = DMatrix::zeros(big_n, big_n);
    let mut a2 = Vec::new();
    // Rule 1.
    for (i, e) in st.a0.iter().enumerate() {
        if unknown(e).is_none() {
            c0[i] = constant(values, "model.a0", format!("[{i}]"), e)?;
        }
    }
    for &(i, k) in &a0_unknown {
        a1[(i, n + k)] = 1.0;
    }
    // Rule 2.
    a1.view_mut((0, 0), (n, n)).copy_from(&a1_known);
    for (i, row) in st.a_delay.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            if unknown(e).is_none() {
                a1d[(i, j)] = constant(values, "model.a_delay", format!("[{i}][{j}]"), e)?;
            }
        }
    }
    for &(i, j, k) in &ad_unknown {
        a2.push(A2Term {
            i,
            j: n + k,
            k: j,
            c: 1.0,
        });
    }
    let mut extra_delays = Vec::with_capacity(st.delayed.len());
    for (t, term) in st.delayed.iter().enumerate() {
        let what = format!("model.delayed[{t}].a_delay");
        let mut a1d = DMatrix::zeros(big_n, big_n);
        for (i, row) in term.a_delay.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                if unknown(e).is_none() {
                    a1d[(i, j)] = constant(values, &what, format!("[{i}][{j}]"), e)?;
                }
            }
        }
        let terms = extra_unknown
            .iter()
            .filter(|u| u.0 == t)
            .map(|&(_, i, j, k)| A2Term {
                i,
                j: n + k,
                k: j,
                c: 1.0,
            })
            .collect();
        extra_delays.push(ExtraDelay {
            delay: term.delay,
            a1d,
            a2: Bilinear::new(terms, big_n)?,
        });
    }
    let a2_now: Vec<A2Term> = a_unknown
        .iter()
        .map(|&(i, j, k)| A2Term {
            i,
            j: n + k,
            k: j,
            c: 1.0,
        })
        .collect();
    let q_b = b.ncols();
    let mut g = DMatrix::zeros(big_n, q_b + p);
    g.view_mut((0, 0), (n, q_b)).copy_from(&b);
    for (k, name) in parameters.iter().enumerate() {
        g[(n + k, q_b + k)] = sys.intensities.get(name).copied().unwrap_or(1.0).sqrt();
    }
    let mut obs_z = DMatrix::zeros(m, big_n);
    obs_z.view_mut((0, 0), (m, n)).copy_from(&obs_a);
    let input = input_model(sys, n, big_n, m)?;
    let substeps = match (sys.substeps, sys.observation.samples) {
        (0, _) => {
            return Err(Error::Invalid {
                what: "run.substeps".into(),
                message: "at least one integration step per sample".into(),
            });
        }
        (1, _) | (_, Sampling::Point) => sys.substeps,
        _ => {
            return Err(Error::Invalid {
                what: "run.substeps".into(),
                message: "integration steps between samples need point samples (model.md §4)"
                    .into(),
            });
        }
    };
    Ok(ExtendedModel {
        n,
        parameters,
        c0,
        a1,
        a1d,
        a2,
        a2_now,
        g,
        obs_a0,
        obs_a: obs_z,
        obs_b,
        delays: Delays::state(delay).with_input(input.as_ref().map_or(0.0, |i| i.1)),
        extra_delays,
        samples: sys.observation.samples,
        noise_per_sample: !sys.observation.noise_std.is_empty(),
        substeps,
        sampled_every: 1,
        input: input.map(|i| i.0),
    })
}

impl ExtendedModel {
    /// The same model on its integration grid (model.md §4, "The integration grid"), for
    /// a grid of step `dt / n`: the observation's `B` divided by `sqrt(n)`, so that a
    /// sample's noise covariance `R_inner / (dt / n)` stays the record's `R / dt`, and one
    /// step per sample of that grid.
    pub fn on_integration_grid(&self) -> ExtendedModel {
        let scale = (self.substeps.max(1) as f64).sqrt().recip();
        ExtendedModel {
            obs_b: &self.obs_b * scale,
            substeps: 1,
            sampled_every: self.substeps.max(1),
            ..self.clone()
        }
    }

    /// Whether the model is integrated exactly between point samples (model.md §4, "Exact
    /// between samples"): point samples of a linear model (nothing unknown in the state)
    /// without a delayed state term, `a1d = 0` — the `ekf` then steps once a sample with
    /// the matrix exponential ([`ExactTransition`](super::ExactTransition)).
    pub fn exact_between_samples(&self) -> bool {
        self.linear_between_samples()
            && self.a1d.iter().all(|v| *v == 0.0)
            && self.extra_delays.is_empty()
    }

    /// Point samples of a linear model (nothing unknown in the state), a delayed term or
    /// not: the `erlang-chain`, whose stages make the delay an ordinary linear system, then
    /// steps once a sample with that system's matrix exponential (model.md §4, "Exact
    /// between samples").
    pub fn linear_between_samples(&self) -> bool {
        self.samples == Sampling::Point
            && self.a2.is_empty()
            && self.a2_now.is_empty()
            && self.extra_delays.iter().all(|t| t.a2.terms().is_empty())
    }

    /// Every state delay, the first (`h`, `model.delay`) then the further ones in their
    /// order (model.md §3, "Several delays").
    pub fn state_delays(&self) -> Vec<f64> {
        std::iter::once(self.delays.state)
            .chain(self.extra_delays.iter().map(|t| t.delay))
            .collect()
    }

    /// `N = n + p`, the dimension of `z`.
    pub fn dim(&self) -> usize {
        self.c0.len()
    }

    /// `M`, the dimension of the observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_a0.len()
    }

    /// `L`, the number of known inputs (0 without an input, model.md §12).
    pub fn inputs(&self) -> usize {
        self.input.as_ref().map_or(0, |i| i.inputs)
    }

    /// Names of the components of `z`: `x1 .. xn`, then the parameters.
    pub fn state_names(&self) -> Vec<String> {
        (1..=self.n)
            .map(|i| format!("x{i}"))
            .chain(self.parameters.iter().cloned())
            .collect()
    }

    /// How many components of the delayed state the drift reads (`r`: non-zero columns of
    /// `a1d`, delayed indices of `a2`, over every delayed term); the EKF keeps `N + r d`
    /// entries, `d` the longest delay's steps (model.md §8).
    pub fn delayed_components(&self) -> usize {
        let first = crate::model::delayed_components(self.dim(), |i, k| self.a1d[(i, k)], &self.a2);
        let extra = self.extra_delays.iter().map(|t| {
            crate::model::delayed_components(self.dim(), |i, k| t.a1d[(i, k)], t.a2.terms())
        });
        crate::model::union_of_components(std::iter::once(first).chain(extra)).len()
    }

    /// The noise rows of the truth's `G`: those of the state, and of the parameters when
    /// they follow a Wiener process in the simulation.
    pub fn noise_rows(&self, model: ParameterModel) -> DVector<f64> {
        let on = if model == ParameterModel::Wiener {
            1.0
        } else {
            0.0
        };
        DVector::from_fn(self.dim(), |i, _| if i < self.n { 1.0 } else { on })
    }

    /// The model of Theorem 1 with fixed sizes `N`, `M` (stack matrices, the fastest path
    /// for small systems); an error naming both sizes unless they are the model's.
    pub fn to_model<const N: usize, const M: usize>(
        &self,
        t0: f64,
    ) -> Result<DelayModel<Const<N>, Const<M>>> {
        self.to_model_in(Const::<N>, Const::<M>, t0)
    }

    /// The model of Theorem 1 with runtime sizes (`Dyn`): any `N` and `M`, nothing to
    /// count by hand. Constant coefficients, so it is checked once (at `t = 0`).
    pub fn dyn_model(&self) -> Result<DelayModel<Dyn, Dyn>> {
        self.to_model_in(Dyn(self.dim()), Dyn(self.obs_dim()), 0.0)
    }

    /// The model of Theorem 1 in dimensions `d`, `o` (`Const<N>` or `Dyn`), checked at `t0`.
    pub fn to_model_in<D: Dim, O: Dim>(&self, d: D, o: O, t0: f64) -> Result<DelayModel<D, O>>
    where
        DefaultAllocator: Alloc<D, O>,
    {
        if self.dim() != d.value() || self.obs_dim() != o.value() {
            return Err(Error::DimensionMismatch {
                n: self.dim(),
                m: self.obs_dim(),
                expected_n: d.value(),
                expected_m: o.value(),
            });
        }
        let (n, m) = (d.value(), o.value());
        let g = square_factor(&self.g, n, false);
        let b = square_factor(&self.obs_b, m, true);
        let coefficients = ConstantCoefficients {
            c0: VectorOf::<D>::from_column_slice_generic(d, U1, self.c0.as_slice()),
            a1: MatrixOf::from_column_slice_generic(d, d, self.a1.as_slice()),
            a1d: MatrixOf::from_column_slice_generic(d, d, self.a1d.as_slice()),
            g: MatrixOf::from_column_slice_generic(d, d, g.as_slice()),
            obs_a0: VectorOf::<O>::from_column_slice_generic(o, U1, self.obs_a0.as_slice()),
            obs_a: MatrixOf::from_column_slice_generic(o, d, self.obs_a.as_slice()),
            obs_b: MatrixOf::from_column_slice_generic(o, o, b.as_slice()),
        };
        DelayModel::new(
            coefficients,
            Bilinear::new(self.a2.clone(), n)?,
            self.delays.state,
            t0,
        )?
        .with_current_bilinear(Bilinear::new(self.a2_now.clone(), n)?)?
        .with_extra_delays(
            self.extra_delays
                .iter()
                .map(|t| t.to_dim(d))
                .collect::<Result<_>>()?,
        )?
        .with_input(self.input.clone(), self.delays.input)
    }
}

impl<const N: usize, const M: usize> TryFrom<&ExtendedModel> for DelayModel<Const<N>, Const<M>> {
    type Error = Error;
    /// `DelayModel::<Const<3>, Const<1>>::try_from(&extended)`: the fixed-size model (its
    /// constant coefficients are checked at `t = 0`, which for them is every time).
    fn try_from(e: &ExtendedModel) -> Result<Self> {
        e.to_model::<N, M>(0.0)
    }
}

/// A `rows x rows` factor `F` with `F Fᵀ = X Xᵀ`.
pub(super) fn square_factor(
    x: &DMatrix<f64>,
    rows: usize,
    positive_definite: bool,
) -> DMatrix<f64> {
    if x.ncols() <= rows {
        let mut f = DMatrix::zeros(rows, rows);
        f.view_mut((0, 0), (rows, x.ncols())).copy_from(x);
        return f;
    }
    let xxt = x * x.transpose();
    if positive_definite && let Some(c) = xxt.clone().cholesky() {
        return c.l();
    }
    let eig = xxt.symmetric_eigen();
    let sqrt = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    &eig.eigenvectors * DMatrix::from_diagonal(&sqrt)
}
