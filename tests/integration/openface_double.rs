//! Following OpenFace as it really writes, through its test double (`openface-double`,
//! SIMULATED frames): 8 KB buffered chunks that end mid-line, the `-aus` rewrite of the
//! whole file at the end (fast and slow, short and long files), a crash and a new run
//! on the same path, and a named pipe.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use empathic::reactions::features::Stride;
use empathic::reactions::live::{FinalFile, LiveEvent, LiveSource, RestartCause};
use empathic::session::cohort::SessionSet;
use empathic::session::format::ReactionRows;

/// The double's command, with its knobs.
pub fn double(args: &[&str], knobs: &[(&str, String)]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_openface-double"));
    command.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    for (name, value) in knobs {
        command.env(name, value);
    }
    command
}

/// A stand-in video file (the double reads no pixels).
pub fn clip(dir: &Path) -> PathBuf {
    let path = dir.join("clip.avi");
    std::fs::write(&path, b"not really a video").unwrap();
    path
}

fn video_run(dir: &Path, csv: &Path, frames: usize, knobs: &[(&str, String)]) -> Child {
    let video = clip(dir);
    let mut all = vec![("OPENFACE_DOUBLE_FRAMES", frames.to_string())];
    all.extend(knobs.iter().cloned());
    let args = ["-f", video.to_str().unwrap(), "-aus", "-pose", "-of", csv.to_str().unwrap()];
    double(&args, &all).spawn().unwrap()
}

/// Polls until `done` holds for the events so far, failing after a generous timeout.
fn collect_until(source: &mut LiveSource, done: impl Fn(&[LiveEvent]) -> bool) -> Vec<LiveEvent> {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut events = Vec::new();
    while !done(&events) {
        assert!(Instant::now() < deadline, "timed out; got {} events", events.len());
        events.extend(source.poll());
        std::thread::sleep(Duration::from_millis(2));
    }
    events
}

fn frames(events: &[LiveEvent]) -> Vec<u64> {
    events
        .iter()
        .filter_map(|e| match e {
            LiveEvent::Frame { frame, .. } => Some(frame.frame),
            _ => None,
        })
        .collect()
}

fn final_file(events: &[LiveEvent]) -> Option<&FinalFile> {
    events.iter().find_map(|e| match e {
        LiveEvent::FinalFile(f) => Some(f),
        _ => None,
    })
}

fn is(kind: &str) -> impl Fn(&LiveEvent) -> bool + '_ {
    move |e| match e {
        LiveEvent::Rewrite { .. } => kind == "rewrite",
        LiveEvent::Restarted { .. } => kind == "restart",
        LiveEvent::BadLine { .. } => kind == "bad",
        _ => false,
    }
}

/// Follows one `-aus` video run of `frames` frames to its end and checks that every
/// live row came once and in order, that the rewrite was seen and never read as live
/// rows, and that the final file handed over is OpenFace's, byte for byte.
fn follow_a_rewritten_run(frames_in_video: usize, knobs: &[(&str, String)], poll: Duration) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("out.csv");
    let mut source = LiveSource::follow_every(&csv, poll);
    let mut child = video_run(dir.path(), &csv, frames_in_video, knobs);
    let mut events = collect_until(&mut source, |e| frames(e).len() == frames_in_video);
    assert!(child.wait().unwrap().success());
    std::thread::sleep(Duration::from_millis(50));
    events.extend(source.close(Duration::from_secs(5)));
    let expected: Vec<u64> = (1..=frames_in_video as u64).collect();
    assert_eq!(frames(&events), expected, "each frame once, in order");
    assert!(!events.iter().any(is("bad")), "no torn line");
    assert!(!events.iter().any(is("restart")), "the rewrite is not a new run");
    assert_eq!(events.iter().filter(|e| is("rewrite")(e)).count(), 1, "the rewrite is seen");
    let kept = final_file(&events).expect("the final file is handed over");
    assert!(kept.complete, "rows {} of {}", kept.rows, kept.live_rows);
    assert_eq!((kept.rows, kept.live_rows), (frames_in_video, frames_in_video));
    let on_disk = std::fs::read(&csv).unwrap();
    assert!(kept.bytes == on_disk, "the final file is OpenFace's, byte for byte");
    let text = String::from_utf8(on_disk).unwrap();
    assert!(text.lines().nth(1).unwrap().ends_with(".00"), "presence at two decimals");
}

#[test]
fn a_short_file_rewritten_at_once_is_never_read_as_live_rows() {
    // 20 rows of `-aus -pose` are under 8 KB: the live rows appear only when OpenFace
    // closes its file, and the rewrite follows a moment later.
    for poll in [Duration::from_millis(1), Duration::from_millis(300)] {
        follow_a_rewritten_run(20, &[], poll);
    }
}

#[test]
fn rewrites_of_longer_files_fast_and_slow_keep_live_and_final_apart() {
    follow_a_rewritten_run(170, &[], Duration::from_millis(20));
    follow_a_rewritten_run(600, &[], Duration::from_millis(250));
    let slow = [("OPENFACE_DOUBLE_REWRITE_DELAY_MS", "2".to_owned())];
    follow_a_rewritten_run(120, &slow, Duration::from_millis(20));
}

#[test]
fn a_rewrite_at_once_loses_the_unread_live_rows_but_never_doubles_them() {
    // OpenFace computes its final AU values before rewriting, which gives a follower tens
    // of milliseconds; without that pause the last live rows can be gone before they are
    // read. What was read stays in order, and the final file has every row.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("out.csv");
    let mut source = LiveSource::follow_every(&csv, Duration::from_millis(200));
    // Processed at 2,000 frames a second, so the follower sees the file grow.
    let knobs = [
        ("OPENFACE_DOUBLE_POSTPROCESS_MS", "0".to_owned()),
        ("OPENFACE_DOUBLE_SPEED", "2000".to_owned()),
    ];
    let mut child = video_run(dir.path(), &csv, 400, &knobs);
    assert!(child.wait().unwrap().success());
    std::thread::sleep(Duration::from_millis(300));
    let mut events = source.poll();
    events.extend(source.close(Duration::from_secs(5)));
    let live = frames(&events);
    assert_eq!(live, (1..=live.len() as u64).collect::<Vec<u64>>(), "a prefix, in order");
    assert!(!events.iter().any(is("bad")) && !events.iter().any(is("restart")));
    let kinds: Vec<String> = events
        .iter()
        .filter(|e| !matches!(e, LiveEvent::Frame { .. }))
        .map(|e| format!("{e:?}").chars().take(120).collect())
        .collect();
    let kept = final_file(&events)
        .unwrap_or_else(|| panic!("no final file: {} frames, {kinds:?}", live.len()));
    assert!(kept.complete && kept.rows == 400 && kept.live_rows == live.len(), "{kept:?}");
    assert!(kept.bytes == std::fs::read(&csv).unwrap());
}

#[test]
fn the_double_writes_8_kb_chunks_that_end_mid_line_and_the_real_header() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cam.csv");
    let knobs =
        [("OPENFACE_DOUBLE_FRAMES", "40".to_owned()), ("OPENFACE_DOUBLE_FPS", "200".to_owned())];
    let args = ["-device", "0", "-pose", "-gaze", "-2Dfp", "-of", csv.to_str().unwrap()];
    let mut child = double(&args, &knobs).spawn().unwrap();
    let mut sizes = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Ok(meta) = std::fs::metadata(&csv) {
            sizes.push(meta.len());
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let bytes = std::fs::read(&csv).unwrap();
    let growing: Vec<u64> = sizes.into_iter().filter(|&s| s < bytes.len() as u64).collect();
    assert!(growing.iter().all(|s| s % 8192 == 0), "{growing:?}");
    let mid_line = growing.iter().filter(|&&s| s > 0 && bytes[s as usize - 1] != b'\n').count();
    assert!(mid_line > 0, "chunks end mid-line: {growing:?}");
    // Without -aus nothing is post-processed: the live rows are the file.
    assert_eq!(String::from_utf8(bytes).unwrap().lines().count(), 41);

    let full = dir.path().join("full.csv");
    let header = full_header(dir.path(), &full);
    assert_eq!(header.split(", ").count(), 714, "a full run's 714 columns");
}

/// The header of a full run (no output flags) of the double, written to `csv`.
fn full_header(dir: &Path, csv: &Path) -> String {
    let knobs = [("OPENFACE_DOUBLE_FRAMES", "3".to_owned())];
    let video = clip(dir);
    let args = ["-f", video.to_str().unwrap(), "-of", csv.to_str().unwrap()];
    assert!(double(&args, &knobs).status().unwrap().success());
    let text = std::fs::read_to_string(csv).unwrap();
    text.lines().next().unwrap().to_owned()
}

#[test]
fn a_full_run_s_header_is_a_real_openface_file_s() {
    let Some(reference) = crate::support::authors_data() else { return };
    let real = std::fs::read_to_string(reference.join("openface/facsvatar_demo.csv")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let header = full_header(dir.path(), &dir.path().join("full.csv"));
    assert_eq!(header, real.lines().next().unwrap().trim_end_matches('\r'));
}

#[test]
fn a_crash_and_a_new_run_on_the_same_path_make_a_new_segment() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cam.csv");
    let mut source = LiveSource::follow_every(&csv, Duration::from_millis(20));
    let fast = ("OPENFACE_DOUBLE_FPS", "300".to_owned());
    let crash = [("OPENFACE_DOUBLE_CRASH_AFTER", "100".to_owned()), fast.clone()];
    let args = ["-device", "0", "-aus", "-pose", "-of", csv.to_str().unwrap()];
    let first = double(&args, &crash).output().unwrap();
    assert!(!first.status.success(), "it aborted");
    assert!(String::from_utf8_lossy(&first.stderr).contains("simulated crash after frame 100"));
    let crashed = std::fs::read(&csv).unwrap();
    assert_eq!(crashed.len() % 8192, 0, "what was not flushed died with it");
    let mut events = collect_until(&mut source, |e| !frames(e).is_empty());
    std::thread::sleep(Duration::from_millis(200));
    events.extend(source.poll());
    let live_before = frames(&events).len();
    assert!(live_before > 0 && live_before < 100);
    let second = [("OPENFACE_DOUBLE_FRAMES", "30".to_owned()), fast];
    assert!(double(&args, &second).status().unwrap().success());
    let later = collect_until(&mut source, |e| frames(e).len() == 30);
    let cause = later.iter().find_map(|e| match e {
        LiveEvent::Restarted { cause, .. } => Some(*cause),
        _ => None,
    });
    assert_eq!(cause, Some(RestartCause::Replaced));
    assert_eq!(frames(&later), (1..=30).collect::<Vec<u64>>());
    assert!(!later.iter().any(is("bad")));
}

#[test]
fn a_new_header_mid_stream_is_a_new_run() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.csv");
    let two = dir.path().join("two.csv");
    let video = clip(dir.path());
    for (out, n) in [(&one, "3"), (&two, "2")] {
        let args = ["-f", video.to_str().unwrap(), "-pose", "-aus", "-of", out.to_str().unwrap()];
        let knobs = [("OPENFACE_DOUBLE_FRAMES", n.to_owned())];
        assert!(double(&args, &knobs).status().unwrap().success());
    }
    let mut stream = std::fs::read(&one).unwrap();
    stream.extend(std::fs::read(&two).unwrap());
    let mut source = LiveSource::from_reader(std::io::Cursor::new(stream), "<stdin>");
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert_eq!(frames(&events), [1, 2, 3, 1, 2]);
    let restarts: Vec<RestartCause> = events
        .iter()
        .filter_map(|e| match e {
            LiveEvent::Restarted { cause, .. } => Some(*cause),
            _ => None,
        })
        .collect();
    assert_eq!(restarts, [RestartCause::NewHeader]);
    assert!(!events.iter().any(is("bad")));
}

#[test]
fn a_named_pipe_is_read_to_its_end_and_blocks_openface_at_its_rewrite() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.csv");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let mut source = LiveSource::follow_every(&fifo, Duration::from_millis(20));
    let video = clip(dir.path());
    let args = ["-f", video.to_str().unwrap(), "-aus", "-pose", "-of", fifo.to_str().unwrap()];
    let knobs = [("OPENFACE_DOUBLE_FRAMES", "50".to_owned())];
    let mut child = double(&args, &knobs).spawn().unwrap();
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert_eq!(frames(&events), (1..=50).collect::<Vec<u64>>());
    std::thread::sleep(Duration::from_millis(500));
    assert!(child.try_wait().unwrap().is_none(), "OpenFace hangs reading its pipe back");
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn a_named_pipe_without_au_columns_says_which_flags_add_them() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.csv");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let mut source = LiveSource::follow_every(&fifo, Duration::from_millis(20));
    let video = clip(dir.path());
    // Without -aus: with it OpenFace would block for ever reading its output back.
    let args = ["-f", video.to_str().unwrap(), "-pose", "-gaze", "-of", fifo.to_str().unwrap()];
    let knobs = [("OPENFACE_DOUBLE_FRAMES", "50".to_owned())];
    let mut child = double(&args, &knobs).spawn().unwrap();
    let events = collect_until(&mut source, |e| {
        e.iter().any(|e| matches!(e, LiveEvent::Failed(_) | LiveEvent::Ended { .. }))
    });
    assert!(child.wait().unwrap().success());
    let failure = events.iter().find_map(|e| match e {
        LiveEvent::Failed(error) => Some(error.to_string()),
        _ => None,
    });
    // The follower says what is missing and which flag adds it.
    let failure = failure.expect("a file without AU columns cannot be used");
    assert!(
        failure.contains("missing column `AU01_c` and 34 more AU columns (OpenFace's FeatureExtraction writes the AU columns with -aus)"),
        "{failure}"
    );
}

#[test]
#[expect(clippy::float_cmp, reason = "the same decimals parsed twice compare exactly")]
fn record_keeps_the_live_rows_and_openface_s_final_file_beside_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let csv = dir.path().join("of.csv");
    // A 60-frame video processed at 40 frames a second, then rewritten (-aus).
    let mut child = video_run(dir.path(), &csv, 60, &[("OPENFACE_DOUBLE_SPEED", "40".to_owned())]);
    let mut args = vec!["record", "--headless", "--participant", "p1", "--steps", "10"];
    args.extend(["--pace", "4", "--tail", "1", "--out", out.to_str().unwrap()]);
    args.extend(["--follow", csv.to_str().unwrap(), "--wait-for-file"]);
    let output = crate::support::empathic(&args);
    assert!(child.wait().unwrap().success());
    let text = crate::support::stdout(&output);
    assert!(output.status.success(), "{text}{}", crate::support::stderr(&output));
    assert!(text.contains("OpenFace rewrote its CSV (-aus post-processing)"), "{text}");
    let session = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let live = std::fs::read_to_string(session.join("openface.csv")).unwrap();
    let numbers: Vec<u64> =
        live.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(numbers, (1..=60).collect::<Vec<u64>>(), "each frame once, in order");
    assert!(live.lines().nth(1).unwrap().ends_with(".0"), "the live rows as received");
    let kept = std::fs::read(session.join("openface-final.csv")).unwrap();
    assert!(kept == std::fs::read(&csv).unwrap(), "OpenFace's final file, byte for byte");
    assert!(!session.join("openface-2.csv").exists(), "the rewrite is no second segment");
    let check = crate::support::empathic(&["session", "check", session.to_str().unwrap()]);
    let report = crate::support::stdout(&check);
    assert!(
        report.contains("segment 1: 60 frames")
            && report.contains("OpenFace's final file openface-final.csv: 60 frames"),
        "{report}"
    );

    // Training chooses: the live rows (what the agent saw) or OpenFace's final file, and
    // the choice is in the dataset's provenance.
    let stride = Stride::new(5).unwrap();
    for rows in [ReactionRows::Live, ReactionRows::Final] {
        let mut set = SessionSet::open(std::slice::from_ref(&session)).unwrap();
        set.use_reactions(rows);
        let opened = &set.sessions[0];
        let frames = crate::support::segment_frames(&opened.segments[0]);
        assert_eq!(frames.len(), 60);
        let au_r = frames[10].au_r;
        let live_au_r = crate::support::openface_au_r(&live, 10);
        assert_eq!(au_r == live_au_r, rows == ReactionRows::Live, "{rows:?}");
        let (cohort, _) = set.mapping_cohort(stride);
        assert_eq!(cohort.provenance.reactions, rows);
    }
    // A session without a final file is left out of final-row training, saying why.
    std::fs::remove_file(session.join("openface-final.csv")).unwrap();
    let mut set = SessionSet::open(std::slice::from_ref(&session)).unwrap();
    set.use_reactions(ReactionRows::Final);
    let reason = set.sessions[0].untrainable().unwrap_or_default();
    assert!(reason.contains("no OpenFace final file"), "{reason}");
}

#[test]
fn a_named_pipe_is_refused_before_recording_with_why() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.csv");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let out = dir.path().join("sessions");
    let mut args = vec!["record", "--headless", "--participant", "p1", "--out"];
    args.extend([out.to_str().unwrap(), "--follow", fifo.to_str().unwrap()]);
    let output = crate::support::empathic(&args);
    assert!(!output.status.success());
    let said = crate::support::stderr(&output);
    assert!(said.contains("a named pipe cannot be followed") && said.contains("-aus"), "{said}");
    assert!(!out.exists(), "nothing is recorded");
}
