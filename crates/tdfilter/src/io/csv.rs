//! CSV out: the one writer of the command-line tool and the browser demo's "Download CSV"
//! (so that the page's file is the CLI's, byte for byte).
//!
//! ```
//! let mut text = Vec::new();
//! let mut w = tdfilter::io::csv::Writer::new(&mut text);
//! w.header(&["t", "y1"]).unwrap();
//! w.row(&[0.5, 1e-7]).unwrap();
//! w.flush().unwrap();
//! drop(w);
//! assert_eq!(String::from_utf8(text).unwrap(), "t,y1\n0.5,1e-7\n");
//! ```

use crate::error::{Error, Result};
use crate::model::Grid;
use crate::run::{Record, RecordGrid, Row, Sink, TableLayout};
use std::io::{BufRead, Read, Write};

/// A CSV writer: the `csv` crate's bytes (its quoting of text fields, tested against it),
/// numbers in shortest round-trip form written straight into the buffer (a number never
/// needs quotes, so it skips the quoting scan: docs/benchmarks.md, the end-to-end section).
///
/// Numbers are formatted by `zmij` where its layout is std's (`0` and `1e-4 <= |v| < 1e16`)
/// and by std's `{:?}` elsewhere, so the text is `{:?}`'s — except that at an exact
/// decimal tie between two shortest forms (`203262080578175.625` is a double: `…75.62` and
/// `…75.63` are both shortest) `zmij` may take the other one. Both read back as the same
/// double, so `simulate` → `filter` stays bit for bit (tested). Measured: 35 ns per value
/// against std's 178 ns through `write!`.
pub struct Writer<W: Write> {
    /// `None` only once [`Writer::into_inner`] has taken it.
    out: Option<W>,
    /// The text not yet written onto `out`.
    buf: Vec<u8>,
    /// The current row's number of fields so far, and whether its first is empty text.
    fields: usize,
    first_empty: bool,
    /// The `csv` crate's rule for which text needs quotes (a comma, a quote, a line end).
    quoting: csv_core::Writer,
    number: zmij::Buffer,
    fallback: String,
}

/// The text a [`Writer`] holds before it writes onto its output.
const WRITER_BUFFER: usize = 1 << 16;

impl<W: Write> Writer<W> {
    /// A writer onto `w` (buffered here: pass an unbuffered or a large writer).
    pub fn new(w: W) -> Self {
        Self {
            out: Some(w),
            buf: Vec::with_capacity(WRITER_BUFFER + 1024),
            fields: 0,
            first_empty: false,
            quoting: csv_core::Writer::new(),
            number: zmij::Buffer::new(),
            fallback: String::new(),
        }
    }

    /// Write a header (or any row of text fields).
    pub fn header<S: AsRef<str>>(&mut self, names: &[S]) -> std::io::Result<()> {
        for name in names {
            self.text(name.as_ref())?;
        }
        self.end_row()
    }

    /// The separator before a new field of the current row.
    #[inline(always)]
    fn next_field(&mut self) {
        if self.fields > 0 {
            self.buf.push(b',');
        }
        self.fields += 1;
    }

    /// Append one text field to the current row, quoted (its quotes doubled) where the
    /// `csv` crate quotes it.
    pub fn text(&mut self, field: &str) -> std::io::Result<()> {
        self.next_field();
        let bytes = field.as_bytes();
        if self.fields == 1 {
            self.first_empty = bytes.is_empty();
        }
        if self.quoting.should_quote(bytes) {
            self.buf.push(b'"');
            for &b in bytes {
                if b == b'"' {
                    self.buf.push(b'"');
                }
                self.buf.push(b);
            }
            self.buf.push(b'"');
        } else {
            self.buf.extend_from_slice(bytes);
        }
        Ok(())
    }

    /// Append one number to the current row (a number never needs quotes).
    #[inline]
    pub fn number(&mut self, v: f64) -> std::io::Result<()> {
        self.next_field();
        let text = format_number(&mut self.number, &mut self.fallback, v);
        self.buf.extend_from_slice(text.as_bytes());
        Ok(())
    }

    /// Append `values` to the current row and end it.
    #[inline]
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        for &v in values {
            self.number(v)?;
        }
        self.end_row()
    }

    /// End the current row (a row of nothing or of one empty field is `""`, as the `csv`
    /// crate writes it, so that it reads back as one empty field rather than a blank line).
    pub fn end_row(&mut self) -> std::io::Result<()> {
        if self.fields == 0 || (self.fields == 1 && self.first_empty) {
            self.buf.extend_from_slice(b"\"\"");
        }
        self.buf.push(b'\n');
        (self.fields, self.first_empty) = (0, false);
        if self.buf.len() >= WRITER_BUFFER {
            self.write_buffer()?;
        }
        Ok(())
    }

    /// Write the buffered text onto the output (not flushing it).
    fn write_buffer(&mut self) -> std::io::Result<()> {
        if let Some(out) = self.out.as_mut() {
            let written = out.write_all(&self.buf);
            // a failed write keeps nothing, so that a retry cannot duplicate a part
            self.buf.clear();
            written?;
        }
        Ok(())
    }

    /// Write out what is buffered.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.write_buffer()?;
        self.out.as_mut().map_or(Ok(()), Write::flush)
    }

    /// Write out what is buffered and return the underlying writer.
    pub fn into_inner(mut self) -> std::io::Result<W> {
        self.flush()?;
        self.out
            .take()
            .ok_or_else(|| std::io::Error::other("the CSV writer's output was taken"))
    }
}

impl<W: Write> Drop for Writer<W> {
    /// Like the `csv` crate's writer, write out what is buffered (an error is lost: call
    /// [`Writer::flush`] to see it).
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

/// A run's table as CSV: the header of a [`TableLayout`] and then one row per row of the
/// run, estimator 0's values — the rows `tdfilter simulate` and `filter` write (the page's
/// "Download CSV" is this sink). As a sink, a failed write is [`crate::error::Error::Invalid`]
/// (`what`: `"csv"`) with the I/O error's message.
pub struct TableWriter<W: Write> {
    out: Writer<W>,
    layout: TableLayout,
    buf: Vec<f64>,
}

impl<W: Write> TableWriter<W> {
    /// Write `layout`'s header onto `w`.
    pub fn new(w: W, layout: TableLayout) -> std::io::Result<Self> {
        let mut out = Writer::new(w);
        out.header(&layout.header())?;
        Ok(Self {
            out,
            layout,
            buf: Vec::new(),
        })
    }

    /// Write out what is buffered and return the underlying writer.
    pub fn into_inner(self) -> std::io::Result<W> {
        self.out.into_inner()
    }
}

impl<W: Write> Sink for TableWriter<W> {
    type Error = crate::error::Error;
    fn row(&mut self, row: &Row<'_>) -> crate::error::Result<()> {
        self.buf.clear();
        self.layout.push(row, 0, &mut self.buf);
        self.out
            .row(&self.buf)
            .map_err(|e| crate::error::Error::Invalid {
                what: "csv".into(),
                message: e.to_string(),
            })
    }

    /// A simulation's truth goes on to the end after the estimator has failed.
    fn to_the_end(&self) -> bool {
        self.layout.truth().is_some()
    }
}

/// A study's summary table (`tdfilter compare -o SUMMARY.csv`, Python's
/// `Summary.to_csv`): the header, then per row its estimator and component as text and
/// its numbers ([`crate::studies::compare::Study::table`]).
#[cfg(feature = "scenario")]
pub fn write_summary<W: Write>(
    w: W,
    header: &[String],
    rows: &[crate::studies::compare::TableRow],
) -> std::io::Result<W> {
    let mut out = Writer::new(w);
    out.header(header)?;
    for (filter, component, values) in rows {
        out.text(filter)?;
        out.text(component)?;
        out.row(values)?;
    }
    out.into_inner()
}

/// `v` in shortest round-trip form, with std's layout (see [`Writer`]).
#[inline]
pub fn format_number<'a>(
    number: &'a mut zmij::Buffer,
    fallback: &'a mut String,
    v: f64,
) -> &'a str {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e16).contains(&a) {
        number.format_finite(v)
    } else {
        use std::fmt::Write as _;
        fallback.clear();
        let _ = write!(fallback, "{v:?}");
        fallback
    }
}

// ---- reading records ----------------------------------------------------------------

/// The longest line a record file may have (a row of numbers is well under a kilobyte).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// [`Error::Record`] for the input `input`.
fn record(input: &str, message: impl Into<String>) -> Error {
    Error::record(input, message)
}

/// Reads a numeric CSV record by record (the `csv` crate: quoted fields such as R's
/// `"t","y1"`, CRLF, a UTF-8 byte-order mark, columns in any order, other columns ignored),
/// naming the file, line and column in errors.
pub struct Reader<R: BufRead> {
    csv: ::csv::Reader<LineCap<R>>,
    record: ::csv::ByteRecord,
    path: String,
    line_no: usize,
    /// Column names.
    pub header: Vec<String>,
}

/// A reader that fails once a line runs past [`MAX_LINE_BYTES`] (so an endless input such
/// as `/dev/zero` is refused, not read whole).
pub struct LineCap<R> {
    inner: R,
    since_newline: usize,
}

impl<R> LineCap<R> {
    /// Cap the lines of `inner`.
    pub fn new(inner: R) -> Self {
        Self {
            inner,
            since_newline: 0,
        }
    }
}

impl<R: BufRead> Read for LineCap<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let chunk = &buf[..n];
        let too_long = || {
            std::io::Error::other(format!(
                "a line is longer than {} KiB",
                MAX_LINE_BYTES >> 10
            ))
        };
        match (memchr::memchr(b'\n', chunk), memchr::memrchr(b'\n', chunk)) {
            (Some(first), Some(last)) => {
                // The line that ends here, and (for a chunk longer than the cap) any inside.
                if self.since_newline + first > MAX_LINE_BYTES
                    || (n > MAX_LINE_BYTES
                        && memchr::memchr_iter(b'\n', chunk)
                            .zip(memchr::memchr_iter(b'\n', chunk).skip(1))
                            .any(|(a, b)| b - a - 1 > MAX_LINE_BYTES))
                {
                    return Err(too_long());
                }
                self.since_newline = n - 1 - last;
            }
            _ => self.since_newline += n,
        }
        if self.since_newline > MAX_LINE_BYTES {
            return Err(too_long());
        }
        Ok(n)
    }
}

impl<R: BufRead> Reader<R> {
    /// Read the header from `reader`; `name` names it in errors.
    pub fn from_reader(reader: R, name: &str) -> Result<Self> {
        // Records end at `\n` (a CRLF line's `\r` is trimmed with the field): the csv
        // crate's default ends a CRLF record at its `\r`, and then counts the line's `\n`
        // with the next record, one line too low in every message.
        let mut csv = ::csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .terminator(::csv::Terminator::Any(b'\n'))
            .from_reader(LineCap {
                inner: reader,
                since_newline: 0,
            });
        let header: Vec<String> = csv
            .headers()
            .map_err(|e| record(name, message(&e)))?
            .iter()
            .map(|h| h.trim_start_matches('\u{feff}').trim().to_owned())
            .collect();
        if header.iter().all(String::is_empty) {
            return Err(record(name, "empty file, expected a header line"));
        }
        let mut seen = std::collections::HashSet::with_capacity(header.len());
        for h in header.iter().filter(|h| !h.is_empty()) {
            if !seen.insert(h.as_str()) {
                return Err(record(
                    name,
                    format!("the header names the column `{h}` twice"),
                ));
            }
        }
        Ok(Self {
            csv,
            record: ::csv::ByteRecord::new(),
            path: name.to_owned(),
            line_no: 1,
            header,
        })
    }

    /// The indices of `names` in the header; an error naming the first missing column.
    pub fn columns(&self, names: &[String]) -> Result<Vec<usize>> {
        names
            .iter()
            .map(|n| {
                self.header.iter().position(|h| h == n).ok_or_else(|| {
                    record(
                        &self.path,
                        format!(
                            "missing column `{n}` (the header has: {})",
                            self.header.join(", ")
                        ),
                    )
                })
            })
            .collect()
    }

    /// The next row's values at `cols` into `out`; `Ok(false)` at the end of the file.
    /// Every value must be a finite number.
    pub fn next_row(&mut self, cols: &[usize], out: &mut [f64]) -> Result<bool> {
        self.next_row_with_missing(cols, out, usize::MAX)
    }

    /// [`Reader::next_row`], except that the values at `cols[missing_from..]` may be
    /// missing — an empty cell, `NA`, `NaN` or `nan` — and are then NaN (model.md §10).
    /// An infinite value is still an error.
    pub fn next_row_with_missing(
        &mut self,
        cols: &[usize],
        out: &mut [f64],
        missing_from: usize,
    ) -> Result<bool> {
        loop {
            let more = self
                .csv
                .read_byte_record(&mut self.record)
                .map_err(|e| record(&self.path, message(&e)))?;
            if !more {
                return Ok(false);
            }
            self.line_no = self
                .record
                .position()
                .map_or(self.line_no + 1, |p| p.line() as usize);
            if self.record.iter().all(|f| f.trim_ascii().is_empty()) {
                continue; // a blank line
            }
            if self.record.len() != self.header.len() {
                return Err(record(
                    &self.path,
                    format!(
                        "line {} has {} fields, the header {}",
                        self.line_no,
                        self.record.len(),
                        self.header.len()
                    ),
                ));
            }
            for (i, (slot, &c)) in out.iter_mut().zip(cols).enumerate() {
                let name = &self.header[c];
                let bytes = self.record.get(c).unwrap_or(b"").trim_ascii();
                let field = std::str::from_utf8(bytes).unwrap_or("(not UTF-8)");
                if i >= missing_from && is_missing(field) {
                    *slot = f64::NAN;
                    continue;
                }
                if matches!(field, "" | "NA") {
                    return Err(record(
                        &self.path,
                        format!(
                            "line {}, column `{name}`: missing, and this column cannot be (the time, or a known input, model.md §12)",
                            self.line_no
                        ),
                    ));
                }
                // a cell is quoted with its control characters escaped (`15.8\u{6}5`); the
                // hint on missing values only where they are allowed
                let shown = || crate::error::printable(field);
                let hint = if i >= missing_from {
                    " (a missing value is an empty cell, NA or NaN)"
                } else {
                    ""
                };
                let v: f64 = parse_number(field).ok_or_else(|| {
                    record(
                        &self.path,
                        format!(
                            "line {}, column `{name}`: `{}` is not a number{hint}",
                            self.line_no,
                            shown()
                        ),
                    )
                })?;
                if !v.is_finite() {
                    return Err(record(
                        &self.path,
                        format!(
                            "line {}, column `{name}`: {} is not a finite number{hint}",
                            self.line_no,
                            shown()
                        ),
                    ));
                }
                *slot = v;
            }
            return Ok(true);
        }
    }

    /// The current line number.
    pub fn line(&self) -> usize {
        self.line_no
    }

    /// The file's name.
    pub fn path(&self) -> &str {
        &self.path
    }
}

/// Whether a cell is a missing value: empty, `NA`, `NaN` or `nan` (model.md §10).
pub fn is_missing(field: &str) -> bool {
    matches!(field, "" | "NA" | "NaN" | "nan")
}

/// A number in a cell (what Rust's `f64` parser accepts), or `None`.
#[inline]
pub fn parse_number(field: &str) -> Option<f64> {
    field.parse().ok()
}

/// A `csv` error as a sentence with its line (and the cause of an I/O error).
fn message(e: &::csv::Error) -> String {
    let line = e
        .position()
        .map(|p| format!("line {}: ", p.line()))
        .unwrap_or_default();
    match e.kind() {
        ::csv::ErrorKind::Io(io) => format!("{line}cannot read: {io}"),
        ::csv::ErrorKind::Utf8 { .. } => format!("{line}not UTF-8 text"),
        _ => format!("{line}{e}"),
    }
}

/// The most grid times a record may span: beyond it a gap or a stray time is far likelier
/// than a wanted run (at 0.1 µs a step, the fastest estimator would take minutes).
pub const MAX_GRID_TIMES: usize = 1_000_000_000;

/// The columns of a record, by name: `t`, the known input's `u1 .. uL`, the samples'
/// `y1 .. yM` (model.md §12; in any order among other columns in the file).
pub fn record_columns(m: usize, inputs: usize) -> Vec<String> {
    let mut names = vec!["t".to_string()];
    names.extend((1..=inputs).map(|i| format!("u{i}")));
    names.extend((1..=m).map(|i| format!("y{i}")));
    names
}

/// A record's rows streamed from CSV ([`record_columns`], the rules of [`Reader`]), each
/// row's time checked onto the grid `t0 + k dt` of the first row's time ([`RecordGrid`]):
/// in order, on the grid, and with a known input every grid time a row (an input cannot be
/// missing, model.md §12; the samples may be). What [`read_record`] and the command line's
/// reading thread read rows with.
pub struct RecordRows<R: BufRead> {
    reader: Reader<R>,
    cols: Vec<usize>,
    inputs: usize,
    dt: f64,
    grid: Option<RecordGrid>,
    /// The grid step of the row read last.
    last: Option<usize>,
}

impl<R: BufRead> RecordRows<R> {
    /// The rows of `reader` for `m` samples and `inputs` known inputs a row, on a grid of
    /// step `dt`.
    pub fn new(reader: Reader<R>, m: usize, inputs: usize, dt: f64) -> Result<Self> {
        let cols = reader.columns(&record_columns(m, inputs))?;
        Ok(Self {
            reader,
            cols,
            inputs,
            dt,
            grid: None,
            last: None,
        })
    }

    /// The same on a grid already known (from the file's first row, read before).
    pub fn on_grid(self, grid: RecordGrid) -> Self {
        Self {
            grid: Some(grid),
            ..self
        }
    }

    /// Cells per row: `t`, the inputs, the samples.
    pub fn width(&self) -> usize {
        self.cols.len()
    }

    /// The grid (once a row was read or [`RecordRows::on_grid`] gave it).
    pub fn grid(&self) -> Option<RecordGrid> {
        self.grid
    }

    /// The grid step of the row read last.
    pub fn last(&self) -> Option<usize> {
        self.last
    }

    /// The underlying reader (its line, its name).
    pub fn reader(&mut self) -> &mut Reader<R> {
        &mut self.reader
    }

    /// The name of the input, as errors give it.
    pub fn reader_path(&self) -> &str {
        self.reader.path()
    }

    /// The columns read, in the order of [`record_columns`] (`t` first).
    pub fn columns(&self) -> &[usize] {
        &self.cols
    }

    /// Read the next row into `cells` (length [`RecordRows::width`]; NaN where a sample's
    /// cell is missing) and check its time: its grid step, or `None` at the end.
    pub fn next(&mut self, cells: &mut [f64]) -> Result<Option<usize>> {
        if !self
            .reader
            .next_row_with_missing(&self.cols, cells, 1 + self.inputs)?
        {
            return Ok(None);
        }
        let grid = match self.grid {
            Some(g) => g,
            None => *self.grid.insert(RecordGrid {
                grid: Grid::new(cells[0], self.dt)?,
            }),
        };
        let (line, path) = (self.reader.line(), self.reader.path());
        let step = grid.step_of(cells[0], self.last, path, format_args!("line {line}"))?;
        if self.inputs > 0 && self.last.is_some_and(|p| step != p + 1) {
            return Err(record(
                path,
                format!(
                    "line {line}: t = {} leaves grid times without a row after the previous one: the model has a known input, which cannot be missing (model.md §12); give every grid time a row (its samples may be missing)",
                    cells[0]
                ),
            ));
        }
        self.last = Some(step);
        Ok(Some(step))
    }
}

/// A whole record read from CSV ([`RecordRows`]: a header with `t`, the known input's `u1
/// .. uL` and `y1 .. yM`, in any order among other columns) onto the grid `t0 + k dt` of
/// its first time and the step `dt`: every grid time a sample, NaN where a cell or a whole
/// row is missing (model.md §10), with the input of every row. `name` names the input in
/// errors. What `tdfilter filter` streams, in memory (for Python and the page).
///
/// ```
/// let text = "t,y1\n0.0,1.5\n0.1,NA\n0.3,2.5\n";
/// let record = tdfilter::io::csv::read_record(text.as_bytes(), "obs.csv", 1, 0, 0.1)?;
/// assert_eq!(record.steps(), 4);
/// assert!(record.sample(1).unwrap()[0].is_nan() && record.sample(2).unwrap()[0].is_nan());
/// let late = tdfilter::io::csv::read_record("t,y1\n0.0,1\n0.15,2\n".as_bytes(), "obs.csv", 1, 0, 0.1);
/// assert!(late.unwrap_err().to_string().starts_with("obs.csv: line 3: t = 0.15 is not on the grid"));
/// // with a known input, every grid time a row
/// let gap = tdfilter::io::csv::read_record("t,u1,y1\n0,1,0.5\n0.2,1,NA\n".as_bytes(), "plant.csv", 1, 1, 0.1);
/// assert!(gap.unwrap_err().to_string().contains("leaves grid times without a row"));
/// # Ok::<(), tdfilter::Error>(())
/// ```
pub fn read_record<R: BufRead>(
    reader: R,
    name: &str,
    m: usize,
    inputs: usize,
    dt: f64,
) -> Result<Record> {
    let mut rows = RecordRows::new(Reader::from_reader(reader, name)?, m, inputs, dt)?;
    let mut row = vec![0.0; rows.width()];
    let mut steps: Vec<(usize, Vec<f64>)> = Vec::new();
    while let Some(k) = rows.next(&mut row)? {
        steps.push((k, row[1..].to_vec()));
    }
    let (Some(grid), Some(last)) = (rows.grid(), rows.last()) else {
        return Err(record(name, "no observation rows"));
    };
    grid.grid.check_resolution(grid.grid.time(last))?;
    if last >= MAX_GRID_TIMES {
        return Err(record(
            name,
            format!(
                "its {} rows span {} grid times of dt = {dt}, more than {MAX_GRID_TIMES}: a gap or a stray time?",
                steps.len(),
                last as u128 + 1
            ),
        ));
    }
    let mut y = vec![f64::NAN; (last + 1) * m];
    let mut u = Vec::with_capacity(steps.len() * inputs);
    for (k, values) in &steps {
        u.extend_from_slice(&values[..inputs]);
        y[k * m..(k + 1) * m].copy_from_slice(&values[inputs..]);
    }
    let record = Record::new(grid.grid.t0(), dt, m, y)?;
    match inputs {
        0 => Ok(record),
        l => record.with_input(l, u),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A field: text (with the characters that need quotes) or a number.
    fn field() -> impl Strategy<Value = Result<String, f64>> {
        prop_oneof![
            "[a-z,\"\\n\\r ]{0,6}".prop_map(Ok),
            any::<f64>().prop_map(Err),
            (-1e6..1e6f64).prop_map(Err),
        ]
    }

    proptest! {
        // The bytes are the `csv` crate's (flexible rows, `\n` lines, necessary quotes),
        // the numbers formatted alike: an implementation this one was not derived from.
        #[test]
        fn rows_are_the_csv_crates_bytes(
            rows in prop::collection::vec(prop::collection::vec(field(), 0..5), 0..6)
        ) {
            let mut ours = Writer::new(Vec::new());
            let mut theirs = ::csv::WriterBuilder::new().flexible(true).from_writer(Vec::new());
            let (mut number, mut fallback) = (zmij::Buffer::new(), String::new());
            for row in &rows {
                for f in row {
                    match f {
                        Ok(text) => {
                            ours.text(text).unwrap();
                            theirs.write_field(text).unwrap();
                        }
                        Err(v) => {
                            ours.number(*v).unwrap();
                            theirs.write_field(format_number(&mut number, &mut fallback, *v)).unwrap();
                        }
                    }
                }
                ours.end_row().unwrap();
                theirs.write_record(None::<&[u8]>).unwrap();
            }
            let (ours, theirs) = (ours.into_inner().unwrap(), theirs.into_inner().unwrap());
            prop_assert_eq!(String::from_utf8_lossy(&ours), String::from_utf8_lossy(&theirs));
        }
    }

    #[test]
    fn a_long_table_is_written_whole_and_dropping_flushes() {
        let mut text = Vec::new();
        {
            let mut w = Writer::new(&mut text);
            for k in 0..10_000 {
                w.row(&[k as f64, 0.5]).unwrap();
            }
        }
        let lines: Vec<&str> = std::str::from_utf8(&text).unwrap().lines().collect();
        assert_eq!(lines.len(), 10_000);
        assert_eq!(lines[9_999], "9999.0,0.5");
    }
}
