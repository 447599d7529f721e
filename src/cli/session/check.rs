//! `empathic session check`: sessions (or sessions folders) checked, and what they
//! hold said.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use crate::cli::console::{say, show};
use crate::session::check::check;

#[derive(Debug, Args)]
pub(super) struct CheckArgs {
    /// Session folders or sessions folders.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Standard output as JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub(super) fn run(args: &CheckArgs) -> Result<ExitCode> {
    let report = check(&args.dirs)?;
    if args.json {
        say(&serde_json::to_string_pretty(&report)?);
    } else {
        show(&report.to_string());
    }
    Ok(if report.all_usable() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
