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
    #[command(
        after_help = "Examples:\n  # An episode and the OpenFace CSV recorded while it was shown.\n  empathic session import --record ep2.record --openface-csv p07.csv --participant p07 --out lab\n  # A LabRecorder file.\n  empathic session import --xdf p07.xdf --out lab"
    )]
    Import(import::ImportArgs),
    /// Write a session's episode as `.record`, its features or windows as CSV, or the
    /// whole session as XDF.
    #[command(
        after_help = "Examples:\n  # A session as XDF (pyxdf, MNE-Python, EEGLAB).\n  empathic session export lab/p07-episode_2 --xdf p07.xdf\n  # Its episode as .record and its features as CSV.\n  empathic session export lab/p07-episode_2 --record ep2.record --features ep2.csv"
    )]
    Export(export::ExportArgs),
    /// Check sessions (session folders or sessions folders) and say what they hold.
    #[command(
        after_help = "Examples:\n  # What a lab's sessions hold, and which can train a mapping.\n  empathic session check lab sessions"
    )]
    Check(check::CheckArgs),
}

pub fn run(args: SessionArgs) -> Result<ExitCode> {
    match args.command {
        SessionCommand::Import(args) => import::run(&args),
        SessionCommand::Export(args) => export::run(&args),
        SessionCommand::Check(args) => check::run(&args),
    }
}
