//! The table layout of a run with one estimator, owned here for the command line's CSV,
//! Python's `Run`, the page's "Download CSV" and the reading of such a file back
//! (`tdfilter plot`): adding a column is this file.

use super::Row;
use crate::error::{Error, Result};
use std::ops::Range;

/// A kind of column of the tables the library writes: a run's ([`TableLayout`]), a
/// forecast's ([`crate::studies::predictive::Forecast::columns`]), the diagnostics of
/// `simulate --diagnostics`, the delays of a fit (the first column of its profile, the
/// names of its estimates). The layouts are written in these columns and nothing else,
/// so [`Column::clash`] — what a parameter's name may not be — is derived from them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Column {
    /// `t`, the grid time.
    Time,
    /// `x1..xn`, the true state.
    State,
    /// `y1..yM`, the samples.
    Sample,
    /// `u1..uL`, the known input (model.md §12).
    Input,
    /// `m_<name>`, an estimate's mean (a forecast's `m_y1..` too).
    Mean,
    /// `var_<name>`, its variance.
    Variance,
    /// `loglik`, the cumulative log-likelihood (model.md §9).
    Loglik,
    /// `ptd_bound_ratio`, a diagnostic of `simulate --diagnostics`.
    PtdBoundRatio,
    /// `min_eig_p`, a diagnostic of `simulate --diagnostics`.
    MinEigP,
    /// `delay`, the state delay a fit profiles.
    Delay,
    /// `input_delay`, the dead time a fit profiles (model.md §12).
    InputDelay,
}

/// How a [`Column`]'s names are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pattern {
    /// The one name.
    Fixed(&'static str),
    /// The prefix and a number `1, 2, ..`.
    Numbered(&'static str),
    /// The prefix and another column's name.
    Prefixed(&'static str),
}

impl Column {
    /// Every kind of column.
    pub const ALL: &'static [Column] = &[
        Column::Time,
        Column::State,
        Column::Sample,
        Column::Input,
        Column::Mean,
        Column::Variance,
        Column::Loglik,
        Column::PtdBoundRatio,
        Column::MinEigP,
        Column::Delay,
        Column::InputDelay,
    ];

    /// The diagnostics columns of `simulate --diagnostics`, in order.
    pub const DIAGNOSTICS: [Column; 2] = [Column::PtdBoundRatio, Column::MinEigP];

    const fn pattern(self) -> Pattern {
        match self {
            Column::Time => Pattern::Fixed("t"),
            Column::State => Pattern::Numbered("x"),
            Column::Sample => Pattern::Numbered("y"),
            Column::Input => Pattern::Numbered("u"),
            Column::Mean => Pattern::Prefixed("m_"),
            Column::Variance => Pattern::Prefixed("var_"),
            Column::Loglik => Pattern::Fixed("loglik"),
            Column::PtdBoundRatio => Pattern::Fixed("ptd_bound_ratio"),
            Column::MinEigP => Pattern::Fixed("min_eig_p"),
            Column::Delay => Pattern::Fixed("delay"),
            Column::InputDelay => Pattern::Fixed("input_delay"),
        }
    }

    /// The column's name (`t`, `loglik`, …), or its prefix (`x`, `m_`, …).
    pub const fn name(self) -> &'static str {
        match self.pattern() {
            Pattern::Fixed(s) | Pattern::Numbered(s) | Pattern::Prefixed(s) => s,
        }
    }

    /// The `i`-th of a numbered column, 1-based: `x3`, `y1`, `u2`.
    pub fn numbered(self, i: usize) -> String {
        format!("{}{i}", self.name())
    }

    /// A prefixed column of `name`: `m_theta`, `var_x1`.
    pub fn of(self, name: &str) -> String {
        format!("{}{name}", self.name())
    }

    /// What the column holds, for a message.
    pub const fn help(self) -> &'static str {
        match self {
            Column::Time => "the grid time",
            Column::State => "the true state of a simulated run",
            Column::Sample => "the samples, and a forecast's m_y1.., var_y1..",
            Column::Input => "the known input of a record or a simulated run, model.md §12",
            Column::Mean => "the estimates' means",
            Column::Variance => "the estimates' variances",
            Column::Loglik => "the cumulative log-likelihood",
            Column::PtdBoundRatio | Column::MinEigP => {
                "a covariance diagnostic of simulate --diagnostics"
            }
            Column::Delay => "the state delay fit profiles, its profile's first column",
            Column::InputDelay => "the dead time fit profiles, model.md §12",
        }
    }

    /// The columns of this kind for a message: `loglik`, `u1, u2, ..`, `m_<name>`.
    pub fn family(self) -> String {
        match self.pattern() {
            Pattern::Fixed(s) => s.to_owned(),
            Pattern::Numbered(p) => format!("{p}1, {p}2, .."),
            Pattern::Prefixed(p) => format!("{p}<name>"),
        }
    }

    /// Whether `name` is a column of this kind.
    pub fn matches(self, name: &str) -> bool {
        match self.pattern() {
            Pattern::Fixed(s) => name == s,
            Pattern::Numbered(p) => name
                .strip_prefix(p)
                .is_some_and(|rest| !rest.is_empty() && rest.chars().all(|c| c.is_ascii_digit())),
            Pattern::Prefixed(p) => name.starts_with(p),
        }
    }

    /// The column a parameter named `name` would collide with, if any. A parameter's
    /// columns are `name` (a simulated run's truth), `m_name` and `var_name`; none of
    /// them meets another table column exactly when `name` is of none of the kinds of
    /// [`Column::ALL`] (no fixed name begins with a prefix).
    ///
    /// ```
    /// use tdfilter::run::Column;
    /// assert_eq!(Column::clash("u1"), Some(Column::Input));
    /// assert_eq!(Column::clash("m_theta"), Some(Column::Mean));
    /// assert_eq!(Column::clash("theta"), None);
    /// ```
    pub fn clash(name: &str) -> Option<Column> {
        Column::ALL.iter().copied().find(|c| c.matches(name))
    }
}

/// The columns of a run's table and where each quantity sits:
///
/// * a simulated run (`tdfilter simulate`): `t`, the true state `names..`, `y1..yM`, the
///   known input `u1..uL` when the model has one (model.md §12), then the estimate;
/// * a filtered record (`tdfilter filter`): `t`, then the estimate;
///
/// the estimate being `m_<name>..`, `var_<name>..` (the diagonal of `P`) and `loglik`
/// (cumulative, model.md §9). The extended state's names are `x1..xn` and then the
/// parameters' (which may not be named like any [`Column`],
/// [`crate::model::check_parameter_name`]).
///
/// ```
/// use tdfilter::run::TableLayout;
/// let names = vec!["x1".to_string(), "x2".into(), "theta".into()];
/// let sim = TableLayout::simulated(names.clone(), 1);
/// assert_eq!(sim.header().join(","), "t,x1,x2,theta,y1,m_x1,m_x2,m_theta,var_x1,var_x2,var_theta,loglik");
/// assert_eq!(sim.means(), 5..8);
/// let read = TableLayout::from_header(&sim.header())?;
/// assert_eq!(read.layout, sim);
/// assert_eq!(read.layout.states(), 2);
/// # Ok::<(), tdfilter::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableLayout {
    names: Vec<String>,
    /// `Some(M)` for a simulated run (the truth and the samples are columns).
    record: Option<usize>,
    /// `L`, the input columns of a simulated run (0: none).
    inputs: usize,
}

/// A table's layout read from its header, with the position in the header of every
/// column of the layout (other columns — the diagnostics, a user's — are left out).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadLayout {
    /// The layout.
    pub layout: TableLayout,
    /// `positions[i]`: the header's column holding the layout's column `i`, if it has it.
    pub positions: Vec<Option<usize>>,
}

impl TableLayout {
    /// The table of a simulated run: the truth and the samples (`obs_dim` of them), then
    /// the estimate.
    pub fn simulated(names: Vec<String>, obs_dim: usize) -> Self {
        Self {
            names,
            record: Some(obs_dim),
            inputs: 0,
        }
    }

    /// The same with the `l` columns `u1..uL` of a known input after the samples (a
    /// simulated run's; model.md §12).
    pub fn with_inputs(self, l: usize) -> Self {
        Self {
            inputs: if self.record.is_some() { l } else { 0 },
            ..self
        }
    }

    /// The table of a simulation of `model`: its state's names, its samples and its
    /// input's columns (the one layout `simulate`, Python and the page write).
    pub fn simulation_of(model: &crate::model::ExtendedModel) -> Self {
        Self::simulated(model.state_names(), model.obs_dim()).with_inputs(model.inputs())
    }

    /// The table of a filtered record: the estimate only.
    pub fn filtered(names: Vec<String>) -> Self {
        Self {
            names,
            record: None,
            inputs: 0,
        }
    }

    /// The extended state's names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// How many of the names are states (`x1..xn`); the rest are parameters.
    pub fn states(&self) -> usize {
        self.names
            .iter()
            .take_while(|s| Column::State.matches(s))
            .count()
    }

    /// The number of columns.
    pub fn len(&self) -> usize {
        let n = self.names.len();
        1 + self.record.map_or(0, |m| n + m) + self.inputs + 2 * n + 1
    }

    /// Whether the table has no columns (never: `t` is always one).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The header, in order.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec![Column::Time.name().to_string()];
        if let Some(m) = self.record {
            h.extend(self.names.iter().cloned());
            h.extend((1..=m).map(|i| Column::Sample.numbered(i)));
            h.extend((1..=self.inputs).map(|i| Column::Input.numbered(i)));
        }
        h.extend(self.names.iter().map(|s| Column::Mean.of(s)));
        h.extend(self.names.iter().map(|s| Column::Variance.of(s)));
        h.push(Column::Loglik.name().to_string());
        h
    }

    /// The columns of the true state, for a simulated run.
    pub fn truth(&self) -> Option<Range<usize>> {
        self.record.map(|_| 1..1 + self.names.len())
    }

    /// The columns of the samples, for a simulated run.
    pub fn samples(&self) -> Option<Range<usize>> {
        let n = self.names.len();
        self.record.map(|m| 1 + n..1 + n + m)
    }

    /// The columns of the known input, for a simulated run with one.
    pub fn inputs(&self) -> Option<Range<usize>> {
        self.samples()
            .filter(|_| self.inputs > 0)
            .map(|s| s.end..s.end + self.inputs)
    }

    /// The columns of the estimate `m`.
    pub fn means(&self) -> Range<usize> {
        let start = self.samples().map_or(1, |s| s.end + self.inputs);
        start..start + self.names.len()
    }

    /// The columns of the variances (the diagonal of `P`).
    pub fn variances(&self) -> Range<usize> {
        let m = self.means();
        m.end..m.end + self.names.len()
    }

    /// The column of the cumulative log-likelihood.
    pub fn loglik(&self) -> usize {
        self.variances().end
    }

    /// Append `row` in this layout with estimator `j`'s values (NaN once it has failed).
    pub fn push(&self, row: &Row<'_>, j: usize, out: &mut Vec<f64>) {
        let n = self.names.len();
        out.push(row.t);
        if self.record.is_some() {
            out.extend_from_slice(row.truth.unwrap_or(&[]));
            out.extend_from_slice(row.y);
            match row.u {
                Some(u) if u.len() == self.inputs => out.extend_from_slice(u),
                _ => out.extend(std::iter::repeat_n(f64::NAN, self.inputs)),
            }
        }
        match row.estimate(j) {
            Some(f) => {
                out.extend_from_slice(f.m());
                out.extend((0..n).map(|i| f.p()[i * n + i]));
                out.push(f.loglik());
            }
            None => out.extend(std::iter::repeat_n(f64::NAN, 2 * n + 1)),
        }
    }

    /// The layout of a table this layout wrote, from its header: the names are those of
    /// the `m_` columns, a simulated run's when every name has a truth column too; the
    /// columns it lacks are `None` in [`ReadLayout::positions`]. An error without `m_`
    /// columns.
    pub fn from_header(header: &[String]) -> Result<ReadLayout> {
        let names: Vec<String> = header
            .iter()
            .filter_map(|h| h.strip_prefix(Column::Mean.name()).map(str::to_owned))
            .collect();
        if names.is_empty() {
            return Err(Error::Invalid {
                what: "table".into(),
                message:
                    "no m_ columns: expected a table written by `tdfilter simulate` or `filter`"
                        .into(),
            });
        }
        let simulated = names.iter().all(|s| header.contains(s));
        let layout = if simulated {
            let m = (1..)
                .take_while(|i| header.contains(&Column::Sample.numbered(*i)))
                .count();
            let l = (1..)
                .take_while(|i| header.contains(&Column::Input.numbered(*i)))
                .count();
            Self::simulated(names, m).with_inputs(l)
        } else {
            Self::filtered(names)
        };
        let positions = layout
            .header()
            .iter()
            .map(|c| header.iter().position(|h| h == c))
            .collect();
        Ok(ReadLayout { layout, positions })
    }
}
