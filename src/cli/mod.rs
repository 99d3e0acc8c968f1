//! The `orrery` command line.
//!
//! [`run`] parses the arguments ([`args`]), runs one subcommand
//! ([`commands`]) and turns its [`CliError`] into a message on stderr and exit
//! status 1 (clap itself exits with 2 on usage errors). Nothing here panics on
//! user input: every file, name and number from the user is checked and
//! reported.

mod args;
mod commands;
mod diagram;
mod error;
mod latex;
mod model;
mod output;

use clap::Parser;
use std::process::ExitCode;

pub use error::CliError;

/// Runs the command line and returns the process exit status.
pub fn run() -> ExitCode {
    let cli = args::Cli::parse();
    match commands::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            e.report();
            ExitCode::from(1)
        }
    }
}
