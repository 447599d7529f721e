//! Work spread over a Slurm cluster: job scripts for independent tasks (a job array, one
//! task per search trial) and the job that gathers their results, their time and memory
//! requests, and submission with `sbatch`.
//!
//! The tool schedules nothing itself: Slurm runs each task where it likes, every task
//! writes only its own files, and the gathering job depends on the array.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::mapping::dataset::Cohort;
use crate::reactions::features::PooledFrame;

/// Training samples per second of one core, measured by `cargo bench --bench mapping`
/// (`mapping_train/step_batch8`, release build, the paper's network at batch 8; README).
pub const MEASURED_SAMPLES_PER_SECOND: f64 = 6_800.0;
/// Requests are this many times the estimate: a shared node is slower than the bench,
/// and a task killed at its limit loses all its work.
const TIME_MARGIN: f64 = 3.0;
/// Reading the sessions and building the cohort before training starts.
const STARTUP_SECONDS: f64 = 60.0;
/// Peak resident memory of one trial on a 17-person cohort (51 sessions), 153 MB
/// measured with `/usr/bin/time -v empathic train ... --trial 0` (README, "On a Slurm
/// cluster"); the cohort's features are added per run.
const MEASURED_TRIAL_MEMORY_MB: u64 = 150;

/// What can go wrong writing or submitting a job.
#[derive(Debug, thiserror::Error)]
pub enum ClusterError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("running sbatch: {0} (is Slurm installed and this a submit host?)")]
    Sbatch(std::io::Error),
    #[error("sbatch refused {script}: {message}")]
    Refused { script: PathBuf, message: String },
}

/// The compute a task asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Request {
    pub cpus: usize,
    pub minutes: u64,
    pub memory_mb: u64,
}

/// The work of one model's training, to size a request from measured figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingWork {
    /// Models trained one after the other in the task (a trial's folds).
    pub models: usize,
    pub epochs: usize,
    /// Samples each model sees per epoch (training, test and validation together).
    pub samples_per_epoch: usize,
    /// Bytes of the cohort's features held in memory.
    pub cohort_bytes: u64,
}

impl TrainingWork {
    /// `models` trained one after the other on `cohort`, each seeing every sample once
    /// per epoch for up to `epochs`.
    pub fn of_cohort(cohort: &Cohort, models: usize, epochs: usize) -> Self {
        let samples = cohort.episodes.iter().map(|episode| episode.events.len()).sum();
        let frames: usize = cohort.episodes.iter().map(|episode| episode.frames.len()).sum();
        Self {
            models,
            epochs,
            samples_per_epoch: samples,
            cohort_bytes: (frames * std::mem::size_of::<PooledFrame>()) as u64,
        }
    }

    /// A request of `cpus` cores for this work, with the margins above.
    pub fn request(&self, cpus: usize) -> Request {
        let samples = (self.models * self.epochs * self.samples_per_epoch) as f64;
        let seconds = STARTUP_SECONDS + TIME_MARGIN * samples / MEASURED_SAMPLES_PER_SECOND;
        let minutes = (seconds / 60.0).ceil().max(10.0) as u64;
        let memory_mb = 2 * (MEASURED_TRIAL_MEMORY_MB + self.cohort_bytes.div_ceil(1 << 20));
        Request { cpus, minutes, memory_mb }
    }
}

/// A batch job: one command, or one per array task (the task index appended).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    pub name: String,
    /// `Some((tasks, at_once))`: an array of `tasks` tasks, at most `at_once` running.
    pub array: Option<(usize, usize)>,
    pub request: Request,
    pub partition: Option<String>,
    /// Where Slurm writes each task's standard output and error.
    pub logs: PathBuf,
    /// The program and its arguments; an array task gets `$SLURM_ARRAY_TASK_ID` last.
    pub command: Vec<String>,
}

impl Job {
    /// The job as an sbatch script.
    pub fn script(&self) -> String {
        let mut text = String::from("#!/bin/bash\n");
        let mut directive = |line: String| {
            // Writing to a String cannot fail.
            let _ = writeln!(text, "#SBATCH {line}");
        };
        directive(format!("--job-name={}", self.name));
        let log_name = if self.array.is_some() { "%x-%a" } else { "%x-%j" };
        let logs = self.logs.display();
        directive(format!("--output={logs}/{log_name}.out"));
        directive(format!("--error={logs}/{log_name}.err"));
        if let Some((tasks, at_once)) = self.array {
            directive(format!("--array=0-{}%{}", tasks.saturating_sub(1), at_once.max(1)));
        }
        directive(format!("--cpus-per-task={}", self.request.cpus));
        directive(format!("--mem={}M", self.request.memory_mb));
        directive(format!("--time={}", slurm_time(self.request.minutes)));
        if let Some(partition) = &self.partition {
            directive(format!("--partition={partition}"));
        }
        text.push_str("set -euo pipefail\n");
        text.push_str("export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n");
        let mut words: Vec<String> = self.command.iter().map(|word| shell_quote(word)).collect();
        if self.array.is_some() {
            words.push("\"$SLURM_ARRAY_TASK_ID\"".to_owned());
        }
        text.push_str("exec ");
        text.push_str(&words.join(" "));
        text.push('\n');
        text
    }

    /// Writes the script to `path` (and creates the log folder), executable.
    pub fn write(&self, path: &Path) -> Result<(), ClusterError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| ClusterError::Io { path, source }
        };
        std::fs::create_dir_all(&self.logs).map_err(io(&self.logs))?;
        std::fs::write(path, self.script()).map_err(io(path))?;
        set_executable(path).map_err(io(path))
    }
}

/// A job array and the job that gathers its tasks' results once the array has ended,
/// their scripts side by side.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArrayAndGather {
    pub array: Job,
    pub array_script: PathBuf,
    pub gather: Job,
    pub gather_script: PathBuf,
}

/// The ids sbatch gave the two jobs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    pub array: String,
    pub gather: String,
}

impl ArrayAndGather {
    /// Writes both scripts; what was written, for the user.
    pub fn write(&self) -> Result<String, ClusterError> {
        self.array.write(&self.array_script)?;
        self.gather.write(&self.gather_script)?;
        let (tasks, at_once) = self.array.array.unwrap_or((1, 1));
        let request = self.array.request;
        Ok(format!(
            "wrote {} ({tasks} tasks, at most {at_once} at once, each {} CPU, {} MB, {} min) \
             and {}",
            self.array_script.display(),
            request.cpus,
            request.memory_mb,
            request.minutes,
            self.gather_script.display()
        ))
    }

    /// The shell command that submits both by hand.
    pub fn submit_command(&self) -> String {
        format!(
            "jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
            shell_quote(&self.array_script.display().to_string()),
            shell_quote(&self.gather_script.display().to_string())
        )
    }

    /// Submits the array, then the gathering job to start once the array has ended.
    pub fn submit(&self) -> Result<Submitted, ClusterError> {
        let array = submit(&self.array_script, None)?;
        let gather = submit(&self.gather_script, Some(&array))?;
        Ok(Submitted { array, gather })
    }
}

/// The command that reruns just the tasks `tasks` of the array job `script`.
pub fn rerun_tasks(script: &Path, tasks: &[usize]) -> String {
    format!("sbatch --array={} {}", array_list(tasks), shell_quote(&script.display().to_string()))
}

#[cfg(unix)]
fn set_executable(path: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
}

#[cfg(not(unix))]
fn set_executable(_path: &Path) -> std::io::Result<()> {
    Ok(())
}

/// Slurm's `D-HH:MM:SS` for a number of minutes.
fn slurm_time(minutes: u64) -> String {
    let (days, rest) = (minutes / (24 * 60), minutes % (24 * 60));
    format!("{days}-{:02}:{:02}:00", rest / 60, rest % 60)
}

/// `word` as one shell word.
pub fn shell_quote(word: &str) -> String {
    let plain = !word.is_empty()
        && word.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+%@".contains(c));
    if plain { word.to_owned() } else { format!("'{}'", word.replace('\'', "'\\''")) }
}

/// Submits `script` with `sbatch --parsable`, after the job `after` has ended (whatever
/// its tasks' outcome, so a gathering job can name the ones that failed); the job's id.
pub fn submit(script: &Path, after: Option<&str>) -> Result<String, ClusterError> {
    let mut sbatch = Command::new("sbatch");
    sbatch.arg("--parsable");
    if let Some(job) = after {
        sbatch.arg(format!("--dependency=afterany:{job}"));
    }
    let output = sbatch.arg(script).output().map_err(ClusterError::Sbatch)?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        return Err(ClusterError::Refused {
            script: script.to_owned(),
            message: format!("{} ({})", stderr.trim(), output.status),
        });
    }
    // `--parsable` prints `id` or `id;cluster`.
    let id = stdout.trim().split(';').next().unwrap_or_default().to_owned();
    if id.is_empty() {
        return Err(ClusterError::Refused {
            script: script.to_owned(),
            message: "sbatch printed no job id".to_owned(),
        });
    }
    Ok(id)
}

/// Task indices as sbatch's `--array` list, ranges joined (`0-2,5`).
pub fn array_list(tasks: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut index = 0;
    while let Some(&start) = tasks.get(index) {
        let mut end = start;
        while tasks.get(index + 1) == Some(&(end + 1)) {
            end += 1;
            index += 1;
        }
        parts.push(if end == start { start.to_string() } else { format!("{start}-{end}") });
        index += 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(array: Option<(usize, usize)>) -> Job {
        Job {
            name: "empathic-search".to_owned(),
            array,
            request: Request { cpus: 1, minutes: 75, memory_mb: 512 },
            partition: Some("short".to_owned()),
            logs: PathBuf::from("/runs/a b/slurm/logs"),
            command: vec![
                "/bin/empathic".to_owned(),
                "train".to_owned(),
                "--out".to_owned(),
                "/runs/a b".to_owned(),
            ],
        }
    }

    #[test]
    fn an_array_script_asks_for_every_task_and_passes_its_index() {
        let script = job(Some((40, 8))).script();
        let expected = "#!/bin/bash
#SBATCH --job-name=empathic-search
#SBATCH --output=/runs/a b/slurm/logs/%x-%a.out
#SBATCH --error=/runs/a b/slurm/logs/%x-%a.err
#SBATCH --array=0-39%8
#SBATCH --cpus-per-task=1
#SBATCH --mem=512M
#SBATCH --time=0-01:15:00
#SBATCH --partition=short
set -euo pipefail
export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"
exec /bin/empathic train --out '/runs/a b' \"$SLURM_ARRAY_TASK_ID\"
";
        assert_eq!(script, expected);
    }

    #[test]
    fn a_single_job_names_its_logs_by_job_id() {
        let script = job(None).script();
        assert!(script.contains("--output=/runs/a b/slurm/logs/%x-%j.out"));
        assert!(!script.contains("--array"));
        assert!(script.ends_with("exec /bin/empathic train --out '/runs/a b'\n"));
    }

    #[test]
    fn quoting_keeps_every_word_whole() {
        assert_eq!(shell_quote("plain-path/x.csv"), "plain-path/x.csv");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
    }

    #[test]
    fn slurm_times_carry_days() {
        assert_eq!(slurm_time(10), "0-00:10:00");
        assert_eq!(slurm_time(24 * 60 + 61), "1-01:01:00");
    }

    #[test]
    fn requests_grow_with_the_work_and_keep_a_floor() {
        let small = TrainingWork { models: 1, epochs: 1, samples_per_epoch: 10, cohort_bytes: 0 };
        assert_eq!(small.request(1), Request { cpus: 1, minutes: 10, memory_mb: 300 });
        // 17 folds x 100 epochs x 600 samples: 1.02 M samples, 150 s at the measured
        // rate, x3 and a minute of start-up: 510 s, the 10-minute floor.
        let trial = TrainingWork {
            models: 17,
            epochs: 100,
            samples_per_epoch: 600,
            cohort_bytes: 30 << 20,
        };
        assert_eq!(trial.request(1).minutes, 10);
        assert_eq!(trial.request(1).memory_mb, 2 * (150 + 30));
        let big = TrainingWork { models: 50, epochs: 100, samples_per_epoch: 2_000, ..trial };
        // 10 M samples: 1,471 s, x3 + 60 s = 4,472 s, 75 minutes.
        assert_eq!(big.request(2).minutes, 75);
    }

    #[test]
    fn array_lists_join_ranges() {
        assert_eq!(array_list(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
        assert_eq!(array_list(&[3]), "3");
        assert_eq!(array_list(&[]), "");
    }
}
