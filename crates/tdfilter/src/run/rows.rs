//! The table layout of a run with one estimator, owned here for the command line's CSV,
//! Python's `Run`, the page's "Download CSV" and the reading of such a file back
//! (`tdfilter plot`): adding a column is this file.

use super::Row;
pub use crate::columns::Column;
use crate::error::{Error, Result};
use std::ops::Range;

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
