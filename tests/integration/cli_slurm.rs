//! `empathic train --slurm`, `--trial I` and `--resume RUN` without a cluster: the array
//! tasks run by hand, in another order than a local run finishes them, must give the
//! same search, final models, curves and summary as the one-machine run of the same
//! seed; a missing task is named with the command that reruns it. `eval paper --slurm`,
//! one task per cohort, likewise gives the local report. (A real one-node
//! Slurm cluster runs the same in `tests/slurm/run.sh`.)

use crate::support;

use std::path::Path;

use support::{empathic, stderr};

const SEARCH: &[&str] = &["--search", "2", "--epochs", "1", "--repetitions", "1", "--seed", "5"];

fn train(out: &Path, extra: &[&str]) -> std::process::Output {
    let sessions = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let mut args = vec!["train", "--sessions", sessions.to_str().unwrap()];
    args.extend(SEARCH);
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    empathic(&args)
}

fn resume(run: &Path) -> std::process::Output {
    empathic(&["train", "--resume", run.to_str().unwrap()])
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|err| panic!("{}: {err}", path.display()))
}

fn sorted_lines(path: &Path) -> Vec<String> {
    let mut lines: Vec<String> =
        String::from_utf8(read(path)).unwrap().lines().map(str::to_owned).collect();
    lines.sort();
    lines
}

#[test]
fn a_search_run_as_array_tasks_equals_the_local_run() {
    let dir = tempfile::tempdir().unwrap();
    let (local, cluster) = (dir.path().join("local"), dir.path().join("cluster"));
    assert!(train(&local, &[]).status.success());

    let written = train(&cluster, &["--slurm", "--parallel", "1"]);
    assert!(written.status.success(), "{}", stderr(&written));
    let script = String::from_utf8(read(&cluster.join("slurm/search.sbatch"))).unwrap();
    assert!(script.contains("#SBATCH --array=0-1%1\n"), "{script}");
    assert!(script.contains("--mem=") && script.contains("--time="), "{script}");
    assert!(script.trim_end().ends_with("--trial \"$SLURM_ARRAY_TASK_ID\""), "{script}");
    let final_script = String::from_utf8(read(&cluster.join("slurm/final.sbatch"))).unwrap();
    assert!(final_script.contains(&format!("train --resume {}", cluster.display())));

    let early = resume(&cluster);
    assert!(!early.status.success());
    let message = stderr(&early);
    assert!(message.contains("2 of the search's 2 trials are missing (0-1)"), "{message}");
    assert!(message.contains("sbatch --array=0-1"), "{message}");

    for trial in ["1", "0"] {
        let task = train(&cluster, &["--trial", trial]);
        assert!(task.status.success(), "{}", stderr(&task));
    }
    let merged = resume(&cluster);
    assert!(merged.status.success(), "{}", stderr(&merged));
    assert!(stderr(&merged).contains("merged 2 trials"), "{}", stderr(&merged));

    for file in ["summary.json", "curves.csv", "final_0.safetensors"] {
        assert_eq!(read(&local.join(file)), read(&cluster.join(file)), "{file} differs");
    }
    assert_eq!(
        sorted_lines(&local.join("search.jsonl")),
        sorted_lines(&cluster.join("search.jsonl"))
    );
}

#[test]
fn a_missing_task_is_named_with_the_command_that_reruns_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    assert!(train(&run, &["--slurm"]).status.success());
    assert!(train(&run, &["--trial", "0"]).status.success());
    let output = resume(&run);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(message.contains("1 of the search's 2 trials is missing (1)"), "{message}");
    assert!(message.contains("sbatch --array=1 "), "{message}");
    assert!(!run.join("summary.json").exists());
}

#[test]
fn a_trial_outside_the_search_and_a_folder_without_a_slurm_run_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let outside = train(&run, &["--trial", "2"]);
    assert!(!outside.status.success());
    assert!(stderr(&outside).contains("--trial 2 is not in a search of 2 trials (0 to 1)"));
    assert!(!run.exists(), "nothing is written for a trial outside the search");
    let plain = resume(dir.path());
    assert!(!plain.status.success());
    assert!(stderr(&plain).contains("holds no Slurm run (no slurm/command.json)"));
}

const PAPER: &[&str] = &[
    "--seed",
    "3",
    "--persons",
    "2",
    "--episodes",
    "3",
    "--robot-persons",
    "1",
    "--epochs",
    "1",
    "--prior-repetitions",
    "1",
    "--repetitions",
    "1",
    "--online-trials",
    "1",
];

fn eval_paper(extra: &[&str]) -> std::process::Output {
    let mut args = vec!["eval", "paper"];
    args.extend(extra);
    empathic(&args)
}

/// `path`'s text with the folder `from` named `to`: the report names its own folder.
fn text_in(path: &Path, from: &Path, to: &Path) -> String {
    String::from_utf8(read(path)).unwrap().replace(from.to_str().unwrap(), to.to_str().unwrap())
}

#[test]
fn eval_paper_as_one_task_per_cohort_equals_the_local_run() {
    let dir = tempfile::tempdir().unwrap();
    let (local, cluster) = (dir.path().join("local"), dir.path().join("cluster"));
    let here = eval_paper(&[&["--out", local.to_str().unwrap()], PAPER].concat());
    assert!(here.status.success(), "{}", stderr(&here));

    let out = cluster.to_str().unwrap();
    let written = eval_paper(&[&["--out", out], PAPER, &["--slurm", "--parallel", "1"]].concat());
    assert!(written.status.success(), "{}", stderr(&written));
    let script = String::from_utf8(read(&cluster.join("slurm/cohorts.sbatch"))).unwrap();
    assert!(script.contains("#SBATCH --array=0-1%1\n"), "{script}");
    assert!(script.contains("--mem=") && script.contains("--time="), "{script}");
    let task = format!("eval paper --resume {out} --cohort \"$SLURM_ARRAY_TASK_ID\"");
    assert!(script.trim_end().ends_with(&task), "{script}");
    let final_script = String::from_utf8(read(&cluster.join("slurm/final.sbatch"))).unwrap();
    assert!(final_script.trim_end().ends_with(&format!("eval paper --resume {out}")));
    assert!(!cluster.join("h1/run").exists(), "nothing is trained before the tasks run");

    let early = eval_paper(&["--resume", out]);
    assert_eq!(early.status.code(), Some(2));
    let message = stderr(&early);
    assert!(
        message.contains("2 of eval paper's 2 cohort trainings are not finished (0-1: h1, null)")
    );
    assert!(message.contains("sbatch --array=0-1 "), "{message}");
    assert!(!cluster.join("report.md").exists());

    for cohort in ["1", "0"] {
        let task = eval_paper(&["--resume", out, "--cohort", cohort]);
        assert!(task.status.success(), "{}", stderr(&task));
    }
    let merged = eval_paper(&["--resume", out]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    let h1 = String::from_utf8(read(&cluster.join("h1/report.md"))).unwrap();
    assert!(h1.contains("- Models: 1 final model of "), "{h1}");
    for file in [
        "paper.json",
        "report.md",
        "h1/report.md",
        "null/report.md",
        "priors/priors.csv",
        "robot/report.md",
        "h1/run/summary.json",
        "null/run/final_0.safetensors",
    ] {
        let (ours, theirs) = (cluster.join(file), local.join(file));
        if file.ends_with(".safetensors") {
            assert_eq!(read(&ours), read(&theirs), "{file} differs");
        } else {
            assert_eq!(
                text_in(&ours, &cluster, &local),
                text_in(&theirs, &local, &local),
                "{file}"
            );
        }
    }
}

#[test]
fn an_eval_paper_task_outside_the_cohorts_and_a_folder_without_its_slurm_run_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let plain = eval_paper(&["--resume", dir.path().to_str().unwrap()]);
    assert_eq!(plain.status.code(), Some(2));
    assert!(stderr(&plain).contains("holds no Slurm run of eval paper (no slurm/command.json)"));
    let out = dir.path().join("run");
    let written = eval_paper(&[&["--out", out.to_str().unwrap()], PAPER, &["--slurm"]].concat());
    assert!(written.status.success(), "{}", stderr(&written));
    let outside = eval_paper(&["--resume", out.to_str().unwrap(), "--cohort", "2"]);
    assert_eq!(outside.status.code(), Some(2));
    assert!(
        stderr(&outside)
            .contains("--cohort 2 is not one of eval paper's 2 cohorts (0 to 1: h1, null)")
    );
    let sizes = eval_paper(&["--resume", out.to_str().unwrap(), "--seed", "4"]);
    assert_eq!(sizes.status.code(), Some(2), "the recorded options are the run's");
}
