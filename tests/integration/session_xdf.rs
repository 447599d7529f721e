//! Sessions as XDF files: exported sessions import back equal (Robotaxi, robot sorting,
//! a live recording of two OpenFace runs); a LabRecorder-style file (an OpenFace LSL
//! bridge on another computer's clock, empathic's marker outlet, an EEG amplifier)
//! imports as sessions that `train` uses, its EEG kept in `extra.xdf`; unusable files
//! say which stream or chunk is wrong; pyxdf reads every stream we write.

use crate::support;

use std::path::{Path, PathBuf};

use empathic::reactions::observer::{Difficulty, Population, simulate};
use empathic::reactions::openface::parse_csv;
use empathic::robotaxi::EpisodeConfig;
use empathic::robotaxi::episode::{observer_timeline, steady_step_times};
use empathic::session::format::{
    BeliefUpdateLine, ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status, openface_file,
};
use empathic::session::markers::{Marker, session_markers};
use empathic::session::plan::ShownEpisode;
use empathic::session::xdf::{self as session_xdf, XdfImportSpec};
use empathic::session::{Recorder, Session};
use empathic::study::protocol::StudyAgent;
use empathic::xdf::{ChannelFormat, Element, Sample, StreamInfo, Values, XdfWriter};
use support::{empathic, stderr};

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions").join(name)
}

/// Exports `session` to `dir/<id>.xdf` and imports that into `dir/imported`.
fn round_trip(session: &Session, dir: &Path) -> Session {
    let file = dir.join(format!("{}.xdf", session.id()));
    std::fs::write(&file, session_xdf::export(session).unwrap()).unwrap();
    let spec = XdfImportSpec { file, streams: Vec::new() };
    let imported = session_xdf::import(&spec, &dir.join("imported")).unwrap();
    assert!(imported.extra.is_empty(), "{:?}", imported.extra);
    assert!(imported.warnings.is_empty(), "{:?}", imported.warnings);
    assert!(!imported.dir.join("extra.xdf").exists());
    Session::open(&imported.dir).unwrap()
}

/// What training, replay and export read is the same in both sessions: the facts of
/// session.json (but the folder name, the reactions' origin and how the clock was
/// found), the steps or samples shown, every frame of every segment, the placement of
/// each segment within a microsecond or two, annotations and proxy answers.
fn assert_same(original: &Session, back: &Session) {
    let comparable = |meta: &SessionMeta| SessionMeta {
        id: String::new(),
        reactions: ReactionOrigin::Stdin,
        clock: ClockSetting::Given { offset_s: 0.0 },
        ..meta.clone()
    };
    assert_eq!(comparable(&back.meta), comparable(&original.meta));
    assert_eq!(back.steps, original.steps);
    assert_eq!(back.segments.len(), original.segments.len());
    for (a, b) in original.segments.iter().zip(&back.segments) {
        assert_eq!(crate::support::segment_frames(b), crate::support::segment_frames(a));
        let (a, b) = (a.alignment.offset_s().unwrap(), b.alignment.offset_s().unwrap());
        assert!((a - b).abs() < 2e-6, "offset {a} became {b}");
    }
    assert_eq!(back.annotations, original.annotations);
    assert_eq!(back.proxy_answers, original.proxy_answers);
    assert_eq!(back.updates, original.updates);
    match (&original.sorting, &back.sorting) {
        (Some(a), Some(b)) => {
            assert_eq!(b.trajectory, a.trajectory);
            assert_eq!(b.table, a.table);
            let times = |s: &empathic::session::open::ShownTrajectory| {
                s.shown.iter().map(|x| (x.sample, x.t_s)).collect::<Vec<_>>()
            };
            assert_eq!(times(b), times(a));
        }
        (None, None) => {}
        _ => panic!("one session is robot sorting, the other not"),
    }
    let events = |s: &Session| {
        s.reward_events().iter().map(|e| (e.step, e.value, e.object)).collect::<Vec<_>>()
    };
    assert_eq!(events(back), events(original));
}

#[test]
fn a_bundled_session_exports_and_imports_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let original = Session::open(&bundled("sim-00-mixed-seed2020")).unwrap();
    assert!(original.annotations.is_some());
    assert_same(&original, &round_trip(&original, dir.path()));
}

#[test]
fn a_robot_sorting_session_exports_and_imports_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let original = Session::open(&support::robot_session(&dir.path().join("robot"))).unwrap();
    assert_same(&original, &round_trip(&original, dir.path()));
}

/// A live recording in-process: 20 steps at 2 steps/s, the simulated reactions to them
/// arriving 20 ms late, OpenFace restarting after the 10th step (a second segment on a
/// clock 7 s later), with a proxy answer; finalised as complete.
fn live_session(parent: &Path) -> PathBuf {
    let config = EpisodeConfig { steps: 20, ..EpisodeConfig::STUDY };
    let shown = ShownEpisode::play(StudyAgent::Mixed, 4, config);
    let clock = ClockSetting::Estimated { segments: Vec::new() };
    let meta = SessionMeta::new("p7", &shown, ReactionOrigin::Stdin, clock);
    let mut recorder = Recorder::create(parent, "p7-live", meta).unwrap();
    let times = steady_step_times(shown.recording.steps.len(), 2.0);
    for step in shown.timeline_steps(&times, Some(1_780_000_000_000)) {
        recorder.step(&step).unwrap();
    }
    let person = Population::new(3, Difficulty::Easy).person(1);
    let csv = simulate(&person, &observer_timeline(&shown.recording, &times), 0).csv;
    let frames = parse_csv(csv.as_bytes(), "sim").unwrap().frames;
    let header = csv.lines().next().unwrap();
    for (segment, offset) in [(0, -3.0), (1, 2.0)] {
        recorder.header(header, 0.0).unwrap();
        for (line, frame) in csv.lines().skip(1).zip(&frames) {
            let arrival = frame.timestamp + offset + 0.02;
            let second_half = arrival >= 5.0;
            if second_half == (segment == 1) {
                recorder.frame(line, arrival, frame.timestamp).unwrap();
            }
        }
        recorder.restart_reactions().unwrap();
    }
    let end = EndNote { reason: "shown to the end".into(), steps: 20, total: 0 };
    let dir = recorder.finish(Status::Complete, end, None).unwrap();
    let answer = empathic::session::format::ProxyAnswer {
        proxy: "a".into(),
        ranking: empathic::robotaxi::ObjectKind::ALL,
        unix_ms: Some(5),
        colours: None,
    };
    empathic::session::recorder::append_proxy_answer(&dir, &answer).unwrap();
    dir
}

#[test]
fn a_live_recording_of_two_openface_runs_imports_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let original = Session::open(&live_session(&dir.path().join("live"))).unwrap();
    assert_eq!(original.segments.len(), 2);
    assert_eq!(original.proxy_answers.len(), 1);
    assert_same(&original, &round_trip(&original, dir.path()));
}

/// The OpenFace computer's LSL clock is this far behind the recording computer's.
const REMOTE_BEHIND_S: f64 = 1000.0;
/// The recording computer's LSL clock when the session clock read 0.
const LSL_ZERO_S: f64 = 6000.0;

/// A stream header as liblsl writes it (LabRecorder copies it whole).
fn lsl_info(info: &StreamInfo, name: &str, uid: &str) -> StreamInfo {
    let mut info = StreamInfo { name: name.to_owned(), ..info.clone() };
    info.source_id = format!("{uid}-source");
    info
}

/// `session` as LabRecorder records it beside empathic's `--lsl` outlet: an OpenFace
/// bridge on another computer (every column of the CSV but `face_id`, double64, stamps
/// on that computer's clock, ClockOffset chunks every 5 s), the `empathic-events`
/// outlet (its `episode_start` marker holding the session's facts at its start), and an
/// 8-channel EEG amplifier at 250 Hz; `openface_streams` bridges of the same face.
fn labrecorder_file(session: &Session, openface_streams: usize) -> Vec<u8> {
    let header = Element::new("info").with("datetime", "2026-03-01T14:05:09+0000");
    let mut writer = XdfWriter::new(Vec::new(), &header).unwrap();
    let csv = std::fs::read_to_string(session.dir.join(openface_file(1))).unwrap();
    let mut lines = csv.lines();
    let labels: Vec<&str> = lines.next().unwrap().split(',').map(str::trim).collect();
    let kept: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] != "face_id").collect();
    let bridge = kept.iter().fold(
        StreamInfo::new("OpenFace", "FacialFeatures", ChannelFormat::Double64, 30.0),
        |info, &i| info.channel(labels[i], ""),
    );
    let offset = session.offset_s().unwrap();
    let frames: Vec<Sample> = lines
        .map(|line| {
            let values: Vec<f64> = line.split(',').map(|v| v.trim().parse().unwrap()).collect();
            let captured = values[2] + offset;
            Sample {
                stamp: LSL_ZERO_S + captured - REMOTE_BEHIND_S,
                values: Values::Numeric(kept.iter().map(|&i| values[i]).collect()),
            }
        })
        .collect();
    let events = session_xdf::live_events_info(&session.meta.participant);
    let markers: Vec<Sample> = session_markers(session)
        .into_iter()
        .map(|(t, mut m)| {
            // The session's facts as the outlet has them when the episode starts.
            if let Marker::EpisodeStart { session: Some(meta), .. } = &mut m {
                meta.status = Status::Recording;
                meta.end = None;
            }
            Sample { stamp: LSL_ZERO_S + t, values: Values::Strings(vec![m.to_text()]) }
        })
        .collect();
    let eeg = (1..=8)
        .fold(StreamInfo::new("ActiChamp", "EEG", ChannelFormat::Float32, 250.0), |info, i| {
            info.channel(&format!("Ch{i}"), "microvolts")
        });
    let eeg_samples: Vec<Sample> = (0..250 * 20)
        .map(|i| Sample {
            stamp: LSL_ZERO_S - 1.0 + f64::from(i) / 250.0,
            values: Values::Numeric((0..8).map(|c| f64::from((i * 7 + c) % 41) - 20.0).collect()),
        })
        .collect();
    for n in 0..openface_streams {
        let name = if n == 0 { "OpenFace".to_owned() } else { format!("OpenFace-{}", n + 1) };
        writer.stream(1 + n as u32, &lsl_info(&bridge, &name, &format!("bridge{n}"))).unwrap();
    }
    writer.stream(10, &lsl_info(&events, "empathic-events", "events")).unwrap();
    writer.stream(11, &lsl_info(&eeg, "ActiChamp", "amp")).unwrap();
    // As LabRecorder interleaves them: a second of each stream at a time.
    let span = frames.last().unwrap().stamp + REMOTE_BEHIND_S + 2.0;
    let mut second = LSL_ZERO_S - 1.0;
    while second < span {
        writer.boundary().unwrap();
        let within = |s: &&Sample, shift: f64| (second..second + 1.0).contains(&(s.stamp + shift));
        let of = |samples: &[Sample], shift: f64| {
            samples.iter().filter(|s| within(s, shift)).cloned().collect::<Vec<_>>()
        };
        for n in 0..openface_streams {
            writer.samples(1 + n as u32, &of(&frames, REMOTE_BEHIND_S)).unwrap();
        }
        writer.samples(10, &of(&markers, 0.0)).unwrap();
        writer.samples(11, &of(&eeg_samples, 0.0)).unwrap();
        if ((second - LSL_ZERO_S) as i64).rem_euclid(5) == 0 {
            for n in 0..openface_streams {
                let remote = second - REMOTE_BEHIND_S;
                writer.clock_offset(1 + n as u32, remote, REMOTE_BEHIND_S + 1e-5).unwrap();
            }
            writer.clock_offset(10, second, 2e-6).unwrap();
            writer.clock_offset(11, second, -3e-6).unwrap();
        }
        second += 1.0;
    }
    writer.finish().unwrap()
}

#[test]
fn labrecorder_files_import_as_sessions_that_train_uses() {
    let dir = tempfile::tempdir().unwrap();
    let sessions = dir.path().join("sessions");
    let mut ids = Vec::new();
    for entry in std::fs::read_dir(bundled("")).unwrap() {
        let path = entry.unwrap().path();
        if !path.join("session.json").exists() {
            continue;
        }
        let original = Session::open(&path).unwrap();
        let file = dir.path().join(format!("{}.xdf", original.id()));
        std::fs::write(&file, labrecorder_file(&original, 1)).unwrap();
        let spec = XdfImportSpec { file, streams: Vec::new() };
        let imported = session_xdf::import(&spec, &sessions).unwrap();
        assert_eq!(
            imported.extra,
            ["ActiChamp (id 11, type EEG, 8 float32 channels, 5000 samples)"]
        );
        assert_eq!(imported.warnings, Vec::<String>::new());
        let imported = Session::open(&imported.dir).unwrap();
        assert_eq!(imported.id(), original.id());
        assert_eq!(imported.meta.status, Status::Complete);
        assert_eq!(imported.steps, original.steps);
        assert_eq!(imported.frame_count(), original.frame_count());
        // The clock offsets put the OpenFace computer's stamps back on the session clock,
        // to the 10 us (bridge) and 2 us (markers) the ClockOffset chunks add.
        let (a, b) = (original.offset_s().unwrap(), imported.offset_s().unwrap());
        assert!((b - a - 8e-6).abs() < 2e-6, "offset {a} became {b}");
        assert!(imported.meta.notes.contains("ActiChamp"), "{}", imported.meta.notes);
        let extra =
            empathic::xdf::read::read(&std::fs::read(imported.dir.join("extra.xdf")).unwrap())
                .unwrap();
        assert_eq!(extra.streams.len(), 1);
        assert_eq!(extra.streams[0].info.name, "ActiChamp");
        assert_eq!(extra.streams[0].samples.len(), 5000);
        ids.push(original.id().to_owned());
    }
    assert_eq!(ids.len(), 9);
    let run = dir.path().join("run");
    let output = empathic(&[
        "train",
        "--sessions",
        sessions.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--epochs",
        "1",
        "--repetitions",
        "1",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["data"]["simulated_sessions"], 9, "{summary}");
}

#[test]
fn files_without_one_usable_stream_or_with_a_broken_chunk_say_which() {
    let dir = tempfile::tempdir().unwrap();
    let original = Session::open(&bundled("sim-01-mixed-seed2021")).unwrap();
    let import = |bytes: &[u8], name: &str, streams: &[&str]| {
        let file = dir.path().join(name);
        std::fs::write(&file, bytes).unwrap();
        let streams = streams.iter().map(ToString::to_string).collect();
        let spec = XdfImportSpec { file, streams };
        session_xdf::import(&spec, &dir.path().join("out")).unwrap_err().to_string()
    };

    let two = labrecorder_file(&original, 2);
    let said = import(&two, "two.xdf", &[]);
    assert!(said.contains("two.xdf: 2 candidates for the OpenFace stream"), "{said}");
    assert!(said.contains("choose one with --stream NAME"), "{said}");
    let said = import(&two, "two.xdf", &["EEG"]);
    assert!(said.contains("--stream EEG chooses no usable stream: stream ActiChamp is not one: as OpenFace, its channel labels lack 45 of OpenFace's columns (frame, timestamp, confidence, ...)"), "{said}");
    let file = dir.path().join("two.xdf");
    let spec = XdfImportSpec { file, streams: vec!["OpenFace-2".into()] };
    let chosen = session_xdf::import(&spec, &dir.path().join("chosen")).unwrap();
    assert!(chosen.extra[0].starts_with("OpenFace (id 1, "), "{:?}", chosen.extra);
    let chosen = Session::open(&chosen.dir).unwrap();
    assert!(
        matches!(&chosen.meta.reactions, ReactionOrigin::Imported { file } if file.ends_with("(stream OpenFace-2)"))
    );
    let said = import(&two, "two.xdf", &["Nothing"]);
    assert!(said.contains("no stream is named or typed \"Nothing\""), "{said}");

    let exported = session_xdf::export(&original).unwrap();
    let file = empathic::xdf::read::read(&exported).unwrap();
    let events = file.streams.iter().find(|s| s.info.name == "empathic-events").unwrap();
    let without_face = file.subset(&exported, &[events.id]);
    let said = import(&without_face, "markers-only.xdf", &[]);
    assert!(
        said.contains("markers-only.xdf: no usable stream: it has no OpenFace stream"),
        "{said}"
    );
    assert!(said.contains("its streams: empathic-events (id 2, type Markers"), "{said}");

    // The first Samples chunk of the OpenFace stream, its count made larger than it is.
    let mut broken = exported.clone();
    let at = find_samples_chunk(&broken, 1);
    let count_at = at + 1 + 4 + 2 + 4; // [4][length u32][tag][stream id] then the count
    broken[count_at + 1..count_at + 5].copy_from_slice(&100_000_u32.to_le_bytes());
    let said = import(&broken, "broken.xdf", &[]);
    assert!(
        said.contains(&format!("broken.xdf: the Samples chunk of stream 1 at byte {at}: ")),
        "{said}"
    );
    assert!(!dir.path().join("out").join(original.id()).exists());
}

/// The offset of the first Samples chunk of stream `id` (written by our writer, whose
/// chunks of more than 255 bytes have 4-byte lengths).
fn find_samples_chunk(bytes: &[u8], id: u32) -> usize {
    let mut pos = 4;
    loop {
        let width = usize::from(bytes[pos]);
        let mut le = [0_u8; 8];
        le[..width].copy_from_slice(&bytes[pos + 1..pos + 1 + width]);
        let length = u64::from_le_bytes(le) as usize;
        let body = pos + 1 + width;
        let tag = u16::from_le_bytes([bytes[body], bytes[body + 1]]);
        let stream = u32::from_le_bytes(bytes[body + 2..body + 6].try_into().unwrap());
        if tag == 3 && stream == id {
            assert_eq!(width, 4);
            return pos;
        }
        pos = body + length;
    }
}

/// What pyxdf (the reference reader) makes of `file`, or why it cannot be run: the
/// JSON that `tests/python/pyxdf_streams.py` prints.
fn pyxdf(file: &Path) -> Result<serde_json::Value, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/pyxdf_streams.py");
    let output = std::process::Command::new("python3")
        .arg(&script)
        .arg(file)
        .output()
        .map_err(|e| format!("python3 cannot be run: {e}"))?;
    if !output.status.success() {
        let said = String::from_utf8_lossy(&output.stderr).into_owned();
        if said.contains("No module named 'pyxdf'") {
            return Err("pyxdf is not installed (pip install pyxdf)".to_owned());
        }
        panic!("pyxdf failed on {}: {said}", file.display());
    }
    Ok(serde_json::from_slice(&output.stdout).unwrap())
}

#[test]
fn pyxdf_reads_every_stream_channel_label_and_sample_of_what_we_export() {
    let dir = tempfile::tempdir().unwrap();
    let robot = support::robot_session(&dir.path().join("robot"));
    let live = live_session(&dir.path().join("live"));
    let online = online_session(&dir.path().join("online"));
    for folder in [bundled("sim-00-mixed-seed2020"), robot, live, online] {
        let session = Session::open(&folder).unwrap();
        let file = dir.path().join(format!("{}.xdf", session.id()));
        std::fs::write(&file, session_xdf::export(&session).unwrap()).unwrap();
        let read = match pyxdf(&file) {
            Ok(read) => read,
            Err(why) if std::env::var("CI").as_deref() != Ok("true") => {
                eprintln!("skipped: {why}; .ci/run installs it and requires this test");
                return;
            }
            Err(why) => panic!("CI=true needs pyxdf: {why}"),
        };
        assert_eq!(read["version"], "1.0");
        let streams = read["streams"].as_array().unwrap();
        let stream = |name: &str| streams.iter().find(|s| s["name"] == name);
        let face = stream("OpenFace").unwrap();
        let labels: Vec<&str> = session_xdf::openface_channels().iter().map(|c| c.0).collect();
        assert_eq!(face["labels"], serde_json::json!(labels));
        assert_eq!(face["format"], "float32");
        assert_eq!(face["samples"], session.frame_count());
        assert_eq!(face["footer_samples"], session.frame_count());
        assert_eq!(face["values_shape"], serde_json::json!([session.frame_count(), labels.len()]));
        let first = &session.segments[0];
        let stamp = first.rows.first.unwrap().1 + first.alignment.offset_s().unwrap();
        assert!((face["first"].as_f64().unwrap() - stamp).abs() < 1e-9, "{face}");
        let events = stream("empathic-events").unwrap();
        let markers = session_markers(&session);
        assert_eq!(events["type"], "Markers");
        assert_eq!(events["labels"], serde_json::json!(["event"]));
        assert_eq!(events["samples"], markers.len());
        assert_eq!(events["first_value"], markers[0].1.to_text());
        assert!((events["last"].as_f64().unwrap() - markers.last().unwrap().0).abs() < 1e-12);
        let mut expected = 2;
        if let Some(sorting) = &session.sorting {
            let trajectory = stream("empathic-trajectory").unwrap();
            assert_eq!(trajectory["samples"], sorting.shown.len());
            assert_eq!(trajectory["labels"][1], "q1");
            assert!(markers.iter().any(|(_, m)| m.to_text().contains(r#""event":"release""#)));
            expected += 1;
        }
        let beliefs = session.steps.iter().filter(|s| s.belief.is_some()).count();
        if beliefs > 0 {
            let belief = stream("empathic-belief").unwrap();
            assert_eq!(belief["samples"], beliefs);
            assert_eq!(belief["labels"].as_array().unwrap().len(), 7);
            assert_eq!(belief["labels"][6], "entropy");
            expected += 1;
        }
        if !session.updates.is_empty() {
            let mapping = stream("empathic-mapping").unwrap();
            assert_eq!(mapping["samples"], session.updates.len());
            assert_eq!(mapping["labels"], serde_json::json!(["step", "P(-5)", "P(-1)", "P(+6)"]));
            expected += 1;
        }
        assert_eq!(streams.len(), expected, "{}: {read}", session.id());
    }
}

/// A session whose timeline carries the belief and entropy after each update, as the
/// online agent records them.
fn online_session(parent: &Path) -> PathBuf {
    let source = Session::open(&bundled("sim-02-mixed-seed2022")).unwrap();
    let mut steps = source.steps.clone();
    for (i, step) in steps.iter_mut().enumerate().skip(1) {
        let mut belief = [1.0; 6];
        belief[i % 6] += i as f64;
        let total: f64 = belief.iter().sum();
        let belief = belief.map(|p| p / total);
        step.entropy = Some(-belief.iter().map(|p| p * p.ln()).sum::<f64>());
        step.belief = Some(belief);
    }
    // A pickup taken in 3 s after each reward, the mapping sure of its sign.
    let mut updates = String::new();
    for step in steps.iter().filter(|s| s.reward != 0) {
        let probabilities = if step.reward > 0 { [0.1, 0.2, 0.7] } else { [0.6, 0.3, 0.1] };
        let line = BeliefUpdateLine { step: step.step, t_s: step.t_s + 3.0, probabilities };
        updates.push_str(&serde_json::to_string(&line).unwrap());
        updates.push('\n');
    }
    let csv = std::fs::read(source.dir.join(openface_file(1))).unwrap();
    let parts = empathic::session::recorder::SessionParts {
        shown: empathic::session::recorder::SessionShown::Steps(&steps),
        reactions: &[empathic::session::recorder::ReactionFiles::csv(&csv)],
        annotations: None,
        extra_files: &[("updates.jsonl", updates.as_bytes())],
    };
    empathic::session::recorder::write_session(parent, "online", source.meta.clone(), parts)
        .unwrap()
}

#[test]
fn session_export_and_import_take_xdf_files_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.xdf");
    let session = bundled("sim-01-mixed-seed2020");
    let output = empathic(&[
        "session",
        "export",
        session.to_str().unwrap(),
        "--xdf",
        file.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(support::stdout(&output).contains("wrote"));
    let out = dir.path().join("lab");
    let import = |extra: &[&str]| {
        let mut args = vec!["session", "import", "--xdf", file.to_str().unwrap()];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra);
        empathic(&args)
    };
    let output = import(&[]);
    assert!(output.status.success(), "{}", stderr(&output));
    let said = support::stdout(&output);
    assert!(said.contains("imported") && said.contains("sim-01-mixed-seed2020"), "{said}");
    let output = import(&["--stream", "Nothing"]);
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("no stream is named or typed \"Nothing\""),
        "{}",
        stderr(&output)
    );
    let output = import(&["--participant", "p1"]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("cannot be used with"), "{}", stderr(&output));
    let check = empathic(&["session", "check", out.to_str().unwrap()]);
    assert!(check.status.success(), "{}{}", support::stdout(&check), stderr(&check));
}

#[test]
fn a_live_learning_session_exports_its_updates_and_imports_back_equal() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lab");
    let output = empathic(&[
        "live",
        "--participant",
        "p1",
        "--out",
        out.to_str().unwrap(),
        "--headless",
        "--pace",
        "20",
        "--steps",
        "60",
        "--tail",
        "1",
        "--difficulty",
        "easy",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let recorded = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let session = Session::open(&recorded).unwrap();
    assert!(!session.updates.is_empty(), "the belief took no pickup in");
    let pickups: Vec<usize> =
        session.steps.iter().filter(|s| s.reward != 0).map(|s| s.step).collect();
    for update in &session.updates {
        assert!(pickups.contains(&update.step), "{update:?} {pickups:?}");
        assert!((update.probabilities.iter().sum::<f64>() - 1.0).abs() < 1e-5, "{update:?}");
    }
    let back = round_trip(&session, dir.path());
    assert_same(&session, &back);
}
