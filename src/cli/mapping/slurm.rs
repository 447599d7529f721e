//! `empathic train --slurm | --trial I | --resume RUN`: a random search spread over a
//! Slurm cluster as a job array, one task per trial, and a final job that merges the
//! trials and trains the final models, with the results of one machine's run.
//!
//! ```text
//! RUN/slurm/command.json        the binary and the run's options, absolute paths
//! RUN/slurm/search.sbatch       the array: task I runs `train ... --trial I`
//! RUN/slurm/final.sbatch        `train --resume RUN`, after the array has ended
//! RUN/slurm/logs/               each task's standard output and error
//! RUN/trials/trial-NNNN.json    what task NNNN saved
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use clap::{Parser, ValueEnum};
use serde::{Deserialize, Serialize};

use super::train::{OpenRun, TrainArgs, cancelled, note};
use crate::cluster::{self, ArrayAndGather, Job, TrainingWork};
use crate::mapping::MappingError;
use crate::mapping::run::{Prepared, SEARCH_FILE, SLURM_DIR, TRIALS_DIR, search_settings};
use crate::mapping::search::{SearchSettings, merge_trials, run_single_trial, search_header};
use crate::mapping::train::{Monitor, TrainEvent};

const COMMAND_FILE: &str = "command.json";
const SEARCH_SCRIPT: &str = "search.sbatch";
const FINAL_SCRIPT: &str = "final.sbatch";
const SEARCH_JOB: &str = "empathic-search";

/// What the jobs run: the binary and the options of the run, paths made absolute.
#[derive(Debug, Serialize, Deserialize)]
struct Recorded {
    binary: PathBuf,
    train: Vec<String>,
}

/// `train` parsed from recorded options.
#[derive(Debug, Parser)]
#[command(name = "empathic train")]
struct RecordedTrain {
    #[command(flatten)]
    args: TrainArgs,
}

/// Writes the job scripts (and submits them with `--submit`).
pub(super) fn write_jobs(args: &TrainArgs, run: &OpenRun) -> anyhow::Result<ExitCode> {
    if let Prepared::Finished(_) = run.prepared {
        note(&format!("{} holds this run, finished already: nothing to submit", run.out.display()));
        return Ok(ExitCode::SUCCESS);
    }
    let settings = search_of(run)?;
    let out = std::path::absolute(&run.out).context("making the output folder absolute")?;
    let dir = out.join(SLURM_DIR);
    let recorded = Recorded {
        binary: std::env::current_exe().context("finding this program's path")?,
        train: recorded_options(args)?,
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let command_path = dir.join(COMMAND_FILE);
    let text = serde_json::to_string_pretty(&recorded)? + "\n";
    std::fs::write(&command_path, text)
        .with_context(|| format!("writing {}", command_path.display()))?;
    let folds = search_header(&run.cohort, &settings)?.folds.len();
    // A trial trains a model per fold.
    let work = TrainingWork::of_cohort(&run.cohort, folds, run.spec.settings.max_epochs);
    let binary = recorded.binary.display().to_string();
    let mut task = vec![binary.clone(), "train".to_owned()];
    task.extend(recorded.train.iter().cloned());
    task.push("--trial".to_owned());
    let search = Job {
        name: SEARCH_JOB.to_owned(),
        array: Some((settings.trials, args.cluster.parallel.clamp(1, settings.trials))),
        request: work.request(1),
        partition: args.cluster.partition.clone(),
        logs: dir.join("logs"),
        command: task,
    };
    let repetitions = run.spec.settings.repetitions;
    let final_job = Job {
        name: "empathic-final".to_owned(),
        array: None,
        request: TrainingWork { models: repetitions.div_ceil(2), ..work }.request(2),
        partition: args.cluster.partition.clone(),
        logs: dir.join("logs"),
        command: vec![binary, "train".to_owned(), "--resume".to_owned(), out.display().to_string()],
    };
    let jobs = ArrayAndGather {
        array: search,
        array_script: dir.join(SEARCH_SCRIPT),
        gather: final_job,
        gather_script: dir.join(FINAL_SCRIPT),
    };
    let labels = ("search", "the merge and final models");
    crate::cli::slurm::hand_to_slurm(&jobs, args.cluster.submit, labels, &out)
}

/// Runs one trial alone and saves it (an array task).
pub(super) fn run_task(run: &OpenRun, trial: usize) -> anyhow::Result<ExitCode> {
    if let Prepared::Finished(_) = run.prepared {
        note(&format!("{} holds this run, finished already", run.out.display()));
        return Ok(ExitCode::SUCCESS);
    }
    let settings = search_of(run)?;
    let sink = |event: TrainEvent| {
        if let TrainEvent::ModelDone { job, best, .. } = event {
            let fold = job.fold.unwrap_or_default();
            note(&format!("trial {trial} fold {fold}: kept epoch {}", best.epoch));
        }
    };
    let monitor = Monitor::new(&sink, Some(&run.cancel));
    let dir = run.out.join(TRIALS_DIR);
    match run_single_trial(&run.cohort, &settings, trial, &dir, &monitor) {
        Ok(result) => {
            note(&format!(
                "trial {trial}: mean validation {:.4}, saved in {}",
                result.mean_validation,
                dir.display()
            ));
            Ok(ExitCode::SUCCESS)
        }
        Err(MappingError::Cancelled) => Ok(cancelled(&run.out)),
        Err(error) => Err(error).with_context(|| format!("running trial {trial}")),
    }
}

/// Merges the trials the tasks saved and trains the final models (the final job).
pub(super) fn resume(run_dir: &Path) -> anyhow::Result<ExitCode> {
    let command_path = run_dir.join(SLURM_DIR).join(COMMAND_FILE);
    let text = std::fs::read_to_string(&command_path).with_context(|| {
        format!(
            "{} holds no Slurm run (no {SLURM_DIR}/{COMMAND_FILE}); continue another run by \
             running its train command again",
            run_dir.display()
        )
    })?;
    let recorded: Recorded = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a recorded train command", command_path.display()))?;
    let words = std::iter::once("empathic train".to_owned()).chain(recorded.train);
    let mut args = RecordedTrain::try_parse_from(words)
        .with_context(|| format!("{}: the recorded options", command_path.display()))?
        .args;
    // The folder given wins over the recorded one, so a run can move.
    args.output.out = Some(run_dir.to_owned());
    let run = OpenRun::open(&args)?;
    if let Prepared::Continued = run.prepared {
        let settings = search_of(&run)?;
        let results = run.out.join(SEARCH_FILE);
        let merged = merge_trials(&run.cohort, &settings, &results, &run.out.join(TRIALS_DIR))?;
        if !merged.missing.is_empty() {
            bail!(missing_trials(run_dir, &merged.missing, settings.trials));
        }
        note(&format!("merged {} trials into {}", merged.merged.len(), results.display()));
    }
    run.train(false)
}

fn missing_trials(run_dir: &Path, missing: &[usize], trials: usize) -> String {
    let list = cluster::array_list(missing);
    let script = run_dir.join(SLURM_DIR).join(SEARCH_SCRIPT);
    let verb = if missing.len() == 1 { "is" } else { "are" };
    format!(
        "{} of the search's {trials} trials {verb} missing ({list}): their tasks failed or \
         have not run (logs: {}/{SEARCH_JOB}-I.err). Rerun just them with `{}`, then \
         `empathic train --resume {}`",
        missing.len(),
        run_dir.join(SLURM_DIR).join("logs").display(),
        cluster::rerun_tasks(&script, missing),
        cluster::shell_quote(&run_dir.display().to_string())
    )
}

fn search_of(run: &OpenRun) -> anyhow::Result<SearchSettings> {
    search_settings(&run.cohort, &run.spec.settings)
        .context("this run has no search (--search N): there are no trials to spread")
}

/// The run's options as arguments of `train`, paths absolute, without the cluster's.
fn recorded_options(args: &TrainArgs) -> anyhow::Result<Vec<String>> {
    let (data, protocol) = (&args.data, &args.protocol);
    let absolute = |path: &PathBuf| -> anyhow::Result<String> {
        Ok(std::path::absolute(path)
            .with_context(|| format!("making {} absolute", path.display()))?
            .display()
            .to_string())
    };
    let mut words = vec!["--sessions".to_owned()];
    for path in &data.sessions {
        words.push(absolute(path)?);
    }
    let mut option = |name: &str, value: String| {
        words.push(format!("--{name}"));
        words.push(value);
    };
    option("stride", data.stride.to_string());
    option("target", value_name(&data.target));
    option("rollouts", data.rollouts.to_string());
    option("horizon", data.horizon.to_string());
    option("seed", protocol.seed.to_string());
    option("repetitions", protocol.repetitions.to_string());
    if let Some(trials) = protocol.search {
        option("search", trials.to_string());
    }
    if let Some(epochs) = protocol.epochs {
        option("epochs", epochs.to_string());
    }
    if let Some(patience) = protocol.patience {
        option("patience", patience.to_string());
    }
    if let Some(ablation) = protocol.ablation {
        option("ablation", value_name(&ablation));
    }
    let out = args.output.out.as_ref().context("--out DIR is needed")?;
    option("out", absolute(out)?);
    if data.include_aborted {
        words.push("--include-aborted".to_owned());
    }
    if data.reactions != super::train::ReactionsArg::Live {
        words.push("--reactions".to_owned());
        words.push(value_name(&data.reactions));
    }
    Ok(words)
}

fn value_name(value: &impl ValueEnum) -> String {
    value.to_possible_value().map(|v| v.get_name().to_owned()).unwrap_or_default()
}
