//! CSV in and out: headers, shortest round-trip floats, and the observation reader.

use crate::rows::BATCH_ROWS;
use anyhow::{Context, Result, bail};
use std::io::BufRead;
use std::path::Path;
use std::sync::mpsc;
use tdfilter::io::csv::{RecordRows, record_columns};
use tdfilter::run::{RecordGrid, Source};

pub use tdfilter::io::csv::{LineCap, MAX_GRID_TIMES, Reader, Writer, format_number};

/// A CSV file of numbers with a header, read whole (small files: plots).
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Index of a column by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// A record to be read from its end and then from its start: a regular file by
/// its path; standard input (`-`), a FIFO, `/dev/stdin` or a process substitution `<(…)`
/// copied once into a temporary file (removed when this is dropped, and on a signal).
pub struct Input {
    path: std::path::PathBuf,
    name: String,
    /// The copy of a stream (removed when dropped), or `None` for a regular file.
    spool: Option<tempfile::TempPath>,
}

impl Input {
    /// Open `path` (`-`: standard input) for repeated reading.
    pub fn open(path: &Path) -> Result<Self> {
        let name = if path.as_os_str() == "-" {
            "standard input".to_string()
        } else {
            path.display().to_string()
        };
        let regular = path.as_os_str() != "-"
            && std::fs::metadata(path)
                .with_context(|| format!("{name}: cannot open"))?
                .is_file();
        if regular {
            return Ok(Self {
                path: path.to_path_buf(),
                name,
                spool: None,
            });
        }
        let spool = tempfile::Builder::new()
            .prefix(".tdfilter-record.")
            .tempfile()
            .context("cannot create a temporary file for a record that is not a regular file")?;
        let (mut file, temp) = spool.into_parts();
        crate::output::register(&temp);
        // through the line cap: an endless stream without newlines (`/dev/zero`) stops at
        // the first overlong line instead of filling the disk
        let capped = |r: Box<dyn BufRead>| LineCap::new(r);
        let copied = if path.as_os_str() == "-" {
            std::io::copy(&mut capped(Box::new(std::io::stdin().lock())), &mut file)
        } else {
            std::fs::File::open(path).and_then(|f| {
                std::io::copy(&mut capped(Box::new(std::io::BufReader::new(f))), &mut file)
            })
        };
        if let Err(e) = copied {
            crate::output::unregister(&temp);
            return Err(e).with_context(|| format!("{name}: cannot read"));
        }
        Ok(Self {
            path: temp.to_path_buf(),
            name,
            spool: Some(temp),
        })
    }

    /// A reader from the start, its header read.
    pub fn reader(&self) -> Result<Reader<std::io::BufReader<std::fs::File>>> {
        let file = std::fs::File::open(&self.path)
            .with_context(|| format!("{}: cannot open", self.name))?;
        Ok(Reader::from_reader(
            std::io::BufReader::new(file),
            &self.name,
        )?)
    }

    /// The time on the last line of the record (of `fields` fields, the time in column
    /// `t_col`), read from the file's end: `None` unless that line is plain — no quote
    /// anywhere after the header, the header's number of fields, a finite number — so
    /// that the caller checks the file line by line instead. Lines that are blank (only
    /// spaces and commas, as [`Reader`] skips them) are passed over.
    pub fn last_time(&self, fields: usize, t_col: usize) -> Option<f64> {
        use std::io::{Read, Seek, SeekFrom};
        let mut file = std::fs::File::open(&self.path).ok()?;
        let len = file.metadata().ok()?.len();
        for window in [1u64 << 12, 1 << 16] {
            let start = len.saturating_sub(window);
            file.seek(SeekFrom::Start(start)).ok()?;
            let mut tail = Vec::with_capacity((len - start) as usize);
            file.by_ref().take(window).read_to_end(&mut tail).ok()?;
            // the window's first line is the header (from the start) or part of a line
            let Some(first_end) = memchr::memchr(b'\n', &tail) else {
                continue;
            };
            let lines = &tail[first_end + 1..];
            if memchr::memchr(b'"', lines).is_some() {
                return None;
            }
            let last = lines.split(|&b| b == b'\n').rev().find(|line| {
                line.split(|&b| b == b',')
                    .any(|f| !f.trim_ascii().is_empty())
            });
            if let Some(line) = last {
                let cells: Vec<&[u8]> = line.split(|&b| b == b',').collect();
                if cells.len() != fields {
                    return None;
                }
                let cell = cells.get(t_col)?.trim_ascii();
                let t = tdfilter::io::csv::parse_number(std::str::from_utf8(cell).ok()?)?;
                return t.is_finite().then_some(t);
            }
            if start == 0 {
                return None;
            }
        }
        None
    }

    /// Its name in messages.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl Drop for Input {
    fn drop(&mut self) {
        if self.spool.is_some() {
            crate::output::unregister(&self.path);
        }
    }
}

/// Open `path` and read its header.
pub fn open_reader(path: &Path) -> Result<Reader<std::io::BufReader<std::fs::File>>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    Ok(Reader::from_reader(
        std::io::BufReader::new(file),
        &path.display().to_string(),
    )?)
}

/// Read the columns `select` picks from the header (the others are not parsed: text,
/// NaN diagnostics, …), every row; the table's header is the picked names.
pub fn read_table(path: &Path, select: impl FnOnce(&[String]) -> Vec<String>) -> Result<Table> {
    let mut r = open_reader(path)?;
    let names = select(&r.header);
    let cols = r.columns(&names)?;
    let mut rows = Vec::new();
    let mut buf = vec![0.0; cols.len()];
    while r.next_row(&cols, &mut buf)? {
        rows.push(buf.clone());
    }
    Ok(Table {
        header: names,
        rows,
    })
}

/// How much of a record was missing, for the summary line on stderr.
#[derive(Debug, Default)]
struct Missing {
    /// Grid times without a row.
    samples: usize,
    /// Missing cells in the rows present.
    cells: usize,
}

impl Missing {
    fn report(&self, name: &str, grid_times: usize, rows: usize) {
        if self.samples + self.cells > 0 {
            crate::note!(
                "tdfilter: {name}: {} of {grid_times} grid times have no row, {} cells of the {rows} rows are missing (treated as unobserved, docs/model.md §10)",
                self.samples,
                self.cells
            );
        }
    }
}

/// The observation file's rows as a [`Source`]: `y` from its columns (NaN where a cell
/// is missing), every grid time a sample (all NaN where the file has no row), `t` from
/// the grid.
///
/// The rows are read, parsed and checked on a thread of their own (`read_ahead`), a
/// batch of `BATCH_ROWS` rows (rows.rs) at a time, while the run steps through the ones
/// before (a quarter of a run's CPU samples are the reading thread's: docs/benchmarks.md,
/// the end-to-end section). A row's error reaches the run when the run reaches that row,
/// after the rows before it, as when the run read the file itself.
pub struct ObservationFile {
    /// Parsed batches from the reading thread (`None` once it is being stopped).
    from: Option<mpsc::Receiver<Parsed>>,
    /// Emptied batches back to the reading thread.
    spare: mpsc::Sender<Parsed>,
    reading: Option<std::thread::JoinHandle<()>>,
    /// The batch being read and the index of its current row.
    batch: Parsed,
    row: Option<usize>,
    /// The file (or the copy of a stream), kept for as long as it is read.
    input: Input,
    path: String,
    /// Cells per row: `t`, the known inputs, the samples.
    width: usize,
    grid: RecordGrid,
    /// The grid step of the current row.
    next: Option<usize>,
    missing: Missing,
    /// The rows of the file.
    rows: usize,
    /// The grid step of the file's last row, `K`: the source gives one more sample,
    /// `y_{K+1}`, all missing, so that the run's final row is the state at `t_{K+1}`
    /// after consuming `y_K` (every sample used, model.md §4).
    last: usize,
    /// `L`, the known input's columns `u1..uL` (read after `t`, before the samples; model.md
    /// §12): every row has them, and every grid time a row.
    inputs: usize,
}

/// Batches parsed ahead of the run at most (besides the one it reads).
const BATCHES_AHEAD: usize = 4;

/// A batch of checked rows: each one's grid step and its cells back to back, and the
/// error the reading stopped at after them (or `end`: the file ended after them).
#[derive(Debug, Default)]
struct Parsed {
    steps: Vec<usize>,
    cells: Vec<f64>,
    error: Option<anyhow::Error>,
    end: bool,
}

/// What the reading thread owns: the rows (the core's [`RecordRows`], on the file's grid)
/// and the file's last grid step (see [`ObservationFile`]).
struct RowReader {
    rows: RecordRows<std::io::BufReader<std::fs::File>>,
    last: usize,
}

impl RowReader {
    /// Read the next row into `cells` and check its time: its grid step, or `None` at the
    /// end of the file.
    fn next(&mut self, cells: &mut [f64]) -> Result<Option<usize>> {
        let Some(step) = self.rows.next(cells)? else {
            return Ok(None);
        };
        if step >= self.last {
            self.check_rest()?;
        }
        Ok(Some(step))
    }

    /// After a row at or past the last line's grid step `K`: the rows after it (none,
    /// unless the file is out of order, and then the first row out of order is the
    /// error).
    fn check_rest(&mut self) -> Result<()> {
        let (mut t, mut previous) = ([0.0], self.rows.last());
        let Some(grid) = self.rows.grid() else {
            return Ok(());
        };
        let time = self.rows.columns()[..1].to_vec();
        let reader = self.rows.reader();
        while reader.next_row(&time, &mut t)? {
            let (line, path) = (reader.line(), reader.path());
            previous = Some(grid.step_of(t[0], previous, path, format_args!("line {line}"))?);
        }
        if previous != Some(self.last) {
            bail!(
                "{}: the file changed while it was read (its last line was at grid step {})",
                reader.path(),
                self.last
            );
        }
        Ok(())
    }
}

/// The reading thread: batches of checked rows onto `to` until the file ends, a row is
/// refused (the batch then carries the error after the rows before it) or the run stops
/// (`to` closed); emptied batches come back on `spare`.
fn read_ahead(mut rows: RowReader, to: mpsc::SyncSender<Parsed>, spare: mpsc::Receiver<Parsed>) {
    let width = rows.rows.width();
    loop {
        let mut batch = spare.try_recv().unwrap_or_else(|_| Parsed {
            steps: Vec::with_capacity(BATCH_ROWS),
            cells: Vec::with_capacity(BATCH_ROWS * width),
            ..Parsed::default()
        });
        while batch.steps.len() < BATCH_ROWS && batch.error.is_none() && !batch.end {
            let start = batch.cells.len();
            batch.cells.resize(start + width, 0.0);
            match rows.next(&mut batch.cells[start..]) {
                Ok(Some(step)) => batch.steps.push(step),
                Ok(None) => batch.end = true,
                Err(e) => batch.error = Some(e),
            }
            if batch.steps.len() * width < batch.cells.len() {
                batch.cells.truncate(start);
            }
        }
        let last = batch.error.is_some() || batch.end;
        if to.send(batch).is_err() || last {
            return;
        }
    }
}

impl ObservationFile {
    /// Open `obs` on the grid `t0 + k dt` (`t0` its first row's time, `dt` the scenario's):
    /// the source and the number of steps `K + 1` that consume every sample (its last
    /// time is `t0 + K dt`; the run ends at `t_{K+1}`).
    ///
    /// `K` comes from the file's last line, read from its end ([`Input::last_time`]);
    /// every row's time is then checked as the run reads it (as every cell is), and a
    /// row after the one at `K` is an error. Where the last line cannot give `K` (quoted
    /// fields, a time off the grid or out of order, no plain last line), a first pass
    /// checks the time column line by line, and its error names the line.
    pub fn open(obs: &std::path::Path, v: &tdfilter::case::Validated) -> Result<(Self, usize)> {
        let (m, inputs) = (v.model.obs_dim(), v.model.inputs());
        let names = record_columns(m, inputs);
        let dt = v.run.dt;
        let input = Input::open(obs)?;
        let mut r = input.reader()?;
        let cols = r.columns(&names)?;
        let mut first = [0.0];
        if !r.next_row(&cols[..1], &mut first)? {
            bail!("{}: no observation rows", input.name())
        }
        let grid = RecordGrid {
            grid: tdfilter::Grid::new(first[0], dt)?,
        };
        let from_end = input
            .last_time(r.header.len(), cols[0])
            .and_then(|t| grid.step_of(t, Some(0), "", format_args!("")).ok());
        // (a span too long for a run is counted in rows for its message)
        let (last_k, rows) = match from_end {
            Some(k) if k < MAX_GRID_TIMES => (k, None),
            _ => {
                let (k, rows) = first_pass(r, &cols[..1], grid)?;
                (k, Some(rows))
            }
        };
        let name = input.name();
        grid.grid
            .check_resolution(grid.grid.time(last_k))
            .with_context(|| format!("{name}: its times cannot be told apart at run.dt"))?;
        if let Some(rows) = rows.filter(|_| last_k >= MAX_GRID_TIMES) {
            bail!(
                "{name}: its {rows} rows span {} grid times of dt = {dt} (to t = {}), more than {MAX_GRID_TIMES}: a gap or a stray time? (split the record, or take a larger dt)",
                last_k as u128 + 1,
                tdfilter::error::Time(grid.grid.time(last_k))
            );
        }
        let rows = RecordRows::new(input.reader()?, m, inputs, dt)?.on_grid(grid);
        let path = rows.reader_path().to_owned();
        let width = rows.width();
        let rows = RowReader { rows, last: last_k };
        let (to, from) = mpsc::sync_channel(BATCHES_AHEAD);
        let (spare, spares) = mpsc::channel();
        let reading = std::thread::Builder::new()
            .name("csv-read".into())
            .spawn(move || read_ahead(rows, to, spares))
            .context("cannot start the reading thread")?;
        Ok((
            Self {
                from: Some(from),
                spare,
                reading: Some(reading),
                batch: Parsed::default(),
                row: None,
                input,
                path,
                width,
                grid,
                next: None,
                missing: Missing::default(),
                rows: 0,
                last: last_k,
                inputs,
            },
            last_k + 1,
        ))
    }

    /// The grid's `t0` and `dt`.
    pub fn grid(&self) -> (f64, f64) {
        (self.grid.grid.t0(), self.grid.grid.dt())
    }

    /// Print the one-line count of missing samples and cells (if any) to stderr.
    pub fn report_missing(&self) {
        self.missing
            .report(self.input.name(), self.last + 1, self.rows);
    }

    /// The current row's cells (`t`, the inputs, the samples).
    fn cells(&self) -> &[f64] {
        let i = self.row.unwrap_or(0) * self.width;
        self.batch.cells.get(i..i + self.width).unwrap_or(&[])
    }

    /// Move to the next row of the file (`k` the grid step the run needs): its grid step;
    /// the error the reading stopped at when it is that row's turn.
    fn advance(&mut self, k: usize) -> Result<usize> {
        loop {
            let i = self.row.map_or(0, |i| i + 1);
            if i < self.batch.steps.len() {
                self.row = Some(i);
                return Ok(self.batch.steps[i]);
            }
            if let Some(e) = self.batch.error.take() {
                return Err(e);
            }
            if self.batch.end {
                bail!(
                    "{}: the file ended before grid step {k} while it was read",
                    self.path
                );
            }
            let next = self
                .from
                .as_ref()
                .and_then(|from| from.recv().ok())
                .ok_or_else(|| anyhow::anyhow!("{}: the reading thread stopped", self.path))?;
            let mut done = std::mem::replace(&mut self.batch, next);
            done.steps.clear();
            done.cells.clear();
            let _ = self.spare.send(done); // (gone once the thread has ended)
            self.row = None;
        }
    }

    /// The whole record: every sample of the file's grid, `y_0 .. y_K` (NaN where
    /// missing), with the known input of every row when the model has one.
    pub fn read_record(&mut self) -> Result<tdfilter::run::Record> {
        let (m, l) = (self.width - 1 - self.inputs, self.inputs);
        let mut y = vec![0.0; (self.last + 1) * m];
        let mut u = Vec::with_capacity((self.last + 1) * l);
        for k in 0..=self.last {
            self.sample(k, &mut [], &mut y[k * m..(k + 1) * m])?;
            u.extend_from_slice(self.input(k).unwrap_or(&[]));
        }
        let (t0, dt) = self.grid();
        let record = tdfilter::run::Record::new(t0, dt, m, y)?;
        Ok(if l > 0 {
            record.with_input(l, u)?
        } else {
            record
        })
    }
}

impl Drop for ObservationFile {
    /// Stop the reading thread (closing its channel ends it at its next batch) and wait
    /// for it, before the file (or a stream's copy) goes.
    fn drop(&mut self) {
        self.from = None;
        if let Some(t) = self.reading.take() {
            let _ = t.join();
        }
    }
}

/// The grid step of the last row of `r` (whose first row, at step 0, is read) and the
/// number of rows, each row's time checked against `grid` and the previous row's in turn.
fn first_pass(
    mut r: Reader<std::io::BufReader<std::fs::File>>,
    t_col: &[usize],
    grid: RecordGrid,
) -> Result<(usize, usize)> {
    let mut buf = [0.0];
    let (mut last_k, mut rows) = (0, 1);
    while r.next_row(t_col, &mut buf)? {
        last_k = grid.step_of(
            buf[0],
            Some(last_k),
            r.path(),
            format_args!("line {}", r.line()),
        )?;
        rows += 1;
    }
    Ok((last_k, rows))
}

impl Source for ObservationFile {
    type Error = anyhow::Error;
    fn dims(&self) -> (usize, usize) {
        (0, self.width - 1 - self.inputs)
    }
    fn input(&self, _: usize) -> Option<&[f64]> {
        // the row just read (held past the last one, where no step is taken)
        (self.inputs > 0)
            .then(|| self.cells().get(1..1 + self.inputs))
            .flatten()
    }
    fn has_truth(&self) -> bool {
        false
    }
    fn sample(&mut self, k: usize, _: &mut [f64], y: &mut [f64]) -> Result<f64> {
        if k > self.last {
            // past the last row: the state after every sample, with nothing observed
            y.fill(f64::NAN);
            return Ok(self.grid.grid.time(k));
        }
        if self.next.is_none_or(|n| n < k) {
            let step = self.advance(k)?;
            self.next = Some(step);
            self.rows += 1;
            let samples = &self.cells()[1 + self.inputs..];
            self.missing.cells += samples.iter().filter(|v| v.is_nan()).count();
        }
        if self.next == Some(k) {
            y.copy_from_slice(&self.cells()[1 + self.inputs..]);
        } else {
            y.fill(f64::NAN);
            self.missing.samples += 1;
        }
        Ok(self.grid.grid.time(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        // The text is std's `{:?}` but at exact decimal ties; the value is always the same.
        #[test]
        fn numbers_are_shortest_round_trip_in_std_layout(bits in any::<u64>(), scale in -30i32..30) {
            let (mut number, mut fallback) = (zmij::Buffer::new(), String::new());
            for v in [f64::from_bits(bits), (f64::from_bits(bits >> 12 | 0x3ff0_0000_0000_0000) - 1.0) * 10f64.powi(scale)] {
                let text = format_number(&mut number, &mut fallback, v).to_owned();
                let std = format!("{v:?}");
                if v.is_nan() {
                    prop_assert_eq!(text, "NaN");
                    continue;
                }
                prop_assert_eq!(text.parse::<f64>().unwrap().to_bits(), v.to_bits());
                prop_assert_eq!(text.len(), std.len(), "{} vs {}", text, std);
                prop_assert_eq!(text.contains('e'), std.contains('e'));
            }
        }

        // Any record of finite numbers the tools write is read back bit for bit.
        #[test]
        fn a_written_record_reads_back_bit_for_bit(
            rows in prop::collection::vec(prop::collection::vec(any::<f64>().prop_filter("finite", |v| v.is_finite()), 3), 0..40),
            crlf in any::<bool>(),
        ) {
            let names: Vec<String> = ["t", "y1", "y2"].iter().map(|s| s.to_string()).collect();
            let mut text = Vec::new();
            {
                let mut w = Writer::new(&mut text);
                w.header(&names).unwrap();
                for r in &rows {
                    w.row(r).unwrap();
                }
                w.flush().unwrap();
            }
            if crlf {
                text = String::from_utf8(text).unwrap().replace('\n', "\r\n").into_bytes();
            }
            let mut reader = Reader::from_reader(std::io::BufReader::new(&text[..]), "r.csv").unwrap();
            let cols = reader.columns(&names).unwrap();
            let mut buf = vec![0.0; 3];
            let mut back = Vec::new();
            while reader.next_row(&cols, &mut buf).unwrap() {
                back.push(buf.clone());
            }
            prop_assert_eq!(back.len(), rows.len());
            for (a, b) in rows.iter().zip(&back) {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(a), bits(b));
            }
        }
    }
}
