//! `empathic eval online` (H2): novel simulated observers watch the belief-driven agent
//! for one episode each on a simulated clock, beside the random policy.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use crate::cli::checkpoints::Models;
use crate::cli::console::{check_out_folder, print_stdout};
use crate::cli::numbers;
use crate::experiments::{
    OnlineEvaluation, OnlineSpec, novel_observers, online_experiment, online_report,
};
use crate::inference::UpdateRule;
use crate::online::OnlineAgent;
use crate::reactions::observer::Difficulty;
use crate::robotaxi::EpisodeConfig;

/// Arguments of `empathic eval online`.
#[derive(Debug, Args)]
pub struct OnlineArgs {
    /// A `train` output folder (its first final model: the paper trained one mapping for
    /// H2) or one checkpoint file (ours or the authors' `.pth`) [default: the checkpoint
    /// bundled with empathic].
    #[arg(long, value_name = "RUN|FILE")]
    model: Option<PathBuf>,
    /// Trials: person i of the observers watches trial i.
    #[arg(long, value_name = "N", default_value_t = 10,
          value_parser = numbers::count(1_u32, 1000))]
    trials: u32,
    /// Trial i plays the fields of episode seed S + i (those of `robotaxi run --seed`).
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// Seed of the observers' simulated population [default: one above the largest seed
    /// of the populations the mapping was trained on]; a training population is refused.
    #[arg(long, value_name = "S", value_parser = numbers::seed)]
    population_seed: Option<u64>,
    /// The observers' difficulty [default: the training data's, else paper-like].
    #[arg(long, value_name = "D")]
    difficulty: Option<Difficulty>,
    /// Who learns: the principled loop, the authors' online agent (its timing, exp(P)
    /// update, re-choice and planners), or both on the same observers and fields, side by
    /// side in one report.
    #[arg(long, value_enum, default_value_t = AgentArg::Principled)]
    agent: AgentArg,
    /// Tempering exponent of the principled loop's update: P(m) ∝ P(m) · P(m(q) | x)^beta.
    #[arg(long, value_name = "B", default_value_t = 1.0)]
    beta: f64,
    /// Steps per episode.
    #[arg(long, value_name = "N", default_value_t = EpisodeConfig::STUDY.steps,
          value_parser = numbers::count(1_u32, 10_000))]
    steps: u32,
    /// Standard output as JSON instead of text: the result as one object (counts,
    /// per-trial results, settings).
    #[arg(long)]
    json: bool,
    /// Folder for report.md, its figures (SVG) and one CSV per trial (created; existing
    /// reports are never overwritten).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// The agents of `--agent`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AgentArg {
    Principled,
    Authors,
    Both,
}

impl AgentArg {
    fn agents(self) -> Vec<OnlineAgent> {
        match self {
            Self::Principled => vec![OnlineAgent::Principled],
            Self::Authors => vec![OnlineAgent::Authors],
            Self::Both => vec![OnlineAgent::Principled, OnlineAgent::Authors],
        }
    }
}

pub fn run(args: &OnlineArgs) -> Result<ExitCode> {
    check_out_folder(&args.out)?;
    let models = Models::load(args.model.as_deref())?;
    let Some(checkpoint) = models.checkpoints.first() else {
        anyhow::bail!("{}: no model to run", models.description);
    };
    let model = if models.checkpoints.len() > 1 {
        format!("the first of {}", models.description)
    } else {
        models.description.clone()
    };
    let observers =
        novel_observers(checkpoint.meta.data.as_ref(), args.population_seed, args.difficulty)?;
    let spec = OnlineSpec {
        agents: args.agent.agents(),
        rule: UpdateRule::tempered(args.beta).context("--beta")?,
        steps: args.steps,
        ..OnlineSpec::paper(args.trials as usize, args.seed, observers)
    };
    let evaluation = online_experiment(checkpoint, models.stride.rows(), &model, &spec)
        .context("running the online trials")?;
    let report = online_report(&evaluation)?.write(&args.out)?;
    let text = if args.json {
        let mut value = serde_json::to_value(&evaluation).context("writing the result as JSON")?;
        value["report"] = serde_json::json!(report);
        format!("{value}\n")
    } else {
        let mut text = summary(&evaluation);
        let _ = writeln!(text, "report: {}", report.display());
        text
    };
    print_stdout("result", |out| out.write_all(text.as_bytes()))
}

/// The counts, one line per agent, after who watched.
fn summary(evaluation: &OnlineEvaluation) -> String {
    let mut text = format!("{}\n", evaluation.observers.statement);
    for run in &evaluation.runs {
        let s = &run.summary;
        let _ = writeln!(
            text,
            "{}: {}\n  above random {}/{} (sign test p = {:.4}), positive {}/{}, significantly above \
             random {}/{} (p = {:.4}), passenger-first highest {}/{}, converged {}/{}; mean \
             return {:.1} against random {:.1}",
            run.agent,
            run.description,
            s.beat_random,
            s.trials,
            s.beat_random_p,
            s.positive_return,
            s.trials,
            s.significantly_above_random,
            s.trials,
            s.significantly_above_random_p,
            s.passenger_first_highest,
            s.trials,
            s.converged,
            s.trials,
            s.mean_return,
            s.mean_random_return
        );
    }
    let paper = &evaluation.paper;
    let _ = writeln!(
        text,
        "the paper ({} human trials): above random {}, positive {}, significantly above {} \
         (p = {}), passenger-first highest {}, converged {}",
        paper.trials,
        paper.beat_random,
        paper.positive_return,
        paper.significantly_above_random,
        paper.p,
        paper.passenger_first_highest,
        paper.converged
    );
    text
}
