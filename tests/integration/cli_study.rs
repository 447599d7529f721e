//! `empathic study run` as a user runs it (the interactive part is in `study_view`).

use crate::support;

use std::path::{Path, PathBuf};

/// `study run STUDY --participant p1 --sessions SESSIONS`.
fn run_p1<'a>(study: &'a Path, sessions: &'a Path) -> [&'a str; 7] {
    let (study, sessions) = (study.to_str().unwrap(), sessions.to_str().unwrap());
    ["study", "run", study, "--participant", "p1", "--sessions", sessions]
}

/// A study file in `dir` holding `toml`.
fn study_file(dir: &Path, toml: &str) -> PathBuf {
    let study = dir.join("study.toml");
    std::fs::write(&study, toml).unwrap();
    study
}

#[test]
fn a_bad_study_file_is_refused_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let study =
        study_file(dir.path(), "[payout]\nlease_cost = -4\n[[episode]]\nagent = \"mixed\"\n");
    let sessions = dir.path().join("sessions");
    let output = support::empathic(&run_p1(&study, &sessions));
    assert_eq!(output.status.code(), Some(2));
    let stderr = support::stderr(&output);
    assert!(stderr.contains("study.toml") && stderr.contains("payout.lease_cost = -4"), "{stderr}");
    assert!(!sessions.exists(), "nothing is created for a study that cannot run");
}

#[test]
fn every_missing_episode_file_is_named_before_the_study_starts() {
    let dir = tempfile::tempdir().unwrap();
    support::study_episode_file(dir.path(), 2);
    let study = study_file(
        dir.path(),
        "[[episode]]\nrecord = \"episode_2.record\"\n[[episode]]\nrecord = \"gone.record\"\n\
         [[episode]]\nagent = \"mixed\"\n[[episode]]\nrecord = \"also-gone.record\"\n",
    );
    let sessions = dir.path().join("sessions");
    let output = support::empathic(&run_p1(&study, &sessions));
    assert_eq!(output.status.code(), Some(2));
    let stderr = support::stderr(&output);
    let first = stderr.lines().next().unwrap();
    assert!(first.ends_with("study.toml: 2 of its episodes cannot be used:"), "{stderr}");
    for (number, file) in [(2, "gone.record"), (4, "also-gone.record")] {
        let named = format!("  episode {number}: {}", dir.path().join(file).display());
        assert!(stderr.contains(&named), "{named}: {stderr}");
    }
    assert!(!sessions.exists(), "nothing is created for a study that cannot run");
}

#[test]
fn a_bad_participant_id_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "[[episode]]\nagent = \"mixed\"\n");
    let output =
        support::empathic(&["study", "run", study.to_str().unwrap(), "--participant", "../p1"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(support::stderr(&output).contains("participant"), "{}", support::stderr(&output));
}

/// The test harness captures standard output: no terminal, as under a script or cron.
#[test]
fn without_a_terminal_the_views_say_so_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let study = study_file(dir.path(), "[[episode]]\nagent = \"mixed\"\n");
    let sessions = dir.path().join("sessions");
    let sessions_arg = sessions.to_str().unwrap();
    let record = support::study_episode_file(dir.path(), 2);
    let runs: [(&[&str], &str); 4] = [
        (&run_p1(&study, &sessions), "needs a terminal"),
        (
            &["record", "--participant", "p1", "--out", sessions_arg],
            "needs a terminal; use --headless",
        ),
        (&["robotaxi", "replay", record.to_str().unwrap()], "needs a terminal"),
        (&[], "needs a terminal"),
    ];
    for (args, expected) in runs {
        let output = support::empathic(args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        let stderr = support::stderr(&output);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("os error 6"), "{args:?}: {stderr}");
        assert!(!sessions.exists(), "{args:?}: nothing is written");
    }
}
