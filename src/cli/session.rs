//! `empathic session import|export|check`: bringing sessions in, writing them out in
//! other formats, and checking them; one file per subcommand (`import`, `export`,
//! `check`).

mod check;
mod export;
mod import;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Subcommand};

/// Arguments of `empathic session`.
#[derive(Debug, Args)]
pub struct SessionArgs {
    #[command(subcommand)]
    command: SessionCommand,
}

#[derive(Debug, Subcommand)]
enum SessionCommand {
    /// Make a session from a `.record` episode (or a robot trajectory) and a separately
    /// recorded OpenFace CSV, or from an XDF file (LabRecorder's, or one we exported).
    Import(import::ImportArgs),
    /// Write a session's episode as `.record`, its features or windows as CSV, or the
    /// whole session as XDF.
    Export(export::ExportArgs),
    /// Check sessions (session folders or sessions folders) and say what they hold.
    Check(check::CheckArgs),
}

pub fn run(args: SessionArgs) -> Result<ExitCode> {
    match args.command {
        SessionCommand::Import(args) => import::run(&args),
        SessionCommand::Export(args) => export::run(&args),
        SessionCommand::Check(args) => check::run(&args),
    }
}
