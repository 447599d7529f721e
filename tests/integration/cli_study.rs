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

/// The test harness captures standard output: no terminal, as under a script or cron.
#[test]
fn without_a_terminal_the_views_say_so_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(&study, "[[episode]]\nagent = \"mixed\"\n").unwrap();
    let sessions = dir.path().join("sessions");
    let sessions_arg = sessions.to_str().unwrap();
    let record = support::reference("recordings/episode_2.record");
    let runs: [(&[&str], &str); 4] = [
        (
            &[
                "study",
                "run",
                study.to_str().unwrap(),
                "--participant",
                "p1",
                "--sessions",
                sessions_arg,
            ],
            "needs a terminal",
        ),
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
