//! Robot sorting sessions made without a robot (simulated cohorts watching the built-in
//! trajectories, a lab's own trajectory and OpenFace recording imported), and H3 scored
//! on them.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::reactions::observer::{Difficulty, Population, simulate};
use empathic::session::{Session, SessionSet};
use empathic::sorting::{Table, Trajectory};
use empathic::timeline::{EventKind, TimedEvent, Timeline};
use support::{empathic, stderr, stdout};

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting").join(name)
}

/// `simulate cohort --task sorting` of `subjects` persons from population `seed` into `out`.
fn simulate_robot_cohort(
    out: &Path,
    subjects: &str,
    seed: &str,
    extra: &[&str],
) -> std::process::Output {
    let mut args = vec!["simulate", "cohort", "--task", "sorting", "--persons", subjects];
    args.extend(["--population-seed", seed, "--out", out.to_str().unwrap()]);
    args.extend(extra);
    empathic(&args)
}

#[test]
fn each_simulated_person_watches_seven_of_the_eight_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let output = simulate_robot_cohort(&out, "2", "3", &["--difficulty", "easy"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).starts_with("wrote 14 SIMULATED sessions of 2 persons"));
    let set = SessionSet::open(&[out]).unwrap();
    assert!(set.unusable.is_empty(), "{:?}", set.unusable);
    let groups = set.by_participant();
    let watched = |id: &str| -> Vec<&str> {
        let mut names: Vec<&str> = groups[id].iter().map(|s| s.meta.episode.as_str()).collect();
        names.sort_unstable();
        names
    };
    let builtin = empathic::sorting::builtin::builtin().unwrap();
    let names: Vec<&str> = builtin.iter().map(|t| t.id.as_str()).collect();
    let all_but = |skipped: usize| -> Vec<&str> {
        let mut kept: Vec<&str> =
            names.iter().enumerate().filter(|&(i, _)| i != skipped).map(|(_, n)| *n).collect();
        kept.sort_unstable();
        kept
    };
    assert_eq!(watched("sim-00"), all_but(7));
    assert_eq!(watched("sim-01"), all_but(0));
    for session in &set.sessions {
        let sorting = session.sorting.as_ref().unwrap();
        assert!(session.meta.simulated);
        assert_eq!(session.meta.end.as_ref().unwrap().total, i64::from(sorting.total()));
        assert!(session.untrainable().is_some(), "robot sessions are not training data");
    }
}

#[test]
fn trajectory_cohorts_refuse_robotaxi_options() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let out = out.to_str().unwrap();
    let common = ["simulate", "cohort", "--persons", "1", "--population-seed", "1", "--out", out];
    let output = empathic(&[&common[..], &["--task", "sorting", "--played", "2"]].concat());
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("not Robotaxi episodes"), "{}", stderr(&output));
    let output = empathic(&[&common[..], &["--trajectories", "."]].concat());
    assert!(stderr(&output).contains("--trajectories needs --task sorting"), "{}", stderr(&output));
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let output = empathic(
        &[&common[..], &["--task", "sorting", "--trajectories", empty.to_str().unwrap()]].concat(),
    );
    assert!(stderr(&output).contains("holds no trajectory files"), "{}", stderr(&output));
    assert!(!Path::new(out).exists(), "nothing written");
}

/// How long the video ran before the trajectory started.
const VIDEO_LEAD_S: f64 = 2.5;

#[test]
fn an_imported_trajectory_places_the_reactions_by_the_given_offset() {
    let dir = tempfile::tempdir().unwrap();
    let file = bundled("recycle-can.csv");
    let trajectory = Trajectory::read(&file).unwrap();
    let seen = trajectory.timeline(&Table::standard());
    let shifted = Timeline::new(
        seen.duration_s + VIDEO_LEAD_S + 4.0,
        seen.events
            .iter()
            .map(|e| TimedEvent {
                time_s: e.time_s + VIDEO_LEAD_S,
                kind: match e.kind {
                    EventKind::Anticipation { value, arrival_s } => {
                        EventKind::Anticipation { value, arrival_s: arrival_s + VIDEO_LEAD_S }
                    }
                    ref other => other.clone(),
                },
            })
            .collect(),
    );
    let person = Population::new(5, Difficulty::Easy).person(0);
    let csv = dir.path().join("lab.csv");
    std::fs::write(&csv, simulate(&person, &shifted, 0).csv).unwrap();
    let out = dir.path().join("lab");
    let args = [
        "session",
        "import",
        "--trajectory",
        file.to_str().unwrap(),
        "--openface-csv",
        csv.to_str().unwrap(),
        "--offset-ms",
        "2500",
        "--participant",
        "lab1",
        "--out",
        out.to_str().unwrap(),
    ];
    let output = empathic(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let session_dir = out.join("lab1-recycle-can");
    assert_eq!(stdout(&output), format!("imported {}\n", session_dir.display()));
    let session = Session::open(&session_dir).unwrap();
    assert!(!session.meta.simulated, "an import is what the lab recorded");
    let sorting = session.sorting.as_ref().unwrap();
    assert_eq!(sorting.trajectory.samples, trajectory.samples);
    assert_eq!(session.meta.episode, "recycle-can");
    assert_eq!(sorting.shown.len(), trajectory.samples.len());
    assert_eq!(sorting.total(), 2);
    assert!((session.offset_s().unwrap() + VIDEO_LEAD_S).abs() < 1e-9);
    let (reward_s, _) = seen.rewards().next().unwrap();
    let frames = crate::support::segment_frames(&session.segments[0]);
    let on_reaction_clock = reward_s - session.offset_s().unwrap();
    assert!((on_reaction_clock - (reward_s + VIDEO_LEAD_S)).abs() < 1e-9);
    assert!(frames.iter().any(|f| (f.timestamp - on_reaction_clock).abs() < 0.02));

    let again = empathic(&args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(out.join("lab1-recycle-can-2").exists(), "a second import gets a new name");
}

#[test]
fn a_trajectory_import_refuses_step_times_and_names_a_bad_line() {
    let Some(reference) = support::authors_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let file = bundled("recycle-can.csv");
    let csv = reference.join("openface/pyfeat_test.csv");
    let out = dir.path().join("lab");
    let base = [
        "session",
        "import",
        "--openface-csv",
        csv.to_str().unwrap(),
        "--participant",
        "lab1",
        "--out",
        out.to_str().unwrap(),
    ];
    let output =
        empathic(&[&base[..], &["--trajectory", file.to_str().unwrap(), "--pace", "2"]].concat());
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    let broken = dir.path().join("broken.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[4] = "0.1,nope";
    std::fs::write(&broken, lines.join("\n")).unwrap();
    let table = bundled("table.json");
    let output = empathic(
        &[
            &base[..],
            &["--trajectory", broken.to_str().unwrap(), "--table", table.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("broken.csv:5:"), "{}", stderr(&output));
    assert!(!out.exists(), "nothing written");
}

fn robot_cohort(dir: &Path, subjects: &str) -> PathBuf {
    let out = dir.join("robot");
    let output = simulate_robot_cohort(&out, subjects, "8", &["--difficulty", "easy"]);
    assert!(output.status.success(), "{}", stderr(&output));
    out
}

#[test]
fn eval_robot_ranks_the_eight_trajectories_with_the_bundled_model() {
    let dir = tempfile::tempdir().unwrap();
    let cohort = robot_cohort(dir.path(), "2");
    let report = dir.path().join("report");
    let output = empathic(&[
        "eval",
        "robot",
        "--sessions",
        cohort.to_str().unwrap(),
        "--json",
        "--out",
        report.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    let trajectories = json["trajectories"].as_array().unwrap();
    assert_eq!(trajectories.len(), 8);
    let mut returns: Vec<i64> =
        trajectories.iter().map(|t| t["return"].as_i64().unwrap()).collect();
    returns.sort_unstable();
    assert_eq!(returns, [-1, -1, 0, 0, 0, 2, 2, 2]);
    let scores: Vec<f64> = trajectories.iter().map(|t| t["score"].as_f64().unwrap()).collect();
    assert!(scores.windows(2).all(|w| w[0] >= w[1]), "highest first: {scores:?}");
    assert!(scores.iter().all(|s| (0.0..=1.0).contains(s)));
    assert!(trajectories.iter().all(|t| t["name"].is_string()));
    let tau = json["tau"].as_f64().unwrap();
    let p = json["p"].as_f64().unwrap();
    assert!((-1.0..=1.0).contains(&tau) && (0.0..=1.0).contains(&p), "{tau} {p}");
    assert_eq!(json["subjects"].as_array().unwrap().len(), 2);
    assert_eq!(json["sessions"].as_array().unwrap().len(), 14);
    assert!(json["model"].as_str().unwrap().contains("bundled"));
    assert!(json["data_statement"].as_str().unwrap().starts_with("SIMULATED"));
    let markdown = std::fs::read_to_string(report.join("robot.md")).unwrap();
    assert!(markdown.contains("SIMULATED") && markdown.contains("tau = "), "{markdown}");
    let ranking = std::fs::read_to_string(report.join("robot-ranking.svg")).unwrap();
    assert!(ranking.starts_with("<svg") && ranking.contains("recycle-can"), "{ranking}");
    assert_eq!(ranking.matches("<circle").count(), 8, "one dot per trajectory");
    let bars = std::fs::read_to_string(report.join("robot-subjects.svg")).unwrap();
    assert!(bars.starts_with("<svg") && bars.contains("tau-b"), "{bars}");
    assert!(
        markdown.contains("(robot-ranking.svg)") && markdown.contains("(robot-subjects.svg)"),
        "{markdown}"
    );
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("robot.json")).unwrap()).unwrap();
    assert_eq!(written, json);
}

#[test]
fn eval_robot_names_what_it_cannot_use() {
    let dir = tempfile::tempdir().unwrap();
    let robotaxi = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
    let report = dir.path().join("report");
    let report = report.to_str().unwrap();
    let output =
        empathic(&["eval", "robot", "--sessions", robotaxi.to_str().unwrap(), "--out", report]);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("no robot sorting session could be scored")
            && stderr(&output).contains("not a robot sorting session"),
        "{}",
        stderr(&output)
    );
    let empty = dir.path().join("run");
    std::fs::create_dir(&empty).unwrap();
    let output = empathic(&[
        "eval",
        "robot",
        "--sessions",
        robotaxi.to_str().unwrap(),
        "--model",
        empty.to_str().unwrap(),
        "--out",
        report,
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("holds no final models"), "{}", stderr(&output));
}

#[test]
fn one_simulated_person_is_one_person() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let output = simulate_robot_cohort(&out, "1", "1", &[]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stdout(&output).starts_with("wrote 7 SIMULATED sessions of 1 person ("),
        "{}",
        stdout(&output)
    );
}
