//! `empathic eval paper --slurm | --resume OUT [--cohort I]`: the paper's two cohort
//! trainings (paper-like and null, independent of each other) as a Slurm job array, one
//! task per cohort, and a final job that evaluates them and writes the same report as
//! one machine's run of the same seed.
//!
//! ```text
//! OUT/slurm/command.json      the binary and the run's options, OUT absolute
//! OUT/slurm/cohorts.sbatch    the array: task I runs `eval paper --resume OUT --cohort I`
//! OUT/slurm/final.sbatch      `eval paper --resume OUT`, after the array has ended
//! OUT/slurm/logs/             each task's standard output and error
//! OUT/h1/, OUT/null/          what task 0 and task 1 write: sessions and run
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, Result, bail};
use serde::{Deserialize, Serialize};

use super::paper::{PaperArgs, PaperCluster, run_here, settings_of};
use crate::cluster::{self, ArrayAndGather, Job, TrainingWork};
use crate::experiments::paper::{
    COHORTS, PaperSettings, simulate_paper_cohort, train_paper_cohort,
};
use crate::mapping::run::{SLURM_DIR, SUMMARY_FILE};
use crate::mapping::train::{Monitor, TrainEvent};

const COMMAND_FILE: &str = "command.json";
const COHORTS_SCRIPT: &str = "cohorts.sbatch";
const FINAL_SCRIPT: &str = "final.sbatch";
const COHORTS_JOB: &str = "empathic-paper-cohorts";

/// What the jobs run: the binary and the options of the run.
#[derive(Debug, Serialize, Deserialize)]
struct Recorded {
    binary: PathBuf,
    paper: PaperArgs,
}

/// Simulates both cohorts here (sizing the requests from them), writes the job scripts,
/// and with `--submit` submits them.
pub(super) fn write_jobs(
    args: &PaperArgs,
    out: &Path,
    cluster: &PaperCluster,
    settings: &PaperSettings,
) -> Result<ExitCode> {
    let out = std::path::absolute(out).context("making the output folder absolute")?;
    let dir = out.join(SLURM_DIR);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let binary = std::env::current_exe().context("finding this program's path")?;
    let mut recorded = Recorded { binary: binary.clone(), paper: args.clone() };
    recorded.paper.out = Some(out.clone());
    let command_path = dir.join(COMMAND_FILE);
    std::fs::write(&command_path, serde_json::to_string_pretty(&recorded)? + "\n")
        .with_context(|| format!("writing {}", command_path.display()))?;
    let training = &settings.training;
    let mut works = Vec::new();
    for (index, name) in COHORTS.iter().enumerate() {
        let cohort = simulate_paper_cohort(settings, &out, index)
            .with_context(|| format!("simulating the {name} cohort"))?;
        works.push(TrainingWork::of_cohort(&cohort, training.repetitions, training.max_epochs));
    }
    // Every task asks for what the largest cohort needs.
    let work = works
        .into_iter()
        .max_by_key(|work| {
            let request = work.request(1);
            (request.minutes, request.memory_mb)
        })
        .context("eval paper has cohorts")?;
    let binary = binary.display().to_string();
    let out_word = out.display().to_string();
    let resume = [binary, "eval".into(), "paper".into(), "--resume".into(), out_word];
    let array = Job {
        name: COHORTS_JOB.to_owned(),
        array: Some((COHORTS.len(), cluster.parallel.clamp(1, COHORTS.len()))),
        request: work.request(1),
        partition: cluster.partition.clone(),
        logs: dir.join("logs"),
        command: resume.iter().cloned().chain(["--cohort".to_owned()]).collect(),
    };
    // The evaluation trains nothing; it is sized as one model's training at most.
    let gather = Job {
        name: "empathic-paper-final".to_owned(),
        array: None,
        request: TrainingWork { models: 1, ..work }.request(1),
        partition: cluster.partition.clone(),
        logs: dir.join("logs"),
        command: resume.to_vec(),
    };
    let jobs = ArrayAndGather {
        array,
        array_script: dir.join(COHORTS_SCRIPT),
        gather,
        gather_script: dir.join(FINAL_SCRIPT),
    };
    let labels = ("cohorts", "the evaluation and report");
    crate::cli::slurm::hand_to_slurm(&jobs, cluster.submit, labels, &out)
}

/// Trains cohort `cohort` (an array task), or evaluates the trained cohorts and writes
/// the report (the final job), with the options recorded in `dir`.
pub(super) fn resume(dir: &Path, cohort: Option<usize>) -> Result<ExitCode> {
    let command_path = dir.join(SLURM_DIR).join(COMMAND_FILE);
    let text = std::fs::read_to_string(&command_path).with_context(|| {
        format!(
            "{} holds no Slurm run of eval paper (no {SLURM_DIR}/{COMMAND_FILE}); continue a \
             local run by running its eval paper command again",
            dir.display()
        )
    })?;
    let recorded: Recorded = serde_json::from_str(&text).with_context(|| {
        format!("{}: not a recorded eval paper command", command_path.display())
    })?;
    // The folder given wins over the recorded one, so a run can move.
    let args = recorded.paper;
    let settings = settings_of(&args);
    if let Some(index) = cohort {
        return train_cohort(dir, &settings, index);
    }
    let missing: Vec<usize> = (0..COHORTS.len())
        .filter(|&index| !dir.join(COHORTS[index]).join("run").join(SUMMARY_FILE).is_file())
        .collect();
    if !missing.is_empty() {
        bail!(missing_cohorts(dir, &missing));
    }
    run_here(&args, dir, &settings)
}

fn train_cohort(out: &Path, settings: &PaperSettings, index: usize) -> Result<ExitCode> {
    let Some(name) = COHORTS.get(index) else {
        bail!(
            "--cohort {index} is not one of eval paper's {} cohorts (0 to {}: {})",
            COHORTS.len(),
            COHORTS.len() - 1,
            COHORTS.join(", ")
        );
    };
    let sink = |event: TrainEvent| {
        if let TrainEvent::ModelDone { job, best, .. } = event {
            let model = job.repetition.unwrap_or_default();
            note(&format!("cohort {name}: final model {model} kept epoch {}", best.epoch));
        }
    };
    let monitor = Monitor::new(&sink, None);
    train_paper_cohort(settings, out, index, &monitor)
        .with_context(|| format!("training the {name} cohort in {}", out.display()))?;
    note(&format!("cohort {name}: trained in {}", out.join(name).display()));
    Ok(ExitCode::SUCCESS)
}

fn missing_cohorts(dir: &Path, missing: &[usize]) -> String {
    let names: Vec<&str> = missing.iter().map(|&index| COHORTS[index]).collect();
    let script = dir.join(SLURM_DIR).join(COHORTS_SCRIPT);
    let verb = if missing.len() == 1 { "is" } else { "are" };
    format!(
        "{} of eval paper's {} cohort trainings {verb} not finished ({}: {}): their tasks \
         failed or have not run (logs: {}/{COHORTS_JOB}-I.err). Rerun just them with `{}`, \
         then `empathic eval paper --resume {}`",
        missing.len(),
        COHORTS.len(),
        cluster::array_list(missing),
        names.join(", "),
        dir.join(SLURM_DIR).join("logs").display(),
        cluster::rerun_tasks(&script, missing),
        cluster::shell_quote(&dir.display().to_string())
    )
}

fn note(text: &str) {
    crate::cli::console::warn(text);
}
