//! The CSV sink of `simulate` and `filter`: one row per grid time, the columns the README
//! lists, streamed to the output (and, for `simulate --plot`, to the figure's collector).

use crate::csv::Writer;
use crate::figure::Collector;
use anyhow::{Context, Result, anyhow, bail};
use std::io::Write;
use tdfilter::Estimator;
use tdfilter::estimators::diagnostics::{covariance_diagnostics, is_positive_semidefinite};
use tdfilter::run::{Outcome, Row, Sink, TableLayout};

/// The diagnostics columns of `simulate --diagnostics`.
pub const DIAGNOSTICS: [&str; 2] = ["ptd_bound_ratio", "min_eig_p"];

/// Writes the rows of the library's [`TableLayout`] (`t, [z..], [y..], m.., var..,
/// loglik`) for the run's first estimator, then the diagnostics columns when asked.
pub struct EstimateRows<'a> {
    out: Writer<&'a mut dyn Write>,
    target: String,
    layout: TableLayout,
    diagnostics: bool,
    collector: Option<&'a mut Collector>,
    buf: Vec<f64>,
    strict: bool,
    scratch: Vec<f64>,
    indefinite: Option<Indefinite>,
    last: Option<(usize, f64)>,
    progress: Progress,
    /// Whether writing a row failed (a full disk, say): then the output is not kept.
    write_failed: bool,
}

/// A progress bar on stderr for runs of more than a second (and only when stderr is a
/// terminal: indicatif draws nothing otherwise).
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    start: std::time::Instant,
}

impl Progress {
    fn new(total: u64) -> Self {
        Self {
            bar: None,
            total,
            start: std::time::Instant::now(),
        }
    }

    #[inline]
    fn row(&mut self, k: usize) {
        if !k.is_multiple_of(4096) {
            return;
        }
        if self.bar.is_none() && self.start.elapsed().as_secs_f64() > 1.0 {
            let bar = indicatif::ProgressBar::new(self.total);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} rows ({eta} left)",
            ) {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position(k as u64);
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Where `P` stopped being positive semi-definite (while every variance stayed `>= 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Indefinite {
    /// The first row at which it was.
    pub first: (usize, f64),
    /// The most negative eigenvalue seen, and its time.
    pub most_negative: (f64, f64),
}

impl std::fmt::Display for Indefinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "P was not positive semi-definite from step {} (t = {}) on; its most negative eigenvalue was {} (t = {})",
            self.first.0,
            self.first.1,
            tdfilter::error::Num(self.most_negative.0),
            self.most_negative.1
        )
    }
}

impl<'a> EstimateRows<'a> {
    /// Rows in `layout` onto `out` (named `target` in errors), after its header and, with
    /// `diagnostics`, the [`DIAGNOSTICS`] columns.
    pub fn new(
        out: &'a mut dyn Write,
        target: String,
        layout: TableLayout,
        diagnostics: bool,
    ) -> Result<Self> {
        let mut out = Writer::new(out);
        let mut header = layout.header();
        if diagnostics {
            header.extend(DIAGNOSTICS.map(String::from));
        }
        out.header(&header)
            .with_context(|| format!("{target}: cannot write"))?;
        Ok(Self {
            out,
            target,
            layout,
            diagnostics,
            collector: None,
            buf: Vec::new(),
            strict: false,
            scratch: Vec::new(),
            indefinite: None,
            last: None,
            progress: Progress::new(0),
            write_failed: false,
        })
    }

    /// Show a progress bar for a run of `rows` rows if it takes more than a second.
    pub fn progress(mut self, rows: usize) -> Self {
        self.progress = Progress::new(rows as u64);
        self
    }

    /// Stop at the first row whose `P` is not positive semi-definite (`--strict`).
    pub fn strict(mut self, on: bool) -> Self {
        self.strict = on;
        self
    }

    /// Whether a row could not be written (the run's error is then the output's).
    pub fn write_failed(&self) -> bool {
        self.write_failed
    }

    /// After the run: the log-likelihood summary and (unless `--strict` stopped the run)
    /// the indefinite-`P` warning on stderr. `Err`: the output is not to be kept (a row or
    /// the end could not be written: a full disk, say); `Ok(Some(_))`: the run stopped
    /// (the estimator diverged, `--strict`), and the rows before are the output, kept with
    /// that error.
    pub fn conclude(
        mut self,
        result: Result<Outcome>,
        estimator: Estimator,
    ) -> Result<Option<anyhow::Error>> {
        if let Err(e) = self.out.flush() {
            return Err(anyhow::Error::new(e).context(format!("{}: cannot write", self.target)));
        }
        if let Some((k, loglik)) = self.last {
            crate::note!(
                "{estimator}: log-likelihood {loglik} of {k} samples (against no signal, model.md §9)"
            );
        }
        if let Some(indefinite) = self.indefinite.filter(|_| !self.strict) {
            crate::note!(
                "warning: the {estimator} estimator's {indefinite} (--strict stops there)"
            );
        }
        let target = &self.target;
        match result {
            Err(e) if self.write_failed => Err(e),
            Err(e) => Ok(Some(e.context(format!(
                "the run stopped; the rows before were written to {target}"
            )))),
            Ok(outcome) => Ok(outcome.failures.into_iter().flatten().next().map(|f| {
                anyhow!(f.error).context(format!(
                    "the {estimator} estimator diverged; rows up to t = {} were written to {target}",
                    tdfilter::error::Time(f.t)
                ))
            })),
        }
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
        let n = self.layout.names().len();
        let b = &mut self.buf;
        b.clear();
        self.layout.push(row, 0, b);
        match row.estimate(0) {
            Some(f) => {
                if !is_positive_semidefinite(n, f.p(), &mut self.scratch) {
                    let min = covariance_diagnostics(n, f.p(), None, None).min_eig_p;
                    let seen = self.indefinite.get_or_insert(Indefinite {
                        first: (row.k, row.t),
                        most_negative: (min, row.t),
                    });
                    if min < seen.most_negative.0 {
                        seen.most_negative = (min, row.t);
                    }
                    if self.strict {
                        bail!(
                            "--strict: P is not positive semi-definite at step {} (t = {}): smallest eigenvalue {}",
                            row.k,
                            row.t,
                            tdfilter::error::Num(min)
                        );
                    }
                }
                self.last = Some((row.k, f.loglik()));
                if self.diagnostics {
                    let d = covariance_diagnostics(n, f.p(), f.ptd(), f.p_delayed());
                    b.extend([d.ptd_bound_ratio, d.min_eig_p]);
                }
            }
            None => b.extend(std::iter::repeat_n(f64::NAN, 2 * self.diagnostics as usize)),
        }
        if let Err(e) = self.out.row(b) {
            self.write_failed = true;
            return Err(anyhow::Error::new(e).context(format!("{}: cannot write", self.target)));
        }
        self.progress.row(row.k);
        if let Some(c) = self.collector.as_deref_mut() {
            c.row(row)?;
        }
        Ok(())
    }
}
