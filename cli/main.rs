//! The `tdfilter` binary: parse the arguments, run, print errors. All logic is in the library.
//!
//! Exit status: 0 on success (and when standard output is closed early by its reader, as
//! by `| head`), 1 on an error, 2 on a usage error (clap), 128 + n on signal n (temporary
//! files removed first).

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = tdfilter_cli::Cli::parse();
    if let Err(e) = tdfilter_cli::output::install_signal_cleanup() {
        tdfilter_cli::note!("warning: {e:#}");
    }
    match tdfilter_cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if tdfilter_cli::output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            tdfilter_cli::note!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
