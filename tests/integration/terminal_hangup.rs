//! A closed terminal ends every terminal command. Each runs on a real pseudo-terminal
//! that is its controlling terminal (as over SSH or in tmux); the terminal is then
//! closed (its master side), or the command is sent SIGHUP with the terminal still
//! there, or SIGTERM after the terminal is gone.

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};

use empathic::session::Session;
use empathic::session::format::Status;

use crate::on_pty::{OnPty, session_dirs, timeline_lines};
use crate::support;

/// Checks `dir` was finalised as stopped by `reason`, readable by `session check`,
/// with nothing to recover, holding at least `steps` steps; returns the session.
fn finalised(dir: &Path, reason: &str, steps: usize) -> Session {
    let session = Session::open(dir).unwrap();
    assert_eq!(session.meta.status, Status::Aborted, "{}", dir.display());
    assert_eq!(session.meta.end.as_ref().unwrap().reason, reason);
    assert!(session.recovered.is_empty(), "{:?}", session.recovered);
    assert!(session.step_count() >= steps, "{} < {steps}", session.step_count());
    // Readable; an aborted session is kept out of training, so the check exits 1.
    let check = support::empathic(&["session", "check", dir.to_str().unwrap()]);
    let report = support::stdout(&check);
    assert_eq!(check.status.code(), Some(1), "{report}");
    assert!(report.contains("aborted") && report.contains("1 readable"), "{report}");
    assert!(report.contains(", 0 unreadable"), "{report}");
    session
}

/// Starts `record` into `sessions` and waits for a few recorded steps; returns the
/// session folder and the lines its timeline had then.
fn recording(sessions: &Path) -> (OnPty, PathBuf, usize) {
    recording_with("record", sessions)
}

/// Starts `command` (`record` or `live`) into `sessions` as [`recording`] does.
fn recording_with(command: &str, sessions: &Path) -> (OnPty, PathBuf, usize) {
    let out = sessions.to_str().unwrap();
    let mut pty = OnPty::start(&[command, "--participant", "p1", "--out", out, "--pace", "10"]);
    pty.wait_for("three steps recorded", |_| {
        session_dirs(sessions).first().is_some_and(|dir| timeline_lines(dir) >= 4)
    });
    let dir = session_dirs(sessions).remove(0);
    let lines = timeline_lines(&dir);
    (pty, dir, lines)
}

#[test]
fn a_recording_whose_terminal_closes_is_finalised_as_a_hangup() {
    let sessions = tempfile::tempdir().unwrap();
    let (mut pty, dir, lines) = recording(sessions.path());
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let session = finalised(&dir, "hangup", lines - 1);
    assert!(session.frame_count() > 0, "the simulated observer's reactions are kept");
}

#[test]
fn a_live_session_whose_terminal_closes_is_finalised_as_a_hangup() {
    let sessions = tempfile::tempdir().unwrap();
    let (mut pty, dir, lines) = recording_with("live", sessions.path());
    pty.wait_for("the Live view", |pty| pty.shows("Posterior · ") && pty.shows("REC"));
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let session = finalised(&dir, "hangup", lines - 1);
    assert!(session.frame_count() > 0, "the simulated observer's reactions are kept");
    assert!(session.steps.iter().all(|step| step.belief.is_some()), "learned online");
}

#[test]
fn a_practice_drive_whose_terminal_closes_is_finalised_as_a_hangup() {
    let sessions = tempfile::tempdir().unwrap();
    let out = sessions.path().to_str().unwrap();
    let mut pty = OnPty::start(&["robotaxi", "drive", "--out", out, "--pace", "10"]);
    pty.wait_for("the Practice view", |pty| pty.shows("starts the drive"));
    assert!(session_dirs(sessions.path()).is_empty(), "nothing is written before a key");
    pty.type_keys("d");
    pty.wait_for("three steps driven", |_| {
        session_dirs(sessions.path()).first().is_some_and(|dir| timeline_lines(dir) >= 4)
    });
    let dir = session_dirs(sessions.path()).remove(0);
    let lines = timeline_lines(&dir);
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let session = finalised(&dir, "hangup", lines - 1);
    assert_eq!(session.meta.condition, "practice");
    let origin = empathic::session::format::EpisodeOrigin::Driven { seed: 0, steps: 200 };
    assert_eq!(session.meta.episode_origin, origin);
}

#[test]
fn sighup_with_the_terminal_still_open_finalises_and_restores_it() {
    let sessions = tempfile::tempdir().unwrap();
    let (mut pty, dir, lines) = recording(sessions.path());
    let drawn = pty.screen.len();
    pty.signal("HUP");
    assert_eq!(pty.exit_status().code(), Some(129));
    finalised(&dir, "hangup", lines - 1);
    let after = String::from_utf8_lossy(&pty.screen[drawn..]).into_owned();
    assert!(after.contains("\x1b[?1049l"), "the alternate screen is left: {after:?}");
    assert!(after.contains("saved "), "{after:?}");
}

#[test]
fn sigterm_after_the_terminal_is_gone_still_ends_it() {
    let sessions = tempfile::tempdir().unwrap();
    let (mut pty, dir, lines) = recording(sessions.path());
    pty.close();
    pty.signal("TERM");
    let status = pty.exit_status();
    assert!(matches!(status.code(), Some(129 | 143)), "{status:?}");
    let reason = if status.code() == Some(129) { "hangup" } else { "stopped by a signal" };
    finalised(&dir, reason, lines - 1);
}

#[test]
fn every_view_ends_when_its_terminal_closes() {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting/recycle-can.csv");
    let views: [(&[&str], &str); 4] = [
        (&[], "Robotaxi"),
        (&["robotaxi", "replay", "--agent", "passenger"], "Robotaxi"),
        (&["robotaxi", "drive"], "practice"),
        (&["sorting", "play", bundled.to_str().unwrap()], "recycle-can"),
    ];
    let mut running: Vec<_> = views
        .into_iter()
        .map(|(args, title)| {
            let mut pty = OnPty::start(args);
            pty.wait_for(title, |pty| pty.shows(title));
            (args, pty)
        })
        .collect();
    for (_, pty) in &mut running {
        pty.close();
    }
    for (args, pty) in &mut running {
        let status = pty.exit_status();
        assert_eq!(status.code(), Some(129), "{args:?}: {status:?} (signal {:?})", status.signal());
    }
}

const STUDY: &str = "name = \"Hangup study\"\nsteps = 3\nsteps_per_second = 20\n\
                     vehicles = [\"bus\"]\n[practice]\nenabled = false\n\
                     [[episode]]\nagent = \"passenger\"\n[[episode]]\nagent = \"mixed\"\n";

/// Starts `study run` for p1 and waits for `screen` to show.
fn study_run(study: &Path, sessions: &Path, screen: &str) -> OnPty {
    let mut pty = OnPty::study_run(study, sessions, &[]);
    pty.wait_for(screen, |pty| pty.shows(screen));
    pty
}

fn study_sessions(sessions: &Path, prefix: &str) -> Vec<PathBuf> {
    let named = |dir: &PathBuf| dir.file_name().unwrap().to_string_lossy().starts_with(prefix);
    session_dirs(sessions).into_iter().filter(named).collect()
}

#[test]
fn a_study_whose_terminal_closes_saves_its_progress_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let sessions = dir.path().join("sessions");
    // Keys are taken in order: past the instructions, then lease the first vehicle.
    let mut pty = study_run(&study, &sessions, "Instructions");
    pty.type_keys("\r\r");
    pty.wait_for("the first episode recorded", |_| {
        study_sessions(&sessions, "p1-01-")
            .first()
            .is_some_and(|dir| Session::open(dir).is_ok_and(|s| s.meta.status == Status::Complete))
    });
    // Its session is finalised as the study settles it: on to the second lease.
    pty.type_keys("\r\r");
    pty.wait_for("the second episode started", |_| !study_sessions(&sessions, "p1-02-").is_empty());
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    finalised(&study_sessions(&sessions, "p1-02-")[0], "hangup", 0);
    let progress = std::fs::read_to_string(sessions.join("p1.study.json")).unwrap();
    assert!(progress.contains("\"aborted\""), "{progress}");

    let mut again = study_run(&study, &sessions, "Session 2 of 2");
    again.type_keys("\r");
    again.wait_for("the second episode again", |_| study_sessions(&sessions, "p1-02-").len() == 2);
    assert_eq!(study_sessions(&sessions, "p1-01-").len(), 1, "the first episode is not redone");
    again.signal("HUP");
    assert_eq!(again.exit_status().code(), Some(129));
    finalised(&study_sessions(&sessions, "p1-02-")[1], "hangup", 0);
}

#[test]
fn a_study_aborted_by_the_experimenter_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(&study, STUDY).unwrap();
    let sessions = dir.path().join("sessions");
    let mut pty = study_run(&study, &sessions, "Instructions");
    pty.type_keys("X");
    pty.wait_for("the abort prompt", |pty| pty.shows("Abort the study?"));
    pty.type_keys("y");
    pty.wait_for("the stopped study", |pty| pty.shows("The study was stopped"));
    pty.type_keys("\r");
    assert_eq!(pty.exit_status().code(), Some(1));
}

#[test]
fn annotations_marked_before_the_terminal_closes_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let session = support::copied_session("sim-02-mixed-seed2022", dir.path(), &[]);
    let had = Session::open(&session).unwrap().annotations.unwrap().intervals.len();
    let mut pty = OnPty::start(&["annotate", session.to_str().unwrap()]);
    pty.wait_for("the Annotate view", |pty| pty.shows("reactions only"));
    // A smile from 0.0 s to 0.5 s (five steps of a tenth), then a nod left open.
    pty.type_keys("s.....sy");
    let intervals = || {
        Session::open(&session).ok().and_then(|s| s.annotations).map_or(0, |a| a.intervals.len())
    };
    pty.wait_for("the smile saved", |_| intervals() == had + 1);
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let kept = Session::open(&session).unwrap().annotations.unwrap();
    assert_eq!(kept.intervals.len(), had + 1, "the old marks and the smile: {kept:?}");
    assert!(
        kept.intervals
            .iter()
            .any(|i| i.channel == empathic::reactions::annotations::Channel::Smile
                && i.onset_s.abs() < 1e-9
                && (i.offset_s - 0.5).abs() < 1e-9)
    );
}
