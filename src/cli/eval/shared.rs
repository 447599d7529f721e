//! What several experiments take and give: a trained run with its sessions, the belief
//! update, where the report goes, and a ranking report written and said.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use crate::cli::console::{LeftOut, say};
use crate::cli::numbers;
use crate::experiments::{RankingReport, TrainedRun, ranking_report};
use crate::inference::UpdateRule;
use crate::mapping::dataset::Cohort;
use crate::reactions::features::Stride;
use crate::session::SessionSet;

/// A trained run and the sessions it was trained on.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// A `train` output folder: its final models and the holdout episodes in run.json.
    #[arg(long, value_name = "RUN")]
    pub model: PathBuf,
    /// The sessions (or sessions folders) the run was trained on.
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub sessions: Vec<PathBuf>,
}

/// How the belief is updated.
#[derive(Debug, Args)]
#[command(next_help_heading = "Inference")]
pub struct BeliefArgs {
    /// Tempering exponent: P(m) ∝ P(m) · P(m(q) | x)^beta [default: 1, the Bayesian update].
    #[arg(long, value_name = "B", conflicts_with = "rule")]
    pub beta: Option<f64>,
    /// One of the authors' rules instead of --beta.
    #[arg(long, value_enum)]
    pub rule: Option<RuleArg>,
    /// Seed of the MAP tie-breaks (and of the draws, where there are any).
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    pub seed: u64,
}

/// The authors' update rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RuleArg {
    /// `test_facs.py`: log-likelihoods / 100, i.e. beta = 0.01.
    AuthorsOffline,
    /// `reward_learning_agent.py`: belief x exp(P).
    AuthorsOnline,
}

impl BeliefArgs {
    pub(super) fn rule(&self) -> Result<UpdateRule> {
        Ok(match (self.rule, self.beta) {
            (Some(RuleArg::AuthorsOffline), _) => UpdateRule::AUTHORS_OFFLINE,
            (Some(RuleArg::AuthorsOnline), _) => UpdateRule::AuthorsOnline,
            (None, Some(beta)) => UpdateRule::tempered(beta).context("--beta")?,
            (None, None) => UpdateRule::BAYES,
        })
    }
}

/// Where the report goes and how the result is printed.
#[derive(Debug, Args)]
#[command(next_help_heading = "Output")]
pub struct ReportArgs {
    /// Folder for report.md and its figures (created; existing reports are never
    /// overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Standard output as JSON instead of text: the result as one object.
    #[arg(long)]
    pub json: bool,
}

/// Opens the run and rebuilds its cohort from the sessions, at the run's stride, with
/// the sessions left out.
pub(super) fn open_run(args: &ModelArgs) -> Result<(TrainedRun, Cohort, LeftOut)> {
    let run = TrainedRun::open(&args.model)?;
    let stride = Stride::new(run.spec.stride)
        .with_context(|| format!("{}: the run's stride", args.model.display()))?;
    let set = SessionSet::open(&args.sessions).context("reading the sessions")?;
    let (cohort, skipped) = set.mapping_cohort(stride);
    let left_out = LeftOut::new(skipped.iter().map(|r| format!("left out: {r}")).collect());
    Ok((run, cohort, left_out))
}

pub(super) fn write_ranking(
    report: &RankingReport,
    title: &str,
    out: &Path,
    json: bool,
) -> Result<ExitCode> {
    let path = ranking_report(report, title)?.write(out)?;
    if json {
        let mut value = serde_json::to_value(report).context("writing the result as JSON")?;
        value["report"] = serde_json::json!(path);
        say(&value.to_string());
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!("{}", report.data);
    for subject in &report.outcome.subjects {
        say(&format!("{}: tau {:.3}", subject.id, subject.tau));
    }
    let p = report
        .outcome
        .wilcoxon_p
        .map_or_else(|| "not computable".to_owned(), |p| format!("{p:.4}"));
    say(&format!(
        "mean tau {:.3}, Wilcoxon p (one-sided) {p}; {}",
        report.outcome.mean_tau, report.rule
    ));
    if let Some(conclusion) = &report.conclusion {
        say(conclusion);
    }
    say(&format!("report: {}", path.display()));
    Ok(ExitCode::SUCCESS)
}
