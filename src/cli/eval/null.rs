//! `empathic eval null`: the null control, H1 on simulated persons whose reactions
//! ignore events.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;

use super::shared::{BeliefArgs, write_ranking};
use crate::cli::console::check_out_folder;
use crate::cli::numbers;
use crate::experiments::{self, NullSettings};
use crate::mapping::config::Target;
use crate::mapping::run::RunSettings;
use crate::mapping::train::Monitor;
use crate::reactions::features::Stride;

/// Arguments of `empathic eval null`.
#[derive(Debug, Args)]
pub struct NullArgs {
    /// Simulated persons (each watches 3 episodes, as in the study).
    #[arg(long, value_name = "N", default_value_t = 17,
          value_parser = numbers::count(1_usize, 1000))]
    pub persons: usize,
    /// Fresh study-agent episodes the persons watch (person i: episodes i, i+1, i+2).
    #[arg(long, value_name = "E", default_value_t = 6,
          value_parser = numbers::count(3_usize, 1000))]
    pub episodes: usize,
    /// Steps per episode.
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = numbers::count(1_u32, 10_000))]
    pub steps: u32,
    /// Epochs per model [default: 100, the authors' schedule].
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 10_000))]
    pub epochs: Option<usize>,
    /// Final models.
    #[arg(long, value_name = "R", default_value_t = 4, value_parser = numbers::count(1_usize, 100))]
    pub repetitions: usize,
    /// Raw OpenFace rows per pooled frame.
    #[arg(long, value_name = "ROWS", default_value_t = Stride::DEFAULT.rows(),
          value_parser = numbers::count(1_usize, 1000))]
    pub stride: usize,
    #[command(flatten)]
    pub belief: BeliefArgs,
    /// Folder for the sessions (`sessions/`), the run (`run/`) and report.md; an
    /// interrupted run there is continued.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Standard output as JSON instead of text: the result as one object.
    #[arg(long)]
    pub json: bool,
}

pub(super) fn run(args: &NullArgs) -> Result<ExitCode> {
    check_out_folder(&args.out)?;
    let rule = args.belief.rule()?;
    let mut training = RunSettings::paper(Target::Reward, args.belief.seed);
    training.repetitions = args.repetitions;
    if let Some(epochs) = args.epochs {
        training.max_epochs = epochs;
    }
    let settings = NullSettings {
        subjects: args.persons,
        episodes: args.episodes,
        steps: args.steps,
        seed: args.belief.seed,
        stride: Stride::new(args.stride)?,
        training,
    };
    let quiet = |_| {};
    let monitor = Monitor::new(&quiet, None);
    eprintln!(
        "null control: training on a null-difficulty simulated cohort in {}",
        args.out.display()
    );
    let (run, cohort) = experiments::null_control(&settings, &args.out, &monitor)
        .with_context(|| format!("running the null control in {}", args.out.display()))?;
    let mut report = experiments::rank_run(&run, &cohort, rule, args.belief.seed)?;
    report.conclusion = Some(experiments::null_verdict(&report.outcome));
    let title = "Null control: H1 on reactions independent of events";
    write_ranking(&report, title, &args.out, args.json)
}
