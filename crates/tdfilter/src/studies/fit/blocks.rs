//! A joint profile's rows in blocks, as workers compute them and send them back (model.md
//! §9, "Several delays"): [`JointRows`] and its text, every number bit for bit.

use super::*;
use serde::{Deserialize, Serialize};

/// Consecutive rows of a joint profile — the second delay's candidates `first ..` — with
/// every cell's optimum (or its estimator's failure): what
/// [`Fit::run_rows`](crate::studies::fit::Fit::run_rows) computes and
/// [`Fit::run_from_rows`](crate::studies::fit::Fit::run_from_rows) assembles. Its text
/// ([`JointRows::to_text`]) carries every number bit for bit, NaN included, so that the
/// profile assembled from workers' blocks is the one their cells found.
#[derive(Debug, Clone, PartialEq)]
pub struct JointRows {
    /// The index of the first row among the second delay's candidates.
    pub first: usize,
    /// The second delay's candidates of these rows.
    pub second: Vec<f64>,
    /// The first delay's candidates (each row's cells).
    pub delays: Vec<f64>,
    /// The rows: at each first-delay candidate, its optimum or the estimator's error.
    pub rows: Vec<ProfileRow>,
    /// The likelihood evaluations they took (counted in the assembled fit's).
    pub evaluations: usize,
}

/// The text's version: a block from another version of the format is refused.
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct RowsText {
    version: u32,
    first: usize,
    second: Vec<u64>,
    delays: Vec<u64>,
    rows: Vec<Vec<CellText>>,
    evaluations: usize,
}

#[derive(Serialize, Deserialize)]
struct CellText {
    delay: u64,
    mle: Option<MleText>,
    error: Option<String>,
}

#[derive(Serialize, Deserialize)]
struct MleText {
    values: Vec<u64>,
    loglik: u64,
    online: Vec<(String, u64, u64)>,
    burn_in: usize,
    ptd_bound_ratio: Option<u64>,
    se: Vec<Option<u64>>,
    ci95: Vec<Option<(u64, u64)>>,
    /// `p` and the matrix's entries, column by column.
    correlation: Option<(usize, Vec<u64>)>,
    boundary: Vec<Option<String>>,
    noisy: bool,
    refused: (usize, Option<String>),
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn floats(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&x| f64::from_bits(x)).collect()
}

impl MleText {
    fn of(m: &Mle) -> Self {
        let e = &m.evaluation;
        Self {
            values: bits(&m.values),
            loglik: e.loglik.to_bits(),
            online: e
                .online
                .iter()
                .map(|(n, a, b)| (n.clone(), a.to_bits(), b.to_bits()))
                .collect(),
            burn_in: e.burn_in,
            ptd_bound_ratio: e.ptd_bound_ratio.map(f64::to_bits),
            se: m.se.iter().map(|s| s.map(f64::to_bits)).collect(),
            ci95: m
                .ci95
                .iter()
                .map(|c| c.map(|(a, b)| (a.to_bits(), b.to_bits())))
                .collect(),
            correlation: m
                .correlation
                .as_ref()
                .map(|c| (c.nrows(), bits(c.as_slice()))),
            boundary: m.boundary.clone(),
            noisy: m.noisy,
            refused: m.refused.clone(),
        }
    }

    fn mle(self) -> Result<Mle> {
        let correlation = match self.correlation {
            Some((p, entries)) if entries.len() == p * p => {
                Some(DMatrix::from_column_slice(p, p, &floats(&entries)))
            }
            Some((p, entries)) => {
                return Err(malformed(format!(
                    "a correlation of {p} constants with {} entries",
                    entries.len()
                )));
            }
            None => None,
        };
        Ok(Mle {
            values: floats(&self.values),
            evaluation: Evaluation {
                loglik: f64::from_bits(self.loglik),
                online: self
                    .online
                    .into_iter()
                    .map(|(n, a, b)| (n, f64::from_bits(a), f64::from_bits(b)))
                    .collect(),
                burn_in: self.burn_in,
                ptd_bound_ratio: self.ptd_bound_ratio.map(f64::from_bits),
            },
            se: self.se.iter().map(|s| s.map(f64::from_bits)).collect(),
            ci95: self
                .ci95
                .iter()
                .map(|c| c.map(|(a, b)| (f64::from_bits(a), f64::from_bits(b))))
                .collect(),
            correlation,
            boundary: self.boundary,
            noisy: self.noisy,
            refused: self.refused,
        })
    }
}

fn malformed(message: String) -> Error {
    Error::Invalid {
        what: "a joint profile's rows (a worker's block)".into(),
        message,
    }
}

impl JointRows {
    /// The block as text (JSON, every number as its IEEE 754 bits).
    pub fn to_text(&self) -> String {
        let text = RowsText {
            version: VERSION,
            first: self.first,
            second: bits(&self.second),
            delays: bits(&self.delays),
            rows: self
                .rows
                .iter()
                .map(|row| {
                    row.iter()
                        .map(|(d, r)| CellText {
                            delay: d.to_bits(),
                            mle: r.as_ref().ok().map(MleText::of),
                            error: r.as_ref().err().map(ToString::to_string),
                        })
                        .collect()
                })
                .collect(),
            evaluations: self.evaluations,
        };
        // a struct of numbers, strings and options: serialising it cannot fail
        serde_json::to_string(&text).unwrap_or_default()
    }

    /// The block from its text ([`JointRows::to_text`]); a failed cell's error comes back
    /// as [`Error::Worker`] with its message. An error for text of another version or
    /// shape.
    pub fn from_text(text: &str) -> Result<Self> {
        let t: RowsText = serde_json::from_str(text)
            .map_err(|e| malformed(format!("not a block's text: {e}")))?;
        if t.version != VERSION {
            return Err(malformed(format!(
                "version {} of the format, this build reads {VERSION}",
                t.version
            )));
        }
        if t.rows.len() != t.second.len() {
            return Err(malformed(format!(
                "{} rows for {} candidates",
                t.rows.len(),
                t.second.len()
            )));
        }
        let rows = t
            .rows
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|c| {
                        let cell = match (c.mle, c.error) {
                            (Some(m), None) => Ok(m.mle()?),
                            (None, Some(message)) => Err(Error::Worker { message }),
                            _ => {
                                return Err(malformed(
                                    "a cell with both or neither of an optimum and an error".into(),
                                ));
                            }
                        };
                        Ok((f64::from_bits(c.delay), cell))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            first: t.first,
            second: floats(&t.second),
            delays: floats(&t.delays),
            rows,
            evaluations: t.evaluations,
        })
    }
}
