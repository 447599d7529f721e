//! `empathic eval`: the paper's experiments, each a report (Markdown and SVG figures)
//! or JSON.

mod robot;

use std::process::ExitCode;

use clap::{Args, Subcommand};

/// Arguments of `empathic eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(subcommand)]
    command: EvalCommand,
}

#[derive(Debug, Subcommand)]
enum EvalCommand {
    /// H3: rank robot sorting trajectories by the positivity of the reactions to them.
    Robot(robot::RobotArgs),
}

pub fn run(args: EvalArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        EvalCommand::Robot(args) => robot::run(&args),
    }
}
