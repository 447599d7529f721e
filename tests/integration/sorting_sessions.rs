//! Robot sorting sessions: a trajectory recorded live with the simulated observer opens
//! as what it is, keeps out of training and `.record` export, and a damaged timeline is
//! named by its line.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::session::Session;
use empathic::session::format::{Status, Task};
use empathic::sorting::{Table, Trajectory};
use support::{empathic, stderr, stdout};

/// The first second of a built-in trajectory (a reach, no reward), beside its table.
fn short_trajectory(dir: &Path) -> PathBuf {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting");
    let mut trajectory = Trajectory::read(&bundled.join("recycle-can.csv")).unwrap();
    trajectory.samples.truncate(40);
    let file = dir.join("reach.csv");
    std::fs::write(&file, trajectory.to_csv()).unwrap();
    std::fs::copy(bundled.join("table.json"), dir.join("table.json")).unwrap();
    file
}

fn recorded(dir: &Path) -> PathBuf {
    let file = short_trajectory(dir);
    let out = dir.join("sessions");
    let output = empathic(&[
        "record",
        "--participant",
        "p1",
        "--out",
        out.to_str().unwrap(),
        "--trajectory",
        file.to_str().unwrap(),
        "--headless",
        "--tail",
        "0.3",
        "--difficulty",
        "easy",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).contains("complete, 40 samples, return +0"), "{}", stdout(&output));
    out.join("p1-reach")
}

#[test]
fn a_recorded_trajectory_opens_as_a_robot_sorting_session() {
    let dir = tempfile::tempdir().unwrap();
    let session_dir = recorded(dir.path());
    let session = Session::open(&session_dir).unwrap();
    assert_eq!(session.meta.task, Task::Sorting);
    assert_eq!(session.meta.status, Status::Complete);
    assert!(session.meta.simulated && session.meta.rewards.is_none());
    let sorting = session.sorting.as_ref().unwrap();
    let shown: Vec<usize> = sorting.shown.iter().map(|s| s.sample).collect();
    assert_eq!(shown, (0..40).collect::<Vec<_>>());
    assert!(sorting.shown.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert_eq!(sorting.table, Table::standard());
    assert_eq!(sorting.trajectory.samples.len(), 40);
    assert!(session.frame_count() > 20, "about 1.3 s of simulated frames at 30 fps");
    let reason = session.untrainable().unwrap();
    assert!(reason.contains("robot sorting"), "{reason}");

    let check = empathic(&["session", "check", session_dir.to_str().unwrap()]);
    // Readable, but not training data: the count and the exit status say so.
    assert_eq!(check.status.code(), Some(1), "{}", stdout(&check));
    assert!(stdout(&check).ends_with("1 readable (0 usable for training, 1 not), 0 unreadable\n"));
    assert!(stdout(&check).contains("robot sorting, samples 40/40"), "{}", stdout(&check));
    let record = dir.path().join("out.record");
    let export = empathic(&[
        "session",
        "export",
        session_dir.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    assert_eq!(export.status.code(), Some(2));
    assert!(stderr(&export).contains("is a robot sorting session"), "{}", stderr(&export));
    assert!(!record.exists());
}

#[test]
fn a_damaged_timeline_is_named_by_its_line_and_a_torn_one_recovered() {
    let dir = tempfile::tempdir().unwrap();
    let session_dir = recorded(dir.path());
    let timeline = session_dir.join("timeline.jsonl");
    let text = std::fs::read_to_string(&timeline).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(4, 5);
    std::fs::write(&timeline, lines.join("\n") + "\n").unwrap();
    let error = Session::open(&session_dir).unwrap_err().to_string();
    assert!(error.contains("timeline.jsonl:6: sample 4"), "{error}");

    std::fs::write(&timeline, format!("{text}{{\"sample\":40,\"t_s\"")).unwrap();
    let session = Session::open(&session_dir).unwrap();
    assert_eq!(session.sorting.unwrap().shown.len(), 40);
    assert!(session.recovered.iter().any(|r| r.to_string().contains("cut off")));

    let copy = session_dir.join("trajectory.csv");
    let csv = std::fs::read_to_string(&copy).unwrap().replacen("0.025000,", "0.0x5000,", 1);
    std::fs::write(&copy, csv).unwrap();
    let error = Session::open(&session_dir).unwrap_err().to_string();
    assert!(
        error.ends_with("trajectory.csv:3: column `time_s`: \"0.0x5000\" is not a finite number"),
        "{error}"
    );
    assert_eq!(error.matches("trajectory.csv").count(), 1, "{error}");
}
