//! `empathic eval paper`: every experiment on simulated cohorts shaped like the study,
//! one report beside the paper's numbers.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::cli::console::{check_out_folder, say};
use crate::cli::numbers;
use crate::experiments::Report;
use crate::experiments::paper::{PaperSettings, paper_report, run_paper};
use crate::mapping::config::Target;
use crate::mapping::run::RunSettings;
use crate::mapping::train::{Monitor, TrainEvent};
use crate::reactions::features::Stride;

/// Arguments of `empathic eval paper`. The defaults are the sizes that run in under 10
/// minutes on 2 cores (README, "eval paper"). Recorded (`OUT/slurm/command.json`) for
/// the cluster's tasks, without the cluster's own options.
#[derive(Debug, Clone, Args, Serialize, Deserialize)]
pub struct PaperArgs {
    /// Folder for the sessions, runs and reports (an interrupted run there is continued;
    /// reports already there are never overwritten).
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    pub(super) out: Option<PathBuf>,
    /// Seeds the populations, the trainings, the tie-breaks and the draws.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// Standard output as JSON instead of text: the result as one object.
    #[arg(long)]
    json: bool,
    /// Persons of each Robotaxi cohort (the study: 17).
    #[arg(long, value_name = "N", default_value_t = 17,
          value_parser = numbers::count(2_usize, 1000))]
    #[serde(alias = "subjects")]
    persons: usize,
    /// Study episodes the persons watch, 3 each (person i: episodes i, i+1, i+2).
    #[arg(long, value_name = "E", default_value_t = 20,
          value_parser = numbers::count(3_u32, 50))]
    episodes: u32,
    /// Persons watching the robot (the study: 14).
    #[arg(long, value_name = "N", default_value_t = 14,
          value_parser = numbers::count(1_usize, 1000))]
    #[serde(alias = "robot_subjects")]
    robot_persons: usize,
    /// Epochs per model, under the authors' schedule (theirs: 100).
    #[arg(long, value_name = "N", default_value_t = 100,
          value_parser = numbers::count(1_usize, 10_000))]
    epochs: usize,
    /// Final models per cohort; each subject's tau is the mean over them (the paper: 4).
    #[arg(long, value_name = "R", default_value_t = 4, value_parser = numbers::count(1_usize, 100))]
    repetitions: usize,
    /// Repetitions of each prior's draws (the paper: 100).
    #[arg(long, value_name = "N", default_value_t = 100,
          value_parser = numbers::count(1_usize, 10_000))]
    prior_repetitions: usize,
    /// H2's online trials per agent, one novel observer each (the paper: 10).
    #[arg(long, value_name = "N", default_value_t = 10,
          value_parser = numbers::count(1_u32, 1000))]
    online_trials: u32,
    #[command(flatten)]
    #[serde(skip)]
    pub(super) cluster: PaperCluster,
}

/// Spreading `eval paper` over a Slurm cluster.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Cluster (Slurm)")]
pub struct PaperCluster {
    /// Write the two cohorts' trainings as a Slurm job array (OUT/slurm/cohorts.sbatch,
    /// one task per cohort) and a final job that evaluates them and writes the report,
    /// instead of running here. The cohorts are simulated here first.
    #[arg(long, conflicts_with = "resume")]
    pub slurm: bool,
    /// Submit both jobs with sbatch and print their ids.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
    /// At most K array tasks running at once.
    #[arg(long, value_name = "K", default_value_t = 2, requires = "slurm",
          value_parser = numbers::count(1_usize, 10_000))]
    pub parallel: usize,
    /// The partition to submit to [default: the cluster's].
    #[arg(long, value_name = "NAME", requires = "slurm")]
    pub partition: Option<String>,
    /// Continue the Slurm run in DIR with its recorded options: evaluate the trained
    /// cohorts and write the report (what the final job runs).
    #[arg(long, value_name = "DIR", conflicts_with_all = [
        "out", "seed", "json", "persons", "episodes", "robot_persons", "epochs", "repetitions",
        "prior_repetitions", "online_trials",
    ])]
    pub resume: Option<PathBuf>,
    /// With --resume: simulate and train cohort I alone (0: paper-like, 1: null), what
    /// array task I runs.
    #[arg(long, value_name = "I", requires = "resume", value_parser = numbers::count(0_usize, 1000))]
    pub cohort: Option<usize>,
}

/// The experiments' settings the arguments give, checked.
pub(super) fn settings_of(args: &PaperArgs) -> PaperSettings {
    let training = RunSettings {
        repetitions: args.repetitions,
        max_epochs: args.epochs,
        ..RunSettings::paper(Target::Reward, args.seed)
    };
    PaperSettings {
        seed: args.seed,
        subjects: args.persons,
        episodes: args.episodes,
        robot_subjects: args.robot_persons,
        stride: Stride::DEFAULT,
        training,
        prior_repetitions: args.prior_repetitions,
        online_trials: args.online_trials as usize,
        rule: crate::inference::UpdateRule::BAYES,
    }
}

/// Runs every experiment here (the cohorts a cluster trained already are only opened)
/// and writes the report.
pub(super) fn run_here(args: &PaperArgs, out: &Path, settings: &PaperSettings) -> Result<ExitCode> {
    check_out_folder(out)?;
    let bar = ProgressBar::new(2 * (args.repetitions * args.epochs) as u64);
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {bar:30} {pos}/{len} epochs {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let sink = |event: TrainEvent| {
        if matches!(event, TrainEvent::Epoch { .. }) {
            bar.inc(1);
        }
    };
    let stage = |what: &str| bar.set_message(what.to_owned());
    let monitor = Monitor::new(&sink, None);
    let outcome = run_paper(settings, out, &stage, &monitor)
        .with_context(|| format!("running the paper's experiments in {}", out.display()))?;
    bar.finish_and_clear();
    let command = command_line(args, out);
    let json = serde_json::to_string_pretty(&outcome)? + "\n";
    let report = Report {
        markdown: paper_report(&outcome, &command),
        files: vec![("paper.json".to_owned(), json.clone())],
    };
    let path = report.write(out)?;
    if args.json {
        let mut value: serde_json::Value = serde_json::from_str(&json)?;
        value["report"] = serde_json::json!(path);
        value["command"] = serde_json::json!(command);
        say(&value.to_string());
    } else {
        eprintln!("SIMULATED cohorts; these are not human results");
        say(&format!(
            "H1 mean tau {:.3} (Wilcoxon p {}); null mean tau {:.3}; H3 tau-b {:.3} (p {:.4})",
            outcome.h1.outcome.mean_tau,
            outcome.h1.outcome.wilcoxon_p.map_or_else(|| "-".to_owned(), |p| format!("{p:.4}")),
            outcome.null.outcome.mean_tau,
            outcome.robot.tau,
            outcome.robot.p
        ));
        for counts in &outcome.online {
            let s = &counts.summary;
            say(&format!(
                "H2 {}: {}/{} above random (sign test p {:.4}), {} converged",
                counts.agent, s.beat_random, s.trials, s.beat_random_p, s.converged
            ));
        }
        say(&format!("report: {}", path.display()));
    }
    Ok(ExitCode::SUCCESS)
}

/// The command that reproduces this run, every size spelt out.
fn command_line(args: &PaperArgs, out: &Path) -> String {
    format!(
        "empathic eval paper --out {} --seed {} --persons {} --episodes {} --robot-persons {} \
         --epochs {} --repetitions {} --prior-repetitions {} --online-trials {}",
        out.display(),
        args.seed,
        args.persons,
        args.episodes,
        args.robot_persons,
        args.epochs,
        args.repetitions,
        args.prior_repetitions,
        args.online_trials
    )
}
