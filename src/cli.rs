//! The command line: parses arguments and runs the chosen job.

use std::process::ExitCode;

use clap::Parser;

/// Learning from implicit human feedback: Robotaxi, reactions, reward inference.
#[derive(Debug, Parser)]
#[command(name = "empathic", version, about)]
pub struct Cli {}

/// Runs the command line and returns the process's exit status.
pub fn main() -> ExitCode {
    let _cli = Cli::parse();
    ExitCode::SUCCESS
}
