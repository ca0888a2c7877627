//! Input and output formats: the TOML scenario and the fitted scenario (feature `scenario`)
//! and CSV (feature `csv`).

#[cfg(feature = "csv")]
pub mod csv;
#[cfg(feature = "scenario")]
pub mod fitted;
#[cfg(feature = "scenario")]
pub mod scenario;
