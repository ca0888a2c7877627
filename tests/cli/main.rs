//! Integration tests of the `tdfilter` binary, a module per command (`scenario` for the
//! checks every command makes when it loads a scenario, `args` for the command line
//! itself, `every_command` for models run through several): golden files, the simulate ->
//! filter round trip, and one test for every bad input (message content, non-zero exit, no
//! panic, and no output file created or overwritten). One test binary: the helpers are in
//! `tests/common`.
//!
//! Regenerate the golden files with `UPDATE_GOLDEN=1 cargo test --test cli`.

#[path = "../common/mod.rs"]
mod common;

mod args;
mod compare;
mod every_command;
mod extend;
mod filter;
mod fit;
mod forecast;
mod plot;
mod scenario;
mod simulate;
