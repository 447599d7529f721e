//! OpenFace started by empathic (`--openface`, `--camera`, `--video`, the study file's
//! `[openface]`, `$EMPATHIC_OPENFACE`), here its test double (SIMULATED frames): started
//! with the features' flags into the session folder, followed, named in
//! `session.json`, stopped when the session ends, and refused before anything is
//! recorded when it cannot run.

use std::path::{Path, PathBuf};
use std::process::Command;

use empathic::session::Session;
use empathic::session::format::{ClockSetting, Status};

use crate::on_pty::{OnPty, session_dirs};
use crate::openface_double::clip;
use crate::support;

const DOUBLE: &str = env!("CARGO_BIN_EXE_openface-double");

/// `record --headless` for p1 with `extra` flags and the double's `knobs`; returns the
/// session folder and what was printed.
fn record_started(dir: &Path, extra: &[&str], knobs: &[(&str, &str)]) -> (PathBuf, String) {
    let out = dir.join("sessions");
    let mut args = vec!["record", "--headless", "--participant", "p1", "--steps", "6"];
    args.extend(["--pace", "4", "--tail", "1", "--out", out.to_str().unwrap()]);
    args.extend(extra);
    let output = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(&args)
        .envs(knobs.iter().copied())
        .output()
        .unwrap();
    let text = support::stdout(&output) + &support::stderr(&output);
    assert!(output.status.success(), "{text}");
    (session_dirs(&out).remove(0), text)
}

fn meta_json(session: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(session.join("session.json")).unwrap()).unwrap()
}

#[test]
fn record_starts_openface_on_a_video_waits_for_its_rewrite_and_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let video = clip(dir.path());
    let extra = ["--openface", DOUBLE, "--video", video.to_str().unwrap()];
    let knobs = [("OPENFACE_DOUBLE_FRAMES", "45"), ("OPENFACE_DOUBLE_SPEED", "30")];
    let (session, text) = record_started(dir.path(), &extra, &knobs);
    assert!(text.contains("reactions: OpenFace (started by empathic) on video "), "{text}");
    assert!(text.contains("video 30.0 fps, processed at"), "{text}");
    let meta = meta_json(&session);
    let openface = &meta["openface"];
    assert_eq!(openface["path"], DOUBLE);
    assert!(openface["version"].as_str().unwrap().starts_with("openface-double 0.1.0"));
    assert_eq!(openface["sha256"].as_str().unwrap().len(), 64);
    let arguments: Vec<&str> =
        openface["arguments"].as_array().unwrap().iter().map(|a| a.as_str().unwrap()).collect();
    assert_eq!(arguments[..2], ["-f", video.to_str().unwrap()]);
    assert!(arguments.contains(&"-aus") && arguments.contains(&"-pose"), "{arguments:?}");
    assert_eq!(openface["ended"], "exited 0", "the video ran to its end");
    let live = std::fs::read_to_string(session.join("openface.csv")).unwrap();
    assert_eq!(live.lines().count(), 46, "each frame once, after the header");
    let own = std::fs::read(session.join("openface-output.csv")).unwrap();
    assert_eq!(own, std::fs::read(session.join("openface-final.csv")).unwrap());
    let opened = Session::open(&session).unwrap();
    assert!(
        matches!(opened.meta.clock, ClockSetting::Given { offset_s } if offset_s > 0.0),
        "video time placed on the session clock, not estimated: {:?}",
        opened.meta.clock
    );
    assert!(opened.untrainable().is_none(), "{:?}", opened.untrainable());
}

#[test]
fn record_stops_openface_on_a_camera_when_the_session_ends() {
    let dir = tempfile::tempdir().unwrap();
    let knobs = [("EMPATHIC_OPENFACE", DOUBLE)];
    let (session, text) = record_started(dir.path(), &["--camera", "0"], &knobs);
    assert!(text.contains("OpenFace tracking"), "{text}");
    let meta = meta_json(&session);
    assert_eq!(meta["openface"]["ended"], "stopped by SIGTERM", "{text}");
    assert_eq!(meta["openface"]["arguments"][0], "-device");
    assert_eq!(meta["openface"]["arguments"][1], "0");
    assert_eq!(meta["reactions"]["input"], "camera 0");
    let live = std::fs::read_to_string(session.join("openface.csv")).unwrap();
    assert!(live.lines().count() > 30, "{text}");
    assert!(!session.join("openface-final.csv").exists(), "a stopped camera is not rewritten");
    let check = support::empathic(&["session", "check", session.to_str().unwrap()]);
    assert!(check.status.success(), "{}", support::stdout(&check));
}

#[test]
fn openface_that_cannot_start_or_ends_before_its_first_row_records_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let run = |extra: &[&str]| {
        let mut args = vec!["record", "--headless", "--participant", "p1", "--steps", "3"];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra);
        let output = Command::new(env!("CARGO_BIN_EXE_empathic"))
            .args(&args)
            .env_remove("EMPATHIC_OPENFACE")
            .output()
            .unwrap();
        assert_eq!(output.status.code(), Some(2), "{output:?}");
        support::stderr(&output)
    };
    let nowhere = dir.path().join("FeatureExtraction");
    let said = run(&["--openface", nowhere.to_str().unwrap(), "--camera", "0"]);
    assert!(said.contains("no such file"), "{said}");
    std::fs::write(&nowhere, "#!/bin/sh\n").unwrap();
    let said = run(&["--openface", nowhere.to_str().unwrap(), "--camera", "0"]);
    assert!(said.contains("not an executable file"), "{said}");
    assert!(run(&["--camera", "0"]).contains("EMPATHIC_OPENFACE"));
    assert!(run(&["--openface", DOUBLE]).contains("--camera N"));
    let said = run(&["--openface", DOUBLE, "--video", "gone.avi"]);
    assert!(said.contains("--video gone.avi: no such file"), "{said}");
    // The double has one camera: on camera 3 it says so and exits 0 without a row.
    let said = run(&["--openface", DOUBLE, "--camera", "3"]);
    assert!(said.contains("OpenFace exited 0 before its first row"), "{said}");
    assert!(said.contains("Failed to open a webcam at device: 3"), "{said}");
    assert!(session_dirs(&out).is_empty(), "nothing is recorded");
}

#[test]
fn the_record_view_shows_openface_and_a_closed_terminal_stops_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let args = ["record", "--participant", "p1", "--out", out.to_str().unwrap()];
    let args = [&args[..], &["--openface", DOUBLE, "--camera", "0"]].concat();
    let mut pty = OnPty::start_in(dir.path(), &args, &[]);
    pty.wait_for("OpenFace tracking", |pty| pty.shows("OpenFace tracking"));
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let session = session_dirs(&out).remove(0);
    let meta = meta_json(&session);
    assert_eq!(meta["openface"]["ended"], "stopped by SIGTERM");
    assert_eq!(meta["end"]["reason"], "hangup");
}

#[test]
fn a_study_starts_the_openface_its_file_names_for_each_episode() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study.toml");
    let toml = format!(
        "steps = 3\nsteps_per_second = 20\nvehicles = [\"bus\"]\n[practice]\nenabled = false\n\
         [openface]\nbinary = \"{DOUBLE}\"\ncamera = 0\n\
         [[episode]]\nagent = \"passenger\"\n[[episode]]\nagent = \"mixed\"\n"
    );
    std::fs::write(&study, toml).unwrap();
    let sessions = dir.path().join("sessions");
    let mut pty = OnPty::study_run(&study, &sessions, &[]);
    pty.wait_for("the instructions", |pty| pty.shows("Instructions"));
    pty.type_keys("\r\r");
    let first = |sessions: &Path| {
        session_dirs(sessions).into_iter().find(|d| d.to_string_lossy().contains("p1-01-"))
    };
    pty.wait_for("the first episode recorded", |_| {
        first(&sessions)
            .is_some_and(|d| Session::open(&d).is_ok_and(|s| s.meta.status == Status::Complete))
    });
    pty.close();
    assert_eq!(pty.exit_status().code(), Some(129));
    let session = first(&sessions).unwrap();
    let meta = meta_json(&session);
    assert_eq!(meta["openface"]["path"], DOUBLE);
    assert_eq!(meta["openface"]["ended"], "stopped by SIGTERM", "stopped at the episode's end");
    assert!(Session::open(&session).unwrap().frame_count() > 0);
}

#[test]
fn the_application_s_live_view_records_the_openface_it_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let mut pty = OnPty::start_in(dir.path(), &["--openface", DOUBLE, "--camera", "0"], &[]);
    pty.wait_for("the application", |pty| pty.shows("Observe"));
    pty.type_keys("9");
    pty.wait_for("the Live view", |pty| pty.shows("Enter starts a live session"));
    pty.type_keys("\r");
    pty.wait_for("OpenFace tracking", |pty| pty.shows("OpenFace tracking"));
    pty.type_keys("q");
    let status = pty.exit_status();
    assert!(status.success(), "{status:?}");
    let session = session_dirs(&dir.path().join("sessions-recorded")).remove(0);
    let meta = meta_json(&session);
    assert_eq!(meta["reactions"]["input"], "camera 0");
    assert_eq!(meta["openface"]["ended"], "stopped by SIGTERM");
    assert!(Session::open(&session).unwrap().frame_count() > 0);
}

#[test]
fn live_learns_from_the_openface_it_starts_on_a_video() {
    let dir = tempfile::tempdir().unwrap();
    let video = clip(dir.path());
    let out = dir.path().join("sessions");
    let mut args = vec!["live", "--headless", "--participant", "p1", "--steps", "6", "--pace"];
    args.extend(["4", "--tail", "1", "--out", out.to_str().unwrap(), "--openface", DOUBLE]);
    args.extend(["--video", video.to_str().unwrap()]);
    let output = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(&args)
        .envs([("OPENFACE_DOUBLE_FRAMES", "60"), ("OPENFACE_DOUBLE_SPEED", "30")])
        .output()
        .unwrap();
    let text = support::stdout(&output) + &support::stderr(&output);
    assert!(output.status.success(), "{text}");
    let session = session_dirs(&out).remove(0);
    assert_eq!(meta_json(&session)["openface"]["ended"], "exited 0", "{text}");
    assert!(session.join("openface-final.csv").exists(), "its rewrite kept: {text}");
    let opened = Session::open(&session).unwrap();
    assert_eq!(opened.frame_count(), 60);
    assert!(opened.steps.iter().all(|step| step.belief.is_some()), "learned online");
}
