//! Input and output formats: the TOML scenario (feature `scenario`) and CSV (feature `csv`).

#[cfg(feature = "csv")]
pub mod csv;
#[cfg(feature = "scenario")]
pub mod scenario;
