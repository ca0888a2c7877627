//! CSV in and out: headers, shortest round-trip floats, and the observation reader.

use anyhow::{Context, Result, anyhow, bail};
use std::io::{BufRead, Write};
use std::path::Path;

/// Write one CSV row of floats in shortest round-trip form (`{:?}` of `f64`).
pub fn write_row(w: &mut dyn Write, values: &[f64]) -> std::io::Result<()> {
    let mut first = true;
    for v in values {
        if !first {
            w.write_all(b",")?;
        }
        first = false;
        write!(w, "{v:?}")?;
    }
    w.write_all(b"\n")
}

/// Write a header line.
pub fn write_header(w: &mut dyn Write, names: &[String]) -> std::io::Result<()> {
    writeln!(w, "{}", names.join(","))
}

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

/// Reads a numeric CSV line by line, naming the file, line and column in errors.
pub struct Reader<R> {
    lines: std::io::Lines<R>,
    path: String,
    line_no: usize,
    /// Column names.
    pub header: Vec<String>,
}

impl Reader<std::io::BufReader<std::fs::File>> {
    /// Open `path` and read its header.
    pub fn open(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?;
        Self::from_reader(std::io::BufReader::new(file), &path.display().to_string())
    }
}

impl<R: BufRead> Reader<R> {
    /// Read the header from `reader`; `name` names it in errors.
    pub fn from_reader(reader: R, name: &str) -> Result<Self> {
        let mut lines = reader.lines();
        let p = name.to_owned();
        let header = match lines.next() {
            Some(h) => h.with_context(|| format!("{p}: cannot read"))?,
            None => bail!("{p}: empty file, expected a header line"),
        };
        let header = header.split(',').map(|s| s.trim().to_owned()).collect();
        Ok(Self {
            lines,
            path: p,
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
                    anyhow!(
                        "{}: missing column `{n}` (the header has: {})",
                        self.path,
                        self.header.join(", ")
                    )
                })
            })
            .collect()
    }

    /// The next row's values at `cols` into `out`; `Ok(false)` at the end of the file.
    pub fn next_row(&mut self, cols: &[usize], out: &mut [f64]) -> Result<bool> {
        loop {
            let Some(line) = self.lines.next() else {
                return Ok(false);
            };
            self.line_no += 1;
            let line =
                line.with_context(|| format!("{}: cannot read line {}", self.path, self.line_no))?;
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            for (slot, &c) in out.iter_mut().zip(cols) {
                let name = &self.header[c];
                let field = fields.get(c).map(|s| s.trim()).ok_or_else(|| {
                    anyhow!(
                        "{}: line {}: column `{name}` is missing ({} fields)",
                        self.path,
                        self.line_no,
                        fields.len()
                    )
                })?;
                let v: f64 = field.parse().map_err(|_| {
                    anyhow!(
                        "{}: line {}, column `{name}`: `{field}` is not a number",
                        self.path,
                        self.line_no
                    )
                })?;
                if !v.is_finite() {
                    bail!(
                        "{}: line {}, column `{name}`: {field} is not a finite number",
                        self.path,
                        self.line_no
                    );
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

/// Read a whole numeric table.
pub fn read_table(path: &Path) -> Result<Table> {
    let mut r = Reader::open(path)?;
    let cols: Vec<usize> = (0..r.header.len()).collect();
    let mut rows = Vec::new();
    let mut buf = vec![0.0; cols.len()];
    while r.next_row(&cols, &mut buf)? {
        rows.push(buf.clone());
    }
    Ok(Table {
        header: r.header,
        rows,
    })
}
