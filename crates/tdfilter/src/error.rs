//! The library's error type.

/// Everything that can go wrong in `tdfilter`, as a value.
///
/// Variants name what was wrong and where: the field (as a dotted path such as
/// `observation.b`), the index, or the time step. Library code never panics on
/// user input or on numerics; it returns one of these.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vector or matrix has the wrong shape.
    #[error(
        "{what}: expected a {expected_rows}x{expected_cols} matrix, found {found_rows}x{found_cols}"
    )]
    Shape {
        /// Which input (field path).
        what: String,
        /// Expected number of rows.
        expected_rows: usize,
        /// Expected number of columns.
        expected_cols: usize,
        /// Rows found.
        found_rows: usize,
        /// Columns found.
        found_cols: usize,
    },
    /// A matrix written as rows whose rows are of different lengths.
    #[error(
        "{what}: expected a {expected_rows}x{expected_cols} matrix, found rows of different lengths: {rows}"
    )]
    RaggedRows {
        /// Which input (field path).
        what: String,
        /// Expected number of rows.
        expected_rows: usize,
        /// Expected number of columns.
        expected_cols: usize,
        /// The rows whose length is not the expected one, `row 1 has 2, row 2 has 4`.
        rows: String,
    },
    /// A vector has the wrong length.
    #[error("{what}: expected {expected} entries, found {found}")]
    Length {
        /// Which input (field path).
        what: String,
        /// Expected length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// An input number is NaN or infinite.
    #[error("{what}: entry {index} is not a finite number ({})", Num(*.value))]
    NonFinite {
        /// Which input (field path).
        what: String,
        /// Position of the entry (`[i]` or `[i][j]`, 0-based).
        index: String,
        /// The offending value.
        value: f64,
    },
    /// A scalar that must be strictly positive is not.
    #[error("{what} must be positive, found {}", Num(*.value))]
    NotPositive {
        /// Which input (field path).
        what: String,
        /// The offending value.
        value: f64,
    },
    /// `R = B Bᵀ` (or another matrix that must be) is not positive definite.
    #[error("{what} is not positive definite (a Cholesky factorisation failed)")]
    NotPositiveDefinite {
        /// Which matrix, e.g. `observation.b bᵀ`.
        what: String,
    },
    /// A covariance is not symmetric positive semi-definite.
    #[error("{what} is not symmetric positive semi-definite: {reason}")]
    NotPositiveSemiDefinite {
        /// Which matrix (field path).
        what: String,
        /// Why (asymmetric entry or negative eigenvalue).
        reason: String,
    },
    /// The delay is not a whole number of time steps (model.md §4).
    #[error("delay h = {} is not a whole number of steps of dt = {} (h/dt = {})", Num(*.delay), Num(*.dt), Num(*.ratio))]
    DelayNotWholeSteps {
        /// The delay `h`.
        delay: f64,
        /// The step `dt`.
        dt: f64,
        /// `h / dt`.
        ratio: f64,
    },
    /// A name stands where only a known constant can (the undelayed `a`, the observation,
    /// a noise factor: Theorem 1's extended state cannot hold it) and has no value.
    #[error(
        "`{name}` in {position} has no value: a name there is a known constant (the extended state of Theorem 1 holds unknowns of model.a0 and model.a_delay only, model.md §3): give [parameters.{name}] value = ... (what simulate and filter use, where fit starts), and fit it with `tdfilter fit --fit {name}`"
    )]
    ConstantOnly {
        /// The name.
        name: String,
        /// Where it stands, e.g. `model.a[0][1]`.
        position: String,
    },
    /// A sparse `a2` term points outside the state.
    #[error("a2 term {index} = ({i}, {j}, {k}) is out of range for a state of dimension {n}")]
    TermOutOfRange {
        /// Position of the term in the list.
        index: usize,
        /// Output index.
        i: usize,
        /// Current-state index.
        j: usize,
        /// Delayed-state index.
        k: usize,
        /// State dimension.
        n: usize,
    },
    /// A parameter is missing somewhere it is required (e.g. a true value in `[truth]`).
    #[error("{what}: no value for parameter `{name}`")]
    MissingParameter {
        /// Where the value was expected.
        what: String,
        /// Parameter name.
        name: String,
    },
    /// A parameter is named that the model does not use.
    #[error("{what}: `{name}` is not a parameter of the model (the model's parameters: {known})")]
    UnusedParameter {
        /// Where it was named.
        what: String,
        /// The name.
        name: String,
        /// The parameters the model has, comma separated.
        known: String,
    },
    /// A parameter's name that is a column of the library's tables (model.md §3, "Names").
    #[error(
        "parameter `{name}` in {position}: a parameter's columns are NAME, m_NAME and var_NAME, and `{name}` is a column of the tables tdfilter writes ({column}: {holds}): a table with both could not be read back; rename it"
    )]
    ReservedName {
        /// The name.
        name: String,
        /// Where it stands, e.g. `model.bu_delay[0][0]`.
        position: String,
        /// The columns it is named like: `u1, u2, ..`, `m_<name>`, `loglik`.
        column: String,
        /// What those columns hold.
        holds: &'static str,
    },
    /// The model's sizes are not the ones asked for (a fixed-size `DelayModel<Const<N>, Const<M>>`).
    #[error(
        "the model has N = {n} states and M = {m} observations, not the N = {expected_n}, M = {expected_m} asked for"
    )]
    DimensionMismatch {
        /// The model's `N`.
        n: usize,
        /// The model's `M`.
        m: usize,
        /// The `N` asked for.
        expected_n: usize,
        /// The `M` asked for.
        expected_m: usize,
    },
    /// A numerical quantity became NaN or infinite (or a variance negative) during a run.
    #[error("diverged at step {step} (t = {}): {quantity}", Time(*.time))]
    Diverged {
        /// The step index `k` whose update produced the non-finite value.
        step: usize,
        /// The time `t_k` of that step.
        time: f64,
        /// Which quantity: `m`, `P`, `P(t,t-h)`, `x` or `y`.
        quantity: &'static str,
    },
    /// A time-varying `R(t)` lost positive definiteness during a run.
    #[error("at step {step} (t = {}): R(t) = B Bᵀ is not positive definite", Time(*.time))]
    ObservationNoiseSingular {
        /// The step index.
        step: usize,
        /// The time.
        time: f64,
    },
    /// An observation sample of the wrong dimension was passed to a runtime-dimension filter.
    #[error("observation sample at step {step}: expected {expected} values, found {found}")]
    ObservationLength {
        /// The step index.
        step: usize,
        /// Expected length `M`.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// A name that is not in its table (an estimator, a parameter model, …).
    #[error("unknown {what} `{found}` (expected one of: {expected})")]
    UnknownName {
        /// What was being named.
        what: &'static str,
        /// The name given.
        found: String,
        /// The valid names.
        expected: String,
    },
    /// An estimator would need more memory than its limit: refused before allocating.
    #[error(
        "the {what} estimator needs {} bytes for the delay h = {} at dt = {} ({d} steps of history), above the limit of {} bytes (--max-memory, [run] max_memory)",
        Num(*.bytes as f64), Num(*.delay), Num(*.dt), Num(*.limit as f64)
    )]
    TooMuchMemory {
        /// The estimator.
        what: &'static str,
        /// The bytes it needs.
        bytes: u128,
        /// The limit.
        limit: u64,
        /// The delay `h`.
        delay: f64,
        /// The step `dt`.
        dt: f64,
        /// The delay in steps.
        d: usize,
    },
    /// Something other than an estimator's state (a kept forecast, an input's dead-time
    /// history) would need more memory than the limit: refused before allocating.
    #[error(
        "{what} needs {} bytes, above the limit of {} bytes (--max-memory, [run] max_memory)",
        Num(*.needed as f64), Num(*.limit as f64)
    )]
    MemoryLimit {
        /// What needs it.
        what: String,
        /// The bytes it needs.
        needed: u128,
        /// The limit.
        limit: u64,
    },
    /// Memory for `what` could not be had (or was refused above a limit).
    #[error("{what}: {} bytes of memory {}", Num(*.bytes as f64), "could not be allocated")]
    OutOfMemory {
        /// What needed it.
        what: String,
        /// How many bytes.
        bytes: u64,
    },
    /// The computation was cancelled (an interrupt, Ctrl-C, from the caller).
    #[error("cancelled")]
    Cancelled,
    /// An error another process met and sent back as its message (a joint profile's
    /// failed cell computed by a worker, [`crate::studies::fit::JointRows`]).
    #[error("{message}")]
    Worker {
        /// The error's message, as that process printed it.
        message: String,
    },
    /// A record (a CSV file or stream) that cannot be read as observations: the input's
    /// name, and what is wrong there, with the line and the column.
    #[error("{input}: {message}")]
    Record {
        /// The file's name (or `standard input`).
        input: String,
        /// What is wrong, from the line on (`line 3, column `y1`: …`).
        message: String,
    },
    /// The scenario file could not be parsed (TOML syntax, missing or unknown key, wrong type).
    #[error("{message}")]
    Parse {
        /// The parser's message, with line and column.
        message: String,
    },
    /// Any other invalid value in a named field.
    #[error("{what}: {message}")]
    Invalid {
        /// Which input (field path).
        what: String,
        /// What was expected.
        message: String,
    },
}

/// Shorthand for `Result<T, tdfilter::Error>`.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// [`Error::Record`] for the input `input`.
    pub(crate) fn record(input: &str, message: impl Into<String>) -> Self {
        Error::Record {
            input: input.to_owned(),
            message: message.into(),
        }
    }
}

/// A number for a message: as written for ordinary magnitudes, in exponent form for very
/// large or small ones (never the 309 digits of `1e308`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e12).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// `text` with its control characters escaped (`\u{6}` for U+0006, `\n` for a newline),
/// for quoting user input in a message: `15.8\x065` must not read as `15.85`.
pub fn printable(text: &str) -> String {
    if !text.chars().any(char::is_control) {
        return text.to_owned();
    }
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A grid time for a message: twelve significant digits, trailing zeros dropped, so that
/// `t0 + k dt` reads `2.252`, not `2.2520000000000002` (the grid's times are resolved far
/// coarser than that, model.md §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Time(pub f64);

impl std::fmt::Display for Time {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t = self.0;
        if t == 0.0 || !t.is_finite() {
            return write!(f, "{t}");
        }
        let decimals = (11 - t.abs().log10().floor() as i64).clamp(0, 300) as usize;
        let text = format!("{t:.decimals$}");
        let text = if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.')
        } else {
            &text
        };
        f.write_str(text)
    }
}

/// The refusal of an input for a model that has none.
pub(crate) fn no_input() -> Error {
    Error::Invalid {
        what: "input".into(),
        message: "the model has no input term (bu, bu_delay or du, model.md §12)".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_times_read_at_their_resolution() {
        assert_eq!(Time(0.001 * 2252.0).to_string(), "2.252");
        assert_eq!(Time(2.2520000000000002).to_string(), "2.252");
        assert_eq!(Time(-0.5).to_string(), "-0.5");
        assert_eq!(Time(1.7e12 + 0.25).to_string(), "1700000000000");
        assert_eq!(Time(10.0).to_string(), "10");
        assert_eq!(Time(0.0).to_string(), "0");
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(printable("15.8\u{6}5"), "15.8\\u{6}5");
        assert_eq!(printable("plain"), "plain");
    }
}
