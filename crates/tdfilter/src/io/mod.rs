//! Input and output formats: the TOML scenario (feature `scenario`), the fitted scenario
//! (feature `optimise`: a fit's) and CSV (feature `csv`).

#[cfg(feature = "csv")]
pub mod csv;
#[cfg(feature = "optimise")]
pub mod fitted;
#[cfg(feature = "scenario")]
pub mod scenario;
