//! Sessions survive faults: a recording killed with SIGKILL keeps everything up to the
//! last second, SIGTERM and SIGHUP finalise it, torn last lines are recovered with a
//! note, corrupt lines are reported with their line, names cannot escape the folder.

use crate::support;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use empathic::reactions::observer::{Difficulty, Population, simulate};
use empathic::reactions::openface::parse_csv;
use empathic::robotaxi::EpisodeConfig;
use empathic::robotaxi::episode::{observer_timeline, steady_step_times};
use empathic::session::format::{ClockSetting, ReactionOrigin, SessionMeta, Status};
use empathic::session::plan::ShownEpisode;
use empathic::session::{Recorder, Session};
use empathic::study::protocol::StudyAgent;
use support::{empathic, stderr};

/// Capture started 3 s before the session clock's zero; lines arrive 20 ms late.
const OFFSET_S: f64 = -3.0;
const LATENCY_S: f64 = 0.02;

/// A session recorded in-process and dropped without finishing, as a killed process
/// leaves it: 10 steps at 2 steps/s and the simulated reactions to them.
fn cut_off_session(parent: &Path) -> PathBuf {
    let config = EpisodeConfig { steps: 10, ..EpisodeConfig::STUDY };
    let shown = ShownEpisode::play(StudyAgent::Mixed, 1, config);
    let clock = ClockSetting::Estimated { segments: Vec::new() };
    let meta = SessionMeta::new("p1", &shown, ReactionOrigin::Stdin, clock);
    let mut recorder = Recorder::create(parent, "p1-e1", meta).unwrap();
    let times = steady_step_times(shown.recording.steps.len(), 2.0);
    for step in shown.timeline_steps(&times, None) {
        recorder.step(&step).unwrap();
    }
    let person = Population::new(1, Difficulty::Easy).person(0);
    let csv = simulate(&person, &observer_timeline(&shown.recording, &times), 0).csv;
    let frames = parse_csv(csv.as_bytes(), "sim").unwrap().frames;
    let mut lines = csv.lines();
    recorder.header(lines.next().unwrap(), 0.0).unwrap();
    for (line, frame) in lines.zip(&frames) {
        let arrival = frame.timestamp + OFFSET_S + LATENCY_S;
        recorder.frame(line, arrival, frame.timestamp).unwrap();
    }
    recorder.flush().unwrap();
    recorder.dir().to_owned()
}

fn append(path: &Path, bytes: &[u8]) {
    std::fs::OpenOptions::new().append(true).open(path).unwrap().write_all(bytes).unwrap();
}

fn replace_line(path: &Path, line: usize, text: &str) {
    let content = std::fs::read_to_string(path).unwrap();
    let mut lines: Vec<&str> = content.lines().collect();
    lines[line - 1] = text;
    std::fs::write(path, lines.join("\n") + "\n").unwrap();
}

#[test]
fn a_session_that_was_never_finalised_opens_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut_off_session(dir.path());
    let session = Session::open(&path).unwrap();
    assert_eq!(session.meta.status, Status::Recording);
    assert_eq!(session.step_count(), 10);
    assert_eq!(session.frame_count(), 151);
    let offset = session.offset_s().unwrap();
    assert!((offset - (OFFSET_S + LATENCY_S)).abs() < 1e-6, "{offset}");
    let notes: Vec<String> = session.recovered.iter().map(ToString::to_string).collect();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].contains("session.json: the recording was not finalised"), "{notes:?}");
}

#[test]
fn torn_last_lines_are_dropped_with_a_note_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut_off_session(dir.path());
    let timeline = std::fs::read_to_string(path.join("timeline.jsonl")).unwrap();
    let last = timeline.lines().last().unwrap();
    append(&path.join("timeline.jsonl"), &last.as_bytes()[..last.len() / 2]);
    let csv = std::fs::read_to_string(path.join("openface.csv")).unwrap();
    let row = csv.lines().last().unwrap();
    append(&path.join("openface.csv"), &row.as_bytes()[..row.len() / 3]);
    append(&path.join("arrivals.csv"), b"153,2.9");

    let session = Session::open(&path).unwrap();
    assert_eq!(session.step_count(), 10, "the torn step is dropped, the others kept");
    assert_eq!(session.frame_count(), 151);
    let notes: Vec<String> = session.recovered.iter().map(ToString::to_string).collect();
    let has = |needle: &str| notes.iter().any(|n| n.contains(needle));
    assert!(has("timeline.jsonl:12: the last line was cut off mid-write"), "{notes:?}");
    assert!(has("kept the 11 steps before it"), "{notes:?}");
    assert!(has("openface.csv:153: the last line was cut off"), "{notes:?}");
    assert!(has("arrivals.csv:154: the last line was cut off"), "{notes:?}");

    let output = empathic(&["session", "check", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let text = support::stdout(&output);
    assert!(text.contains("recovered: ") && text.contains("timeline.jsonl:12"), "{text}");
    // Readable, but a session killed mid-episode is not whole: training leaves it out.
    assert!(text.contains("not usable for training: it was never finalised"), "{text}");
    assert!(text.ends_with("1 readable (0 usable for training, 1 not), 0 unreadable\n"), "{text}");
}

#[test]
fn a_corrupt_line_inside_a_file_is_reported_with_its_number() {
    let cases: [(&str, usize, &str, &str); 5] = [
        (
            "timeline.jsonl",
            5,
            "{\"step\":4,\"t_s\":",
            "timeline.jsonl:5: not a valid line of steps",
        ),
        ("openface.csv", 10, "10, 0, 0.3, oops", "openface.csv:10: column `confidence`"),
        ("arrivals.csv", 7, "6,0.5,maybe", "arrivals.csv:7: `maybe` is not header, frame or bad"),
        (
            "arrivals.csv",
            7,
            "4,0.5,frame",
            "arrivals.csv:7: line number 4 after line 5 (arrival times are written in line order)",
        ),
        ("timeline.jsonl", 3, "{\"step\":7}", "timeline.jsonl:3: not a valid line of steps"),
    ];
    for (file, line, text, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = cut_off_session(dir.path());
        replace_line(&path.join(file), line, text);
        let error = Session::open(&path).unwrap_err().to_string();
        assert!(error.contains(expected), "{file}: {error}");
        let output = empathic(&["session", "check", dir.path().to_str().unwrap()]);
        assert_eq!(output.status.code(), Some(1), "{file}");
        assert!(support::stdout(&output).contains("UNREADABLE"), "{file}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = cut_off_session(dir.path());
    let steps = std::fs::read_to_string(path.join("timeline.jsonl")).unwrap();
    let swapped = steps.replacen("{\"step\":3,", "{\"step\":4,", 1);
    std::fs::write(path.join("timeline.jsonl"), swapped).unwrap();
    let error = Session::open(&path).unwrap_err().to_string();
    assert!(error.contains("timeline.jsonl:4: step 4 where step 3 was due"), "{error}");
}

#[test]
fn session_json_mistakes_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = cut_off_session(dir.path());
    let meta = std::fs::read_to_string(path.join("session.json")).unwrap();
    std::fs::write(
        path.join("session.json"),
        meta.replace("\"format_version\": 1", "\"format_version\": 9"),
    )
    .unwrap();
    let error = Session::open(&path).unwrap_err().to_string();
    assert!(error.contains("session.json: session format version 9 is not supported"), "{error}");
    std::fs::write(path.join("session.json"), &meta[..meta.len() / 2]).unwrap();
    let error = Session::open(&path).unwrap_err().to_string();
    assert!(error.contains("session.json:"), "{error}");
    std::fs::remove_file(path.join("session.json")).unwrap();
    let error = Session::open(&path).unwrap_err().to_string();
    assert!(error.contains("is not a session folder"), "{error}");
}

/// A headless recording at 10 steps/s with the simulated observer.
fn start_recording(out: &Path) -> (Child, Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(["record", "--headless", "--pace", "10", "--participant", "p1", "--tail", "0"])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (sender, lines) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if sender.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    (child, lines)
}

/// The next line starting with `prefix`, within a generous timeout.
fn line_starting(lines: &Receiver<String>, prefix: &str) -> String {
    loop {
        let line = lines.recv_timeout(Duration::from_secs(60)).expect("the recording reports");
        if line.starts_with(prefix) {
            return line;
        }
    }
}

/// The number after `key ` in a progress line.
fn figure(line: &str, key: &str) -> f64 {
    let rest = &line[line.find(key).unwrap() + key.len()..];
    let number: String = rest.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
    number.parse().unwrap()
}

#[test]
fn a_recording_killed_with_sigkill_keeps_everything_up_to_the_last_second() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, lines) = start_recording(dir.path());
    let folder =
        PathBuf::from(line_starting(&lines, "recording ").trim_start_matches("recording "));
    let progress = line_starting(&lines, "t=3.");
    child.kill().unwrap();
    child.wait().unwrap();
    let reported_step = figure(&progress, "step ") as usize;
    let reported_frames = figure(&progress, "frames ") as usize;
    let t = figure(&progress, "t=");

    let session = Session::open(&folder).unwrap();
    assert_eq!(session.meta.status, Status::Recording);
    assert!(session.step_count() >= reported_step, "{} < {reported_step}", session.step_count());
    assert!(
        session.frame_count() >= reported_frames,
        "{} < {reported_frames}",
        session.frame_count()
    );
    let last_arrival = session.segments[0].arrived.unwrap().last_arrival_s;
    assert!(last_arrival >= t - 1.0, "reactions up to {last_arrival} s of {t} s");
    let last_step = session.steps.last().unwrap().t_s;
    assert!(last_step >= t - 1.0, "steps up to {last_step} s of {t} s");
    let offset = session.offset_s().unwrap();
    assert!(offset.abs() < 0.2, "the simulated observer starts with the session: {offset}");
    assert!(session.recovered.iter().any(|r| r.message.contains("not finalised")));
    assert!(session.untrainable().is_none());
}

#[test]
fn sigint_sigterm_and_sighup_finalise_the_session() {
    let runs: Vec<_> = [
        ("INT", 130, "stopped by a signal"),
        ("TERM", 143, "stopped by a signal"),
        ("HUP", 129, "hangup"),
    ]
    .into_iter()
    .map(|(signal, status, reason)| {
        let dir = tempfile::tempdir().unwrap();
        let (child, lines) = start_recording(dir.path());
        (signal, status, reason, dir, child, lines)
    })
    .collect();
    for (signal, code, reason, _dir, mut child, lines) in runs {
        let folder =
            PathBuf::from(line_starting(&lines, "recording ").trim_start_matches("recording "));
        line_starting(&lines, "t=1.");
        let status =
            Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status();
        assert!(status.unwrap().success());
        assert_eq!(child.wait().unwrap().code(), Some(code), "SIG{signal}: 128 + its number");
        let saved = line_starting(&lines, "saved ");
        assert!(saved.contains(": aborted,"), "{saved}");
        let session = Session::open(&folder).unwrap();
        assert_eq!(session.meta.status, Status::Aborted, "SIG{signal}");
        assert_eq!(session.meta.end.as_ref().unwrap().reason, reason, "SIG{signal}");
        assert!(session.recovered.is_empty(), "{:?}", session.recovered);
        let ClockSetting::Estimated { segments } = &session.meta.clock else {
            panic!("a live session estimates its clock");
        };
        assert_eq!(segments.len(), 1);
        assert!((segments[0].offset_s - session.offset_s().unwrap()).abs() < 1e-9);
    }
}

#[test]
fn names_are_checked_and_sessions_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let out_arg = out.to_str().unwrap();
    for (participant, reason) in [("../evil", "`..`"), ("/abs", "absolute"), ("a/b", "separator")] {
        let output =
            empathic(&["record", "--headless", "--participant", participant, "--out", out_arg]);
        assert_eq!(output.status.code(), Some(2), "{participant}");
        let message = stderr(&output);
        assert!(message.contains("bad participant") && message.contains(reason), "{message}");
    }
    assert!(!dir.path().join("evil").exists());
    let args = [
        "record",
        "--headless",
        "--participant",
        "p2",
        "--steps",
        "3",
        "--pace",
        "50",
        "--tail",
        "1",
    ];
    for _ in 0..2 {
        let mut all = args.to_vec();
        all.extend(["--out", out_arg]);
        let output = empathic(&all);
        let said = format!("{}{}", support::stdout(&output), stderr(&output));
        assert!(output.status.success(), "{}: {said}", output.status);
    }
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["p2-mixed-seed0", "p2-mixed-seed0-2"]);
    let output = empathic(&[
        "record",
        "--headless",
        "--participant",
        "p2",
        "--name",
        "x/y",
        "--out",
        out_arg,
    ]);
    assert!(stderr(&output).contains("bad session name \"x/y\""), "{}", stderr(&output));
}

#[test]
fn following_a_missing_file_is_an_error_unless_waiting_and_no_frames_is_said_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let missing = dir.path().join("nosuch.csv");
    let mut args = vec!["record", "--headless", "--participant", "p1", "--steps", "3"];
    args.extend(["--pace", "50", "--tail", "0", "--out", out.to_str().unwrap()]);
    args.extend(["--follow", missing.to_str().unwrap()]);
    let output = empathic(&args);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("nosuch.csv: the file does not exist; start OpenFace first"),
        "{}",
        stderr(&output)
    );
    assert!(!out.exists(), "nothing is recorded");
    args.push("--wait-for-file");
    let output = empathic(&args);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let text = support::stdout(&output);
    assert!(text.contains("0 reaction frames") && text.contains("NO REACTIONS"), "{text}");

    let mut waiting = vec!["record", "--headless", "--participant", "p1", "--steps", "15"];
    waiting.extend(["--pace", "10", "--tail", "0", "--out", out.to_str().unwrap()]);
    waiting.extend(["--follow", missing.to_str().unwrap(), "--wait-for-file"]);
    let output = empathic(&waiting);
    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    let text = support::stdout(&output);
    let progress = text.lines().find(|l| l.starts_with("t=")).unwrap_or_else(|| panic!("{text}"));
    let said = format!("FILE MISSING: {} (waiting for OpenFace)", missing.display());
    assert!(progress.contains(&said), "{text}");
}

/// `session check` on one session folder: its exit status and what it printed.
fn check(dir: &Path) -> (Option<i32>, String) {
    let output = empathic(&["session", "check", dir.to_str().unwrap()]);
    (output.status.code(), support::stdout(&output))
}

#[test]
fn a_complete_session_whose_timeline_lost_its_end_is_not_usable() {
    let dir = tempfile::tempdir().unwrap();
    let session = support::copied_session("sim-00-mixed-seed2020", dir.path(), &[]);
    let timeline = session.join("timeline.jsonl");
    let text = std::fs::read_to_string(&timeline).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Cut at a line's end (21 lines: the initial field and 20 of the 40 steps), then
    // mid-line too, as a copy that stopped part-way leaves it.
    for cut in [lines[..21].join("\n") + "\n", lines[..21].join("\n") + "\n{\"step\":21,"] {
        std::fs::write(&timeline, cut).unwrap();
        let (code, text) = check(&session);
        assert_eq!(code, Some(1), "{text}");
        assert!(text.contains("steps 20/40"), "{text}");
        assert!(
            text.contains(
                "not usable for training: session.json says the whole episode was shown (40 \
                 steps) but timeline.jsonl holds 20: the rest of the timeline is lost"
            ),
            "{text}"
        );
        assert!(text.ends_with("1 readable (0 usable for training, 1 not), 0 unreadable\n"));
    }
}

#[test]
fn a_deleted_reaction_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    // Written whole (simulated): the session has no openface.csv at all.
    let simulated = support::copied_session("sim-00-mixed-seed2020", dir.path(), &["openface.csv"]);
    let (code, text) = check(&simulated);
    assert_eq!(code, Some(1), "{text}");
    let named = format!(
        "not usable for training: its reaction file {} is missing",
        simulated.join("openface.csv").display()
    );
    assert!(text.contains(&named), "{text}");
    // Recorded live: its arrival times are still there.
    let live = cut_off_session(dir.path());
    std::fs::remove_file(live.join("openface.csv")).unwrap();
    let session = Session::open(&live).unwrap();
    assert_eq!(session.missing_reactions, Some(live.join("openface.csv")));
    assert_eq!(
        session.untrainable(),
        Some(format!("its reaction file {} is missing", live.join("openface.csv").display()))
    );
    // A live recording that no line reached has no reaction file, and none is missing.
    std::fs::remove_file(live.join("arrivals.csv")).unwrap();
    let session = Session::open(&live).unwrap();
    assert_eq!(session.missing_reactions, None);
    assert_eq!(session.untrainable().as_deref(), Some("it has no reaction frames"));
}

#[test]
fn following_a_finished_file_warns_at_once_and_the_session_is_unusable() {
    let dir = tempfile::tempdir().unwrap();
    let finished = dir.path().join("webcam.csv");
    let bundled =
        concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/sim-00-mixed-seed2020/openface.csv");
    std::fs::copy(bundled, &finished).unwrap();
    let a_minute_ago = std::time::SystemTime::now() - Duration::from_secs(60);
    std::fs::File::options()
        .write(true)
        .open(&finished)
        .unwrap()
        .set_modified(a_minute_ago)
        .unwrap();
    let out = dir.path().join("sessions");
    let output = empathic(&[
        "record",
        "--participant",
        "p1",
        "--out",
        out.to_str().unwrap(),
        "--headless",
        "--steps",
        "16",
        "--pace",
        "2",
        "--tail",
        "0",
        "--follow",
        finished.to_str().unwrap(),
    ]);
    let warning = stderr(&output);
    assert!(warning.starts_with("warning: --follow "), "said at once: {warning}");
    assert!(warning.contains("the session gets no live reactions"), "{warning}");
    let session = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let check = empathic(&["session", "check", session.to_str().unwrap()]);
    assert_eq!(check.status.code(), Some(1));
    let text = support::stdout(&check);
    assert!(
        text.contains(
            "not usable for training: its reactions did not arrive as they were captured"
        ) || text.contains("not usable for training: it has no reaction frames"),
        "{text}"
    );
}

/// `command` (`record` or `live`) following a copy of a bundled OpenFace file finished a
/// minute ago, headless, for `steps` at `pace`: what it said and the session's check.
fn follow_finished(command: &str, steps: &str, pace: &str) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let finished = dir.path().join("webcam.csv");
    let bundled =
        concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/sim-00-mixed-seed2020/openface.csv");
    std::fs::copy(bundled, &finished).unwrap();
    let a_minute_ago = std::time::SystemTime::now() - Duration::from_secs(60);
    let file = std::fs::File::options().write(true).open(&finished).unwrap();
    file.set_modified(a_minute_ago).unwrap();
    let out = dir.path().join("sessions");
    let output = empathic(&[
        command,
        "--participant",
        "p1",
        "--out",
        out.to_str().unwrap(),
        "--headless",
        "--steps",
        steps,
        "--pace",
        pace,
        "--tail",
        "0",
        "--follow",
        finished.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let session = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let check = empathic(&["session", "check", session.to_str().unwrap()]);
    assert_eq!(check.status.code(), Some(1), "{}", support::stdout(&check));
    (stderr(&output), support::stdout(&check))
}

#[test]
fn following_a_finished_file_through_an_episode_of_a_second_is_unusable_for_that_reason() {
    let (warning, check) = follow_finished("record", "20", "20");
    assert!(warning.starts_with("warning: --follow "), "said at once: {warning}");
    assert!(
        check.contains(
            "not usable for training: its reactions did not arrive as they were captured"
        ),
        "not the clock offset: {check}"
    );
}

#[test]
fn live_following_a_finished_file_warns_at_once_and_the_session_is_unusable() {
    let (warning, check) = follow_finished("live", "8", "2");
    assert!(warning.starts_with("warning: --follow "), "said at once: {warning}");
    assert!(warning.contains("the session gets no live reactions"), "{warning}");
    assert!(
        check.contains(
            "not usable for training: its reactions did not arrive as they were captured"
        ),
        "{check}"
    );
}
