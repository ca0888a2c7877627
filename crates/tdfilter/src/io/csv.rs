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

use crate::run::{Row, Sink, TableLayout};
use std::io::Write;

/// A CSV writer over the `csv` crate: its quoting for text fields, numbers in shortest
/// round-trip form.
///
/// Numbers are formatted by `zmij` where its layout is std's (`0` and `1e-4 <= |v| < 1e16`)
/// and by std's `{:?}` elsewhere, so the text is `{:?}`'s — except that at an exact
/// decimal tie between two shortest forms (`203262080578175.625` is a double: `…75.62` and
/// `…75.63` are both shortest) `zmij` may take the other one. Both read back as the same
/// double, so `simulate` → `filter` stays bit for bit (tested). Measured (docs/benchmarks.md, the CLI section):
/// 35 ns per value against std's 178 ns through `write!`.
pub struct Writer<W: Write> {
    csv: ::csv::Writer<W>,
    number: zmij::Buffer,
    fallback: String,
}

impl<W: Write> Writer<W> {
    /// A writer onto `w` (buffered by the `csv` crate: pass an unbuffered or a large writer).
    pub fn new(w: W) -> Self {
        Self {
            csv: ::csv::WriterBuilder::new()
                .buffer_capacity(1 << 16)
                .flexible(true)
                .from_writer(w),
            number: zmij::Buffer::new(),
            fallback: String::new(),
        }
    }

    /// Write a header (or any row of text fields).
    pub fn header<S: AsRef<str>>(&mut self, names: &[S]) -> std::io::Result<()> {
        self.csv
            .write_record(names.iter().map(|s| s.as_ref()))
            .map_err(io_error)
    }

    /// Append one text field to the current row.
    pub fn text(&mut self, field: &str) -> std::io::Result<()> {
        self.csv.write_field(field).map_err(io_error)
    }

    /// Append one number to the current row.
    #[inline]
    pub fn number(&mut self, v: f64) -> std::io::Result<()> {
        let text = format_number(&mut self.number, &mut self.fallback, v);
        self.csv.write_field(text).map_err(io_error)
    }

    /// Append `values` to the current row and end it.
    #[inline]
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        for &v in values {
            self.number(v)?;
        }
        self.end_row()
    }

    /// End the current row.
    pub fn end_row(&mut self) -> std::io::Result<()> {
        self.csv.write_record(None::<&[u8]>).map_err(io_error)
    }

    /// Write out what is buffered.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.csv.flush()
    }

    /// Write out what is buffered and return the underlying writer.
    pub fn into_inner(self) -> std::io::Result<W> {
        self.csv.into_inner().map_err(|e| e.into_error())
    }
}

/// A run's table as CSV: the header of a [`TableLayout`] and then one row per row of the
/// run, estimator 0's values — the rows `tdfilter simulate` and `filter` write (the page's
/// "Download CSV" is this sink). As a sink, a failed write is [`crate::Error::Invalid`]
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
    type Error = crate::Error;
    fn row(&mut self, row: &Row<'_>) -> crate::Result<()> {
        self.buf.clear();
        self.layout.push(row, 0, &mut self.buf);
        self.out.row(&self.buf).map_err(|e| crate::Error::Invalid {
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

/// A `csv` error as the I/O error it carries (so that a closed pipe stays `BrokenPipe`).
fn io_error(e: ::csv::Error) -> std::io::Error {
    match e.into_kind() {
        ::csv::ErrorKind::Io(io) => io,
        other => std::io::Error::other(format!("{other:?}")),
    }
}
