//! `empathic study run` as a user runs it (the interactive part is in `study_view`).

use crate::support;

#[test]
fn a_bad_study_file_is_refused_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(&study, "[payout]\nlease_cost = -4\n[[episode]]\nagent = \"mixed\"\n").unwrap();
    let sessions = dir.path().join("sessions");
    let output = support::empathic(&[
        "study",
        "run",
        study.to_str().unwrap(),
        "--participant",
        "p1",
        "--sessions",
        sessions.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = support::stderr(&output);
    assert!(stderr.contains("study.toml") && stderr.contains("payout.lease_cost = -4"), "{stderr}");
    assert!(!sessions.exists(), "nothing is created for a study that cannot run");
}

#[test]
fn a_bad_participant_id_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(&study, "[[episode]]\nagent = \"mixed\"\n").unwrap();
    let output =
        support::empathic(&["study", "run", study.to_str().unwrap(), "--participant", "../p1"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(support::stderr(&output).contains("participant"), "{}", support::stderr(&output));
}
