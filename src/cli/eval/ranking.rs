//! `empathic eval ranking` (H1): the reward ranking inferred from each subject's
//! holdout reactions, against the truth.

use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use super::shared::{BeliefArgs, ModelArgs, ReportArgs, open_run, write_ranking};
use crate::cli::console::check_out_folder;
use crate::experiments;

/// Arguments of `empathic eval ranking`.
#[derive(Debug, Args)]
pub struct RankingArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub belief: BeliefArgs,
    #[command(flatten)]
    pub report: ReportArgs,
}

pub(super) fn run(args: &RankingArgs) -> Result<ExitCode> {
    check_out_folder(&args.report.out)?;
    let rule = args.belief.rule()?;
    let (run, cohort, left_out) = open_run(&args.model)?;
    let report = left_out.after(experiments::rank_run(&run, &cohort, rule, args.belief.seed))?;
    let title = "H1: reward ranking on holdout episodes";
    write_ranking(&report, title, &args.report.out, args.report.json)
}
