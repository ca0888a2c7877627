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
