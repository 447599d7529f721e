//! Importing separately recorded parts: a reference episode and an OpenFace CSV with a
//! known offset line up within a frame; exports go back to `.record` and CSV.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::reactions::features::Stride;
use empathic::reactions::observer::{Difficulty, FPS, Population, simulate};
use empathic::reactions::windows::event_frame;
use empathic::robotaxi::Recording;
use empathic::robotaxi::episode::{observer_timeline, steady_step_times};
use empathic::session::Session;
use empathic::timeline::{EventKind, TimedEvent, Timeline};
use support::{empathic, stderr, stdout};

/// The video started this long before the episode.
const VIDEO_LEAD_S: f64 = 7.3;

/// A simulated person watching reference episode 2 in a video that started
/// [`VIDEO_LEAD_S`] before it: the CSV and annotations, written into `dir`.
fn simulated_video(dir: &Path, step_times: &[f64]) -> (PathBuf, PathBuf) {
    let recording = support::study_episode(2);
    let timeline = observer_timeline(&recording, step_times);
    let shifted = Timeline::new(
        timeline.duration_s + VIDEO_LEAD_S + 4.0,
        timeline
            .events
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
    let simulation = simulate(&person, &shifted, 0);
    let csv = dir.join("video.csv");
    let annotations = dir.join("annotations.json");
    std::fs::write(&csv, simulation.csv).unwrap();
    std::fs::write(&annotations, simulation.annotations.to_json()).unwrap();
    (csv, annotations)
}

fn import(dir: &Path, offset_ms: &str, extra: &[&str]) -> Session {
    let (csv, annotations) = simulated_video(dir, &steady_step_times(201, 1.2));
    let out = dir.join(format!("sessions-{offset_ms}"));
    let record = support::study_episode_file(dir, 2);
    let mut args = vec!["session", "import", "--participant", "p07", "--offset-ms", offset_ms];
    args.extend(["--record", record.to_str().unwrap(), "--openface-csv", csv.to_str().unwrap()]);
    args.extend(["--annotations", annotations.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    args.extend(extra);
    let output = empathic(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let dir = out.join("p07-episode_2");
    assert_eq!(stdout(&output), format!("imported {}\n", dir.display()));
    Session::open(&dir).unwrap()
}

/// How far, in seconds and in pooled frames (stride 1), the session places the rewards
/// on the reaction clock from when the simulated person actually saw them, at worst.
fn worst_misplacement(session: &Session) -> (f64, usize) {
    let truth = steady_step_times(201, 1.2);
    let frames = session.pooled_frames(Stride::LIVE).unwrap();
    let (mut seconds, mut off_by): (f64, usize) = (0.0, 0);
    for event in session.reward_events() {
        let placed = event.reaction_s.unwrap();
        let actual = truth[event.step] + VIDEO_LEAD_S;
        seconds = seconds.max((placed - actual).abs());
        let frame = |t: f64| event_frame(&frames, t).unwrap_or(usize::MAX / 2);
        off_by = off_by.max(frame(placed).abs_diff(frame(actual)));
    }
    (seconds, off_by)
}

#[test]
fn an_import_with_a_known_offset_places_events_within_one_frame() {
    let dir = tempfile::tempdir().unwrap();
    let session = import(dir.path(), "7300", &[]);
    assert_eq!(session.step_count(), 200);
    assert_eq!(session.offset_s(), Some(-VIDEO_LEAD_S));
    assert!(session.reward_events().len() > 10);
    let (seconds, frames) = worst_misplacement(&session);
    assert!(
        seconds <= 1.0 / FPS && frames <= 1,
        "events misplaced by {seconds} s, {frames} frames"
    );
    assert!(session.annotations.as_ref().is_some_and(|a| !a.intervals.is_empty()));
    assert!(!session.meta.simulated, "an import says where the CSV came from, not what made it");

    // The same parts imported without the offset are visibly out of line.
    let wrong = import(dir.path(), "0", &[]);
    let (seconds, frames) = worst_misplacement(&wrong);
    assert!(seconds > 7.0 && frames > 200, "{seconds} s, {frames} frames");
}

#[test]
fn given_step_times_are_kept_and_bad_ones_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    // Reward steps stay on screen half a second longer, as in the study's playback.
    let recording = support::study_episode(2);
    let mut times = vec![0.0];
    for step in &recording.steps[1..] {
        let hold = if step.reward != 0 { 0.5 } else { 0.0 };
        times.push(times.last().unwrap() + 1.0 / 1.2 + hold);
    }
    let file = dir.path().join("times.txt");
    let text = times.iter().map(f64::to_string).collect::<Vec<_>>().join("\n");
    std::fs::write(&file, format!("# shown at\n{text}\n")).unwrap();
    let (csv, _) = simulated_video(dir.path(), &times);
    let record = support::study_episode_file(dir.path(), 2);
    let out = dir.path().join("sessions");
    let args = |times: &Path| {
        let mut args = vec!["session", "import", "--participant", "p1", "--offset-ms", "7300"];
        args.extend([
            "--record",
            record.to_str().unwrap(),
            "--openface-csv",
            csv.to_str().unwrap(),
        ]);
        args.extend(["--step-times", times.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        args.iter().map(|s| (*s).to_owned()).collect::<Vec<String>>()
    };
    let run = |args: Vec<String>| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        empathic(&args)
    };
    let output = run(args(&file));
    assert!(output.status.success(), "{}", stderr(&output));
    let session = Session::open(&out.join("p1-episode_2")).unwrap();
    let stored = session.step_times();
    assert!(stored.iter().zip(&times).all(|(a, b)| (a - b).abs() < 1e-6));
    assert_eq!(session.meta.steps_per_second, None);

    std::fs::write(&file, "0\n0.8\nsoon\n").unwrap();
    let output = run(args(&file));
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("times.txt:3: `soon` is not a time in seconds"),
        "{}",
        stderr(&output)
    );
    std::fs::write(&file, "0\n0.8\n0.5\n").unwrap();
    assert!(stderr(&run(args(&file))).contains("times.txt:3: 0.5 s is before the step before it"));
    std::fs::write(&file, "0\n0.8\n").unwrap();
    assert!(
        stderr(&run(args(&file)))
            .contains("201 blocks (the initial field and each step) but 2 step times")
    );
}

#[test]
fn exports_round_trip_to_record_and_write_features_and_windows() {
    let dir = tempfile::tempdir().unwrap();
    let session = import(dir.path(), "7300", &[]);
    let folder = session.dir.to_str().unwrap().to_owned();
    let record = dir.path().join("back.record");
    let features = dir.path().join("features.csv");
    let windows = dir.path().join("windows.csv");
    let output = empathic(&[
        "session",
        "export",
        &folder,
        "--record",
        record.to_str().unwrap(),
        "--features",
        features.to_str().unwrap(),
        "--windows",
        windows.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let verified = empathic(&["robotaxi", "verify", record.to_str().unwrap()]);
    assert!(verified.status.success(), "{}", stdout(&verified));
    assert!(stdout(&verified).contains("200 transitions, 0 violations"));
    let original = support::study_episode(2);
    let back = Recording::read(&record).unwrap();
    let blocks = |r: &Recording| {
        r.steps
            .iter()
            .map(|s| {
                (s.field.clone(), s.reward, s.end, s.punch, s.last_punched, s.heading, s.policy)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(blocks(&back), blocks(&original));
    let unknown = session.steps.iter().skip(1).filter(|s| s.action.is_none()).count();
    assert!(unknown > 0, "some moves into walls, whose action only the file's counts tell");
    for name in [
        "action_counter_0",
        "action_counter_1",
        "action_counter_2",
        "sum_episode_rewards",
        "good_fruits_eaten",
        "bad_fruits_eaten",
        "lava_crossed",
        "timesteps_survived",
    ] {
        assert_eq!(back.statistic(name), original.statistic(name), "{name}");
    }

    let features = std::fs::read_to_string(features).unwrap();
    let header = features.lines().next().unwrap();
    assert!(header.starts_with("frame,reaction_s,session_s,AU01_c,"));
    assert_eq!(header.split(',').count(), 3 + 89);
    assert_eq!(features.lines().count() - 1, session.pooled_frames(Stride::DEFAULT).unwrap().len());
    let windows = std::fs::read_to_string(windows).unwrap();
    let header = windows.lines().next().unwrap();
    assert_eq!(header.split(',').count(), 6 + 13 * 89);
    let events = session.reward_events().len();
    assert_eq!(windows.lines().count() - 1, events, "every event lies inside the video");
    let again = empathic(&["session", "export", &folder, "--record", record.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("never overwritten"), "{}", stderr(&again));
}

/// `session import` of reference episode 2 with the reactions `csv` into `out`.
fn import_episode_2(csv: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let record = support::study_episode_file(csv.parent().unwrap(), 2);
    let mut args = vec!["session", "import", "--record", record.to_str().unwrap()];
    args.extend(["--openface-csv", csv.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    args.extend(extra);
    empathic(&args)
}

#[test]
fn import_mistakes_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("short.csv");
    std::fs::write(&csv, "frame, timestamp, confidence\n1, 0.0, 0.9\n").unwrap();
    let out = dir.path().join("out");
    let import_as =
        |participant: &str| import_episode_2(&csv, &out, &["--participant", participant]);
    let output = import_as("p1");
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("short.csv: missing column `success`"), "{}", stderr(&output));
    assert!(!out.join("p1-episode_2").exists(), "nothing is written for a failed import");
    let output = import_as("p 1");
    assert!(stderr(&output).contains("bad participant \"p 1\""), "{}", stderr(&output));
}

#[test]
fn reactions_that_miss_the_episode_are_refused_and_a_partial_overlap_is_stated() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = simulated_video(dir.path(), &steady_step_times(201, 1.2));
    let out = dir.path().join("out");
    let import_at = |offset_ms: &str| {
        import_episode_2(&csv, &out, &["--participant", "p07", "--offset-ms", offset_ms])
    };
    let output = import_at("500000");
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(message.contains("video.csv: its frames (0.0 s to "), "{message}");
    assert!(message.contains("do not overlap the episode, shown from 500.0 s"), "{message}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(), "nothing written");

    // The video ends 4 s after the episode; started 40 s late, it misses the last 36 s.
    let output = import_at("47300");
    assert!(output.status.success(), "{}", stderr(&output));
    let message = stderr(&output);
    assert!(
        message.contains(
            "video.csv: the reactions cover 156 of 200 steps (78 %) and 37 of 49 reward events \
             (76 %); the rest was shown outside the reactions (check --offset-ms)"
        ),
        "{message}"
    );
}

#[test]
fn import_reads_the_face_asked_for_and_keeps_every_line() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, _) = simulated_video(dir.path(), &steady_step_times(201, 1.2));
    let single = std::fs::read_to_string(&csv).unwrap();
    let doubled = dir.path().join("two-faces.csv");
    std::fs::write(&doubled, support::two_faces(&single)).unwrap();
    let out = dir.path().join("out");
    let output = import_episode_2(
        &doubled,
        &out,
        &["--participant", "p1", "--offset-ms", "7300", "--face", "1"],
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let rows = single.lines().count() - 1;
    let said = format!("kept face 1 ({rows} rows), left out {rows} rows of other faces");
    assert!(stderr(&output).contains(&said), "{}", stderr(&output));
    let imported = Session::open(&out.join("p1-episode_2")).unwrap();
    assert_eq!(imported.meta.face, 1);
    assert_eq!((imported.frame_count(), imported.segments[0].other_faces), (rows, rows));
    assert!(crate::support::segment_frames(&imported.segments[0]).iter().all(|f| f.face_id == 1));
    let copy = std::fs::read(out.join("p1-episode_2/openface.csv")).unwrap();
    assert_eq!(copy, std::fs::read(&doubled).unwrap(), "both faces' rows are kept in the copy");
}

#[test]
fn importing_another_sessions_annotations_or_the_same_episode_twice_is_said() {
    use empathic::reactions::annotations::Annotations;
    let dir = tempfile::tempdir().unwrap();
    let (csv, annotations) = simulated_video(dir.path(), &steady_step_times(201, 1.2));
    // Another session's annotations: on a video whose clock is 1000 s further on.
    let text = std::fs::read_to_string(&annotations).unwrap();
    let mut other = Annotations::from_json(&text, "annotations.json").unwrap();
    for interval in &mut other.intervals {
        interval.onset_s += 1000.0;
        interval.offset_s += 1000.0;
    }
    let others = dir.path().join("other-annotations.json");
    std::fs::write(&others, other.to_json()).unwrap();
    let out = dir.path().join("out");
    let import = |extra: &[&str]| {
        let args = [&["--participant", "p07", "--offset-ms", "7300"][..], extra].concat();
        import_episode_2(&csv, &out, &args)
    };
    let output = import(&["--annotations", others.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stderr(&output);
    let misfit = format!(
        "warning: {}: {n} of its {n} intervals lie outside these reactions",
        others.display(),
        n = other.intervals.len()
    );
    assert!(said.contains(&misfit), "{said}");
    assert!(said.contains("are they another session's annotations?"), "{said}");

    let output = import(&["--annotations", annotations.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stderr(&output);
    assert!(!said.contains("intervals lie outside"), "its own annotations fit: {said}");
    let twice = format!(
        "warning: participant p07 already has a session of episode episode_2 in {} \
         (p07-episode_2): training uses only one of them",
        out.display()
    );
    assert!(said.contains(&twice), "{said}");
    assert_eq!(stdout(&output), format!("imported {}\n", out.join("p07-episode_2-2").display()));
}

#[test]
fn annotations_from_another_sessions_folder_are_said_though_their_times_fit() {
    let dir = tempfile::tempdir().unwrap();
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions");
    let (own, other) =
        (bundled.join("sim-00-mixed-seed2020"), bundled.join("sim-01-mixed-seed2021"));
    let record = dir.path().join("sim-00.record");
    let export = empathic(&[
        "session",
        "export",
        own.to_str().unwrap(),
        "--record",
        record.to_str().unwrap(),
    ]);
    assert!(export.status.success(), "{}", stderr(&export));
    let import = |csv: &Path, annotations: &Path, out: &str| {
        empathic(&[
            "session",
            "import",
            "--record",
            record.to_str().unwrap(),
            "--openface-csv",
            csv.to_str().unwrap(),
            "--participant",
            "sim-00",
            "--annotations",
            annotations.to_str().unwrap(),
            "--out",
            dir.path().join(out).to_str().unwrap(),
        ])
    };
    // sim-01's annotations span the same 33 s as sim-00's reactions.
    let output = import(&own.join("openface.csv"), &other.join("annotations.json"), "a");
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stderr(&output);
    assert!(!said.contains("intervals lie outside"), "their times fit: {said}");
    let another = format!(
        "warning: {}: these are the annotations of session sim-01-mixed-seed2021 (participant \
         sim-01, episode mixed-seed2021: its folder's session.json) but the reactions {} are \
         session sim-00-mixed-seed2020's: are they another session's annotations?",
        other.join("annotations.json").display(),
        own.join("openface.csv").display()
    );
    assert!(said.contains(&another), "{said}");

    let output = import(&own.join("openface.csv"), &own.join("annotations.json"), "b");
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(!stderr(&output).contains("annotations of session"), "{}", stderr(&output));

    // Reactions outside any session: the participant tells.
    let video = dir.path().join("video.csv");
    std::fs::copy(own.join("openface.csv"), &video).unwrap();
    let output = import(&video, &other.join("annotations.json"), "c");
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stderr(&output);
    assert!(said.contains("but they are imported for participant sim-00"), "{said}");
    let output = import(&video, &own.join("annotations.json"), "d");
    assert!(!stderr(&output).contains("annotations of session"), "{}", stderr(&output));
}
