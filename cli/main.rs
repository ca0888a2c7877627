//! The `tdfilter` binary: parse the arguments, run, print errors. All logic is in the library.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = tdfilter_cli::Cli::parse();
    match tdfilter_cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
