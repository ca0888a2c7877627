//! The CSV sink of `simulate` and `filter`: one row per grid time, the columns the README
//! lists, streamed to the output (and, for `simulate --plot`, to the figure's collector).
//!
//! The rows are formatted and written on a second thread (a formatter, which owns the
//! [`Output`] while the run lasts): the run fills batches of numbers, the formatter turns
//! each into CSV text with the library's [`Writer`], writes it, checks each row's `P` for
//! the indefinite-`P` warning and hands the emptied batch back. With `--strict` the check
//! stays in the run, which it stops.

use crate::csv::Writer;
use crate::figure::Collector;
use crate::output::Output;
use anyhow::{Context, Result, anyhow, bail};
use std::io::Write;
use std::sync::mpsc;
use tdfilter::Estimator;
use tdfilter::estimators::diagnostics::{covariance_diagnostics, is_positive_semidefinite};
use tdfilter::run::{Column, Outcome, Row, Sink, TableLayout};

/// The diagnostics columns of `simulate --diagnostics` (the library's [`Column`]s).
pub const DIAGNOSTICS: [&str; 2] = [Column::DIAGNOSTICS[0].name(), Column::DIAGNOSTICS[1].name()];

/// Writes the rows of the library's [`TableLayout`] (`t, [z..], [y..], m.., var..,
/// loglik`) for the run's first estimator, then the diagnostics columns when asked.
pub struct EstimateRows<'a> {
    target: String,
    layout: TableLayout,
    diagnostics: bool,
    collector: Option<&'a mut Collector>,
    /// The batch being filled, and the formatter thread.
    batch: Batch,
    formatter: Formatter,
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

impl Indefinite {
    /// What `earlier` and then `later` rows found: the first row of either, the most
    /// negative eigenvalue of both.
    fn merge(earlier: Option<Self>, later: Option<Self>) -> Option<Self> {
        match (earlier, later) {
            (Some(mut a), Some(b)) => {
                if b.most_negative.0 < a.most_negative.0 {
                    a.most_negative = b.most_negative;
                }
                Some(a)
            }
            (a, b) => a.or(b),
        }
    }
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
    /// Rows in `layout` onto `out` (its target named `target` in errors), after its header
    /// and, with `diagnostics`, the [`DIAGNOSTICS`] columns. [`EstimateRows::conclude`]
    /// gives `out` back.
    pub fn new(
        mut out: Output,
        target: String,
        layout: TableLayout,
        diagnostics: bool,
    ) -> Result<Self> {
        let mut header = layout.header();
        if diagnostics {
            header.extend(DIAGNOSTICS.map(String::from));
        }
        let mut text = Writer::new(out.writer());
        text.header(&header)
            .and_then(|()| text.flush())
            .with_context(|| format!("{target}: cannot write"))?;
        drop(text);
        let n = layout.names().len();
        Ok(Self {
            target,
            layout,
            diagnostics,
            collector: None,
            batch: Batch::new(n),
            formatter: Formatter::start(n, out)?,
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

    /// After the run: the output back (every row written onto it), the log-likelihood
    /// summary and (unless `--strict` stopped the run) the indefinite-`P` warning on
    /// stderr. `Err`: the output is not to be kept (a row or the end could not be written:
    /// a full disk, say; it is dropped here); `Ok((_, Some(_)))`: the run stopped (the
    /// estimator diverged, `--strict`), and the rows before are the output, kept with that
    /// error.
    pub fn conclude(
        mut self,
        result: Result<Outcome>,
        estimator: Estimator,
    ) -> Result<(Output, Option<anyhow::Error>)> {
        let out = self.write_all_rows()?;
        if let Some((k, loglik)) = self.last {
            crate::note!(
                "{estimator}: log-likelihood {} of {k} samples (against no signal, model.md §9)",
                tdfilter::error::Num(loglik)
            );
        }
        if let Some(indefinite) = self.indefinite.filter(|_| !self.strict) {
            crate::note!(
                "warning: the {estimator} estimator's {indefinite} (--strict stops there)"
            );
        }
        let target = &self.target;
        let failure = match result {
            Err(e) if self.write_failed => return Err(e),
            Err(e) => Some(e.context(format!(
                "the run stopped; the rows before were written to {target}"
            ))),
            Ok(outcome) => outcome.failures.into_iter().flatten().next().map(|f| {
                anyhow!(f.error).context(format!(
                    "the {estimator} estimator diverged; rows up to t = {} were written to {target}",
                    tdfilter::error::Time(f.t)
                ))
            }),
        };
        Ok((out, failure))
    }

    /// Write every row given so far and give the output back: a record refused on
    /// standard output, whose rows before the refusal cannot be taken back, has them all
    /// written, as its message says (not only the batches that happened to be formatted).
    pub fn written(mut self) -> Result<Output> {
        self.write_all_rows()
    }

    /// Also offer every row to a figure's collector.
    pub fn collect(mut self, collector: Option<&'a mut Collector>) -> Self {
        self.collector = collector;
        self
    }
}

impl EstimateRows<'_> {
    /// Write the batch being filled and every batch still out, and stop the formatter:
    /// the output back (what the batches' `P` checks found merged in).
    fn write_all_rows(&mut self) -> Result<Output> {
        let batch = std::mem::replace(&mut self.batch, Batch::new(0));
        let (out, found) = self
            .formatter
            .finish(batch)
            .map_err(|e| e.context(format!("{}: cannot write", self.target)))?;
        self.found(found);
        Ok(out)
    }

    /// Merge what the formatter found in a batch (batches come back in order).
    fn found(&mut self, found: Option<Indefinite>) {
        self.indefinite = Indefinite::merge(self.indefinite, found);
    }
}

impl Sink for EstimateRows<'_> {
    type Error = anyhow::Error;
    fn row(&mut self, row: &Row<'_>) -> Result<()> {
        let n = self.layout.names().len();
        let b = &mut self.batch;
        let start = b.values.len();
        self.layout.push(row, 0, &mut b.values);
        match row.estimate(0) {
            Some(f) => {
                if self.strict {
                    if let Some(found) = indefinite(n, f.p(), (row.k, row.t), &mut self.scratch) {
                        bail!(
                            "--strict: P is not positive semi-definite at step {} (t = {}): smallest eigenvalue {}",
                            row.k,
                            row.t,
                            tdfilter::error::Num(found.most_negative.0)
                        );
                    }
                } else {
                    b.p.extend_from_slice(&f.p()[..n * n]);
                    b.checked.push((row.k, row.t));
                }
                self.last = Some((row.k, f.loglik()));
                if self.diagnostics {
                    let d = covariance_diagnostics(n, f.p(), f.ptd(), f.p_delayed());
                    b.values.extend([d.ptd_bound_ratio, d.min_eig_p]);
                }
            }
            None => b
                .values
                .extend(std::iter::repeat_n(f64::NAN, 2 * self.diagnostics as usize)),
        }
        b.widths.push(b.values.len() - start);
        if b.widths.len() == BATCH_ROWS {
            match self.formatter.send(b) {
                Ok(found) => self.found(found),
                Err(e) => {
                    self.write_failed = true;
                    return Err(e.context(format!("{}: cannot write", self.target)));
                }
            }
        }
        self.progress.row(row.k);
        if let Some(c) = self.collector.as_deref_mut() {
            c.row(row)?;
        }
        Ok(())
    }
}

/// Rows a batch holds before it goes to another thread: to the formatter here, from the
/// reading thread in [`crate::csv::ObservationFile`]. Each hand-over can put a thread to
/// sleep and wake another: at 8,192 rows a batch a 10⁶-row run switches threads about
/// 300 times and takes 8 % less wall time than at 1,024 (about 2,500 switches); its peak
/// memory is a few batches of rows and their `P`s (20 MB for N = 5; docs/benchmarks.md,
/// the end-to-end section).
pub(crate) const BATCH_ROWS: usize = 8192;

/// Batches in flight at most (being formatted or waiting to be written).
const IN_FLIGHT: usize = 4;

/// Rows for the formatter: their numbers back to back and each row's width, and the `P`s
/// to check with each one's step and time.
#[derive(Debug, Default)]
struct Batch {
    values: Vec<f64>,
    widths: Vec<usize>,
    p: Vec<f64>,
    checked: Vec<(usize, f64)>,
    /// The state dimension `N` (`P` is `N x N`).
    n: usize,
}

impl Batch {
    fn new(n: usize) -> Self {
        Self {
            n,
            ..Self::default()
        }
    }

    fn clear(&mut self) {
        self.values.clear();
        self.widths.clear();
        self.p.clear();
        self.checked.clear();
    }
}

/// A batch written (emptied, to be filled again) and where its `P` was first not
/// positive semi-definite.
type Written = (Batch, Option<Indefinite>);

/// The formatting thread: batches in, written onto the output in order, emptied batches
/// out; the output back when it stops.
struct Formatter {
    to: Option<mpsc::Sender<Batch>>,
    from: mpsc::Receiver<std::io::Result<Written>>,
    thread: Option<std::thread::JoinHandle<(Output, std::io::Result<()>)>>,
    /// Emptied batches to fill again, and how many are out.
    spare: Vec<Batch>,
    in_flight: usize,
}

impl Formatter {
    fn start(n: usize, mut out: Output) -> Result<Self> {
        let (to, batches) = mpsc::channel::<Batch>();
        let (done, from) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("csv-format".into())
            .spawn(move || {
                let mut scratch = Vec::new();
                let mut w = Writer::new(out.writer());
                let mut written: std::io::Result<()> = Ok(());
                for mut batch in batches {
                    // after a failed write nothing more is written (the run stops)
                    let result = match &written {
                        Ok(()) => write_batch(&mut w, &batch),
                        Err(e) => Err(std::io::Error::new(e.kind(), e.to_string())),
                    };
                    if let Err(e) = &result {
                        written = Err(std::io::Error::new(e.kind(), e.to_string()));
                    }
                    let found = check_batch(&batch, &mut scratch);
                    batch.clear();
                    if done.send(result.map(|()| (batch, found))).is_err() {
                        break;
                    }
                }
                let flushed = written.and_then(|()| w.flush());
                drop(w);
                (out, flushed)
            })
            .context("cannot start the formatting thread")?;
        Ok(Self {
            to: Some(to),
            from,
            thread: Some(thread),
            spare: (0..IN_FLIGHT).map(|_| Batch::new(n)).collect(),
            in_flight: 0,
        })
    }

    /// Hand `batch` over (replacing it with an empty one), waiting when [`IN_FLIGHT`]
    /// batches are out: what the written batches' `P` checks found.
    fn send(&mut self, batch: &mut Batch) -> Result<Option<Indefinite>> {
        let mut found = None;
        while self.spare.is_empty() || self.in_flight >= IN_FLIGHT {
            found = Indefinite::merge(found, self.receive(true)?.1);
        }
        while let (true, f) = self.receive(false)? {
            found = Indefinite::merge(found, f);
        }
        let next = self.spare.pop().unwrap_or_else(|| Batch::new(batch.n));
        let full = std::mem::replace(batch, next);
        self.to
            .as_ref()
            .and_then(|to| to.send(full).ok())
            .ok_or_else(|| anyhow!("the formatting thread stopped"))?;
        self.in_flight += 1;
        Ok(found)
    }

    /// Take one written batch back (waiting for it if `wait`): whether one came, and its
    /// `P` finding.
    fn receive(&mut self, wait: bool) -> Result<(bool, Option<Indefinite>)> {
        if self.in_flight == 0 {
            return Ok((false, None));
        }
        let next = if wait {
            self.from.recv().ok()
        } else {
            match self.from.try_recv() {
                Ok(v) => Some(v),
                Err(mpsc::TryRecvError::Empty) => return Ok((false, None)),
                Err(mpsc::TryRecvError::Disconnected) => None,
            }
        };
        let (batch, found) = next.ok_or_else(|| anyhow!("the formatting thread stopped"))??;
        self.in_flight -= 1;
        self.spare.push(batch);
        Ok((true, found))
    }

    /// Write the last `batch` and every batch still out, and stop the thread: the output
    /// back, and the first `P` finding among them.
    fn finish(&mut self, batch: Batch) -> Result<(Output, Option<Indefinite>)> {
        let mut found = None;
        if !batch.widths.is_empty() {
            let mut b = batch;
            found = self.send(&mut b)?;
        }
        while self.in_flight > 0 {
            found = Indefinite::merge(found, self.receive(true)?.1);
        }
        let (out, flushed) = self
            .stop()
            .ok_or_else(|| anyhow!("the formatting thread stopped"))?;
        flushed?;
        Ok((out, found))
    }

    /// Stop the thread (it writes what it was given first): the output and whether its
    /// last text was written, unless the thread panicked.
    fn stop(&mut self) -> Option<(Output, std::io::Result<()>)> {
        self.to = None;
        self.thread.take().and_then(|t| t.join().ok())
    }
}

impl Drop for Formatter {
    fn drop(&mut self) {
        // the output goes with it (a regular file's temporary copy is removed)
        self.stop();
    }
}

/// A batch's rows onto `w`, the library's [`Writer`].
fn write_batch(w: &mut Writer<&mut dyn Write>, batch: &Batch) -> std::io::Result<()> {
    let mut at = 0;
    for &width in &batch.widths {
        w.row(&batch.values[at..at + width])?;
        at += width;
    }
    Ok(())
}

/// Where in `batch` `P` was first not positive semi-definite, and its most negative
/// eigenvalue there and after.
fn check_batch(batch: &Batch, scratch: &mut Vec<f64>) -> Option<Indefinite> {
    let n = batch.n;
    let mut seen: Option<Indefinite> = None;
    for (p, &at) in batch.p.chunks_exact(n * n).zip(&batch.checked) {
        seen = Indefinite::merge(seen, indefinite(n, p, at, scratch));
    }
    seen
}

/// `Some` when the `n x n` `p` of the row at step and time `at` is not positive
/// semi-definite, with its smallest eigenvalue.
fn indefinite(n: usize, p: &[f64], at: (usize, f64), scratch: &mut Vec<f64>) -> Option<Indefinite> {
    if is_positive_semidefinite(n, p, scratch) {
        return None;
    }
    let min = covariance_diagnostics(n, p, None, None).min_eig_p;
    Some(Indefinite {
        first: at,
        most_negative: (min, at.1),
    })
}
