//! The CSV sink of `simulate` and `filter`: one row per grid time, the columns the README
//! lists, streamed to the output (and, for `simulate --plot`, to the figure's collector).

use crate::csv::write_row;
use crate::plot::Collector;
use anyhow::{Context, Result};
use std::io::Write;
use tdfilter::diagnostics::covariance_diagnostics;
use tdfilter::run::{Row, Sink};

/// The estimate columns shared by `simulate` and `filter`: `m_<name>..`, `var_<name>..`.
pub fn estimate_header(names: &[String]) -> Vec<String> {
    let m = names.iter().map(|s| format!("m_{s}"));
    let var = names.iter().map(|s| format!("var_{s}"));
    m.chain(var).collect()
}

/// The diagnostics columns of `simulate --diagnostics`.
pub const DIAGNOSTICS: [&str; 2] = ["ptd_bound_ratio", "min_eig_p"];

/// Writes `t, [z..], [y..], m.., var.., [diagnostics]` for the run's first estimator.
pub struct EstimateRows<'a> {
    out: &'a mut dyn Write,
    target: String,
    /// Whether the rows carry the truth and the samples (`simulate`) or not (`filter`).
    with_record: bool,
    diagnostics: bool,
    collector: Option<&'a mut Collector>,
    n: usize,
    buf: Vec<f64>,
}

impl<'a> EstimateRows<'a> {
    /// A sink writing to `out` (named `target` in errors) for a state of dimension `n`.
    pub fn new(out: &'a mut dyn Write, target: String, n: usize, with_record: bool) -> Self {
        Self {
            out,
            target,
            with_record,
            diagnostics: false,
            collector: None,
            n,
            buf: Vec::new(),
        }
    }

    /// Append the covariance diagnostics columns.
    pub fn diagnostics(mut self, on: bool) -> Self {
        self.diagnostics = on;
        self
    }

    /// Also offer every row to a figure's collector.
    pub fn collect(mut self, collector: Option<&'a mut Collector>) -> Self {
        self.collector = collector;
        self
    }
}

impl Sink for EstimateRows<'_> {
    type Error = anyhow::Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        let n = self.n;
        let b = &mut self.buf;
        b.clear();
        b.push(row.t);
        if self.with_record {
            b.extend_from_slice(row.truth.unwrap_or(&[]));
            b.extend_from_slice(row.y);
        }
        let m_at = b.len();
        match row.estimate(0) {
            Some(f) => {
                b.extend_from_slice(f.m());
                b.extend((0..n).map(|i| f.p()[i * n + i]));
                if self.diagnostics {
                    let d = covariance_diagnostics(n, f.p(), f.ptd(), f.p_delayed());
                    b.extend([d.ptd_bound_ratio, d.min_eig_p]);
                }
            }
            None => b.extend(std::iter::repeat_n(
                f64::NAN,
                2 * n + 2 * self.diagnostics as usize,
            )),
        }
        write_row(self.out, b).with_context(|| format!("{}: cannot write", self.target))?;
        if let (Some(c), Some(z)) = (self.collector.as_deref_mut(), row.truth) {
            c.add(
                row.k,
                row.t,
                z,
                &b[m_at..m_at + n],
                &b[m_at + n..m_at + 2 * n],
            );
        }
        Ok(())
    }
}
