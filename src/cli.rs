//! The command line: parses arguments and runs the chosen job.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod features;
pub mod simulate;

/// Learning from implicit human feedback: Robotaxi, reactions, reward inference.
#[derive(Debug, Parser)]
#[command(name = "empathic", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compute the model's pooled feature frames from an OpenFace CSV.
    Features(features::FeaturesArgs),
    /// Generate data from simulated participants.
    Simulate(simulate::SimulateArgs),
}

/// Runs the command line and returns the process's exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => Ok(ExitCode::SUCCESS),
        Some(Command::Features(args)) => features::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
    };
    result.unwrap_or_else(|error| {
        eprintln!("error: {error:#}");
        ExitCode::from(2)
    })
}
