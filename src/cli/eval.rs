//! `empathic eval <experiment>`: the paper's experiments. Each subcommand parses its
//! arguments, runs the experiment in [`crate::experiments`], prints the result (one JSON
//! object with `--json`) and writes its Markdown report.
//!
//! One file per experiment: `ranking` (H1), `priors`, `proxy`, `null`, `robot` (H3),
//! `online` (H2) and `paper` (all of them; `slurm` spreads it over a cluster). What
//! several take and give is in `shared`.

mod null;
mod online;
mod paper;
mod priors;
mod proxy;
mod ranking;
mod robot;
mod shared;
mod slurm;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Subcommand};

use paper::PaperArgs;

/// Arguments of `empathic eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(subcommand)]
    pub command: EvalCommand,
}

#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// H1: the reward ranking inferred from each subject's holdout reactions, Kendall tau
    /// against the truth, Wilcoxon test, tau against events (Fig. 5).
    #[command(
        after_help = "Examples:\n  # H1 on a run trained on the bundled sessions.\n  empathic eval ranking --model runs/bundled --sessions sessions --out reports/h1"
    )]
    Ranking(ranking::RankingArgs),
    /// Appx. I: MAP tau and KL(soft truth || belief) against events from 7 priors.
    #[command(
        after_help = "Examples:\n  # Appendix I on the same run.\n  empathic eval priors --model runs/bundled --sessions sessions --out reports/priors"
    )]
    Priors(priors::PriorsArgs),
    /// Sec. 5's human proxies: Kendall tau of the stored proxy.jsonl answers.
    #[command(
        after_help = "Examples:\n  # Score the proxy answers stored in a lab's sessions.\n  empathic eval proxy --sessions lab --out reports/proxy"
    )]
    Proxy(proxy::ProxyArgs),
    /// The null control: H1 on simulated persons whose reactions ignore events; its tau
    /// must be indistinguishable from 0.
    #[command(
        after_help = "Examples:\n  # The null control on 17 simulated persons.\n  empathic eval null --persons 17 --seed 1 --out reports/null"
    )]
    Null(null::NullArgs),
    /// H3: rank robot sorting trajectories by the positivity of the reactions to them.
    #[command(
        after_help = "Examples:\n  # H3 on a simulated robot cohort with the bundled model.\n  empathic eval robot --sessions robot --out reports/robot"
    )]
    Robot(robot::RobotArgs),
    /// Every experiment on SIMULATED cohorts shaped like the study (17 persons, 3 study
    /// episodes each; 14 robot observers; the null control), one report beside the
    /// paper's numbers.
    #[command(
        after_help = "Examples:\n  # Every experiment at the default sizes (under 10 minutes on 2 cores).\n  empathic eval paper --out reports/paper\n  # The same on a Slurm cluster.\n  empathic eval paper --out /shared/reports/paper --slurm --submit"
    )]
    Paper(PaperArgs),
    /// H2: novel simulated observers watch the belief-driven agent learn online, one
    /// episode each on a simulated clock, beside the random policy; the paper's counts.
    #[command(
        after_help = "Examples:\n  # H2 with the bundled model: 10 trials.\n  empathic eval online --trials 10 --out reports/online\n  # The authors' online agent beside ours.\n  empathic eval online --agent both --out reports/online-both"
    )]
    Online(online::OnlineArgs),
}

pub fn run(args: EvalArgs) -> Result<ExitCode> {
    match args.command {
        EvalCommand::Ranking(args) => ranking::run(&args),
        EvalCommand::Priors(args) => priors::run(&args),
        EvalCommand::Proxy(args) => proxy::run(&args),
        EvalCommand::Null(args) => null::run(&args),
        EvalCommand::Robot(args) => robot::run(&args),
        EvalCommand::Paper(args) => paper(&args),
        EvalCommand::Online(args) => online::run(&args),
    }
}

/// `eval paper`: here, as a Slurm job array, or a task or final job of one.
fn paper(args: &PaperArgs) -> Result<ExitCode> {
    if let Some(dir) = &args.cluster.resume {
        return slurm::resume(dir, args.cluster.cohort);
    }
    let Some(out) = args.out.as_deref() else {
        anyhow::bail!("eval paper needs --out DIR, the folder for its sessions, runs and report");
    };
    let settings = paper::settings_of(args);
    if args.cluster.slurm {
        return slurm::write_jobs(args, out, &args.cluster, &settings);
    }
    paper::run_here(args, out, &settings)
}
