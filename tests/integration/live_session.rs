//! A live session following a CSV that another thread writes as OpenFace would: every
//! line recorded with its arrival, the clock offset recovered, the episode stepped at
//! its pace, and the session complete when opened.

use std::io::Write;
use std::time::{Duration, Instant};

use empathic::app::action::Action;
use empathic::app::capture::ReactionPlan;
use empathic::app::recording::{RecordingRun, RecordingSession, RecordingSetup, RecordingState};
use empathic::reactions::observer::{Difficulty, Population};
use empathic::reactions::openface::{CsvWriter, Frame};
use empathic::robotaxi::EpisodeConfig;
use empathic::session::format::Status;
use empathic::session::plan::ShownEpisode;
use empathic::session::{Alignment, Session};
use empathic::study::protocol::StudyAgent;

/// OpenFace started capturing this long before the session.
const CAPTURE_LEAD_S: f64 = 5.0;

fn frame(number: u64, timestamp: f64) -> Frame {
    Frame {
        frame: number,
        face_id: 0,
        timestamp,
        confidence: 0.97,
        success: true,
        au_c: [0.0; 18],
        au_r: [0.2; 17],
        pose: [1.0, 2.0, 600.0, 0.1, 0.0, 0.0],
    }
}

fn setup(dir: &std::path::Path, reactions: ReactionPlan) -> RecordingSetup {
    RecordingSetup {
        sessions_dir: dir.join("sessions"),
        name: None,
        participant: "p1".to_owned(),
        condition: "observe".to_owned(),
        notes: "test".to_owned(),
        episode: ShownEpisode::play(
            StudyAgent::Mixed,
            3,
            EpisodeConfig { steps: 20, ..EpisodeConfig::STUDY },
        )
        .into(),
        steps_per_second: 20.0,
        reactions,
        tail: Duration::from_millis(300),
        outlets: None,
    }
}

/// Ticks with real time until the session is complete.
fn run(live: &mut RecordingSession) {
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut last = Instant::now();
    while !live.is_complete() {
        assert!(Instant::now() < deadline, "the session never completed");
        std::thread::sleep(Duration::from_millis(10));
        let now = Instant::now();
        live.update(Action::Tick(now - last));
        last = now;
    }
}

#[test]
fn a_followed_csv_is_recorded_line_by_line_and_its_clock_recovered() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("webcam.csv");
    let start = Instant::now();
    let mut live = RecordingSession::start(
        setup(dir.path(), ReactionPlan::Follow { path: csv.clone(), face: 0 }),
        start,
    )
    .unwrap();
    let writer = std::thread::spawn(move || {
        let mut file = std::fs::File::create(&csv).unwrap();
        let mut text = String::new();
        CsvWriter.write_header(&mut text);
        file.write_all(text.as_bytes()).unwrap();
        for n in 1..=45 {
            text.clear();
            CsvWriter
                .write_row(&mut text, &frame(n, start.elapsed().as_secs_f64() + CAPTURE_LEAD_S));
            if n == 20 {
                text.push_str("20, 0, garbage\n");
            }
            file.write_all(text.as_bytes()).unwrap();
            file.flush().unwrap();
            std::thread::sleep(Duration::from_millis(33));
        }
    });
    run(&mut live);
    writer.join().unwrap();
    // Lines written before the end are picked up by the last poll.
    std::thread::sleep(Duration::from_millis(100));
    live.update(Action::Tick(Duration::from_millis(100)));
    let snapshot = live.snapshot();
    assert_eq!(snapshot.recording, RecordingState::Done);
    assert!(!snapshot.source.simulated);
    assert!(snapshot.source.label.ends_with("webcam.csv"), "{}", snapshot.source.label);
    assert_eq!(snapshot.source.bad_lines, 1);
    let estimate = snapshot.source.clock.unwrap();
    assert!((estimate.offset_s + CAPTURE_LEAD_S).abs() < 0.25, "{estimate:?}");
    let finished = live.finish("completed").unwrap();
    assert_eq!(finished.status, Status::Complete);
    assert_eq!(finished.summary.steps, 20);

    let session = Session::open(&finished.dir).unwrap();
    assert!(session.recovered.is_empty(), "{:?}", session.recovered);
    assert_eq!(session.meta.status, Status::Complete);
    assert_eq!(session.meta.notes, "test");
    assert_eq!(session.step_count(), 20);
    assert_eq!(session.frame_count(), 45);
    assert_eq!(session.segments[0].bad_lines, 1);
    let Alignment::Estimated(stored) = session.segments[0].alignment else {
        panic!("a followed file's clock is estimated");
    };
    assert!((stored.offset_s + CAPTURE_LEAD_S).abs() < 0.25, "{stored:?}");
    assert_eq!(stored.samples, 45);
    // The pace: 20 steps at 20 steps/s take a second (ticks on a busy machine may
    // come late, but the schedule catches up).
    let times = session.step_times();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    assert!((times[20] - 1.0).abs() < 0.3, "{times:?}");
    let text = std::fs::read_to_string(session.segments[0].file.clone()).unwrap();
    assert!(text.lines().any(|l| l == "20, 0, garbage"), "bad lines are kept verbatim");
    assert!(session.reward_events().iter().all(|e| e.reaction_s.is_some()));
}

#[test]
fn pausing_holds_the_episode_while_reactions_keep_arriving() {
    let dir = tempfile::tempdir().unwrap();
    let plan = ReactionPlan::Simulated {
        population: Population::new(1, Difficulty::Easy),
        person: 0,
        session: 0,
    };
    let mut live = RecordingSession::start(setup(dir.path(), plan), Instant::now()).unwrap();
    live.update(Action::TogglePlay);
    let mut last = Instant::now();
    for _ in 0..30 {
        std::thread::sleep(Duration::from_millis(10));
        let now = Instant::now();
        live.update(Action::Tick(now - last));
        last = now;
    }
    assert_eq!(live.position().0, 0, "paused on the initial field");
    assert!(live.source_status().frames > 0, "the simulated observer keeps writing");
    assert!(live.source_status().simulated);
    live.update(Action::TogglePlay);
    run(&mut live);
    let finished = live.finish("completed").unwrap();
    let session = Session::open(&finished.dir).unwrap();
    assert!(session.meta.simulated);
    assert!(session.step_times()[1] > 0.25, "the first step came after the pause");
    let offset = session.offset_s().unwrap();
    assert!(offset.abs() < 0.2, "{offset}");
}

#[test]
fn quitting_early_saves_an_aborted_session() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("never-written.csv");
    let mut live = RecordingSession::start(
        setup(dir.path(), ReactionPlan::Follow { path: csv, face: 0 }),
        Instant::now(),
    )
    .unwrap();
    live.update(Action::Tick(Duration::from_millis(120)));
    assert_eq!(live.source_status().since_last_frame, None);
    let finished = live.finish("stopped by the user").unwrap();
    assert_eq!(finished.status, Status::Aborted);
    assert_eq!(finished.summary.steps, 2);
    let session = Session::open(&finished.dir).unwrap();
    assert_eq!(session.step_count(), 2);
    assert_eq!(session.frame_count(), 0);
    assert!(session.untrainable().unwrap().contains("no reaction frames"));
    let end = session.meta.end.unwrap();
    assert_eq!((end.reason.as_str(), end.steps), ("stopped by the user", 2));
}

#[test]
fn a_pace_that_cannot_step_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for pace in [0.0, -1.0, f64::NAN, 1e-300] {
        let mut bad = setup(dir.path(), ReactionPlan::Stdin { face: 0 });
        bad.steps_per_second = pace;
        let error = RecordingSession::start(bad, Instant::now()).unwrap_err().to_string();
        assert!(error.contains("pace must be a positive number"), "{pace}: {error}");
    }
    assert!(!dir.path().join("sessions").exists());
}

#[test]
fn an_openface_restart_starts_a_new_segment_with_its_own_clock() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("webcam.csv");
    let start = Instant::now();
    let mut plan = setup(dir.path(), ReactionPlan::Follow { path: csv.clone(), face: 0 });
    plan.steps_per_second = 10.0;
    let mut live = RecordingSession::start(plan, start).unwrap();
    let writer = std::thread::spawn(move || {
        // The first run stamps from 5 s before the session; the second starts at 0.
        for (run, lead, count) in [(1, CAPTURE_LEAD_S, 15), (2, 0.0, 15)] {
            let began = start.elapsed().as_secs_f64();
            let mut file = std::fs::File::create(&csv).unwrap();
            let mut text = String::new();
            CsvWriter.write_header(&mut text);
            file.write_all(text.as_bytes()).unwrap();
            for n in 1..=count {
                text.clear();
                let stamp = if run == 1 {
                    start.elapsed().as_secs_f64() + lead
                } else {
                    start.elapsed().as_secs_f64() - began
                };
                CsvWriter.write_row(&mut text, &frame(n, stamp));
                file.write_all(text.as_bytes()).unwrap();
                file.flush().unwrap();
                std::thread::sleep(Duration::from_millis(33));
            }
            // Long enough for the follower to have read everything before the rewrite.
            std::thread::sleep(Duration::from_millis(150));
        }
    });
    run(&mut live);
    writer.join().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    live.update(Action::Tick(Duration::from_millis(100)));
    assert_eq!(live.source_status().restarts, 1);
    let finished = live.finish("completed").unwrap();
    let session = Session::open(&finished.dir).unwrap();
    assert_eq!(session.segments.len(), 2, "{:?}", session.recovered);
    assert!(session.segments.iter().all(|s| s.rows.frames == 15));
    let first = session.segments[0].alignment.offset_s().unwrap();
    let second = session.segments[1].alignment.offset_s().unwrap();
    assert!((first + CAPTURE_LEAD_S).abs() < 0.25, "{first}");
    assert!(second > 0.3, "the second run started after the session did: {second}");
    let pooled = session.pooled_frames(empathic::reactions::features::Stride::LIVE).unwrap();
    assert_eq!(pooled.len(), 30);
    assert!(pooled.windows(2).all(|w| w[0].timestamp < w[1].timestamp), "one reaction clock");
    assert!(
        finished.dir.join("openface-2.csv").exists()
            && finished.dir.join("arrivals-2.csv").exists()
    );
}

#[test]
fn a_driven_session_waits_for_the_first_arrow_then_records_every_step() {
    use empathic::robotaxi::Heading;
    use empathic::robotaxi::verify::verify;
    use empathic::session::format::EpisodeOrigin;
    use empathic::session::plan::Feed;

    let dir = tempfile::tempdir().unwrap();
    let population = Population::new(4, Difficulty::Easy);
    let reactions = ReactionPlan::Simulated { population, person: 0, session: 0 };
    let config = EpisodeConfig { steps: 20, ..EpisodeConfig::STUDY };
    let setup = RecordingSetup { episode: Feed::drive(9, config), ..setup(dir.path(), reactions) };
    let mut live = RecordingSession::start(setup, Instant::now()).unwrap();
    live.update(Action::Tick(Duration::from_secs(1)));
    assert_eq!(live.position(), (0, 20), "nothing moves before the first arrow key");
    assert!(!live.is_running());
    live.update(Action::Steer(Heading::East));
    assert!(live.is_running());
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut last = Instant::now();
    let mut turns = Heading::ALL.iter().cycle();
    while !live.is_complete() {
        assert!(Instant::now() < deadline, "the session never completed");
        std::thread::sleep(Duration::from_millis(10));
        if let Some(&heading) = turns.next() {
            live.update(Action::Steer(heading));
        }
        let now = Instant::now();
        live.update(Action::Tick(now - last));
        last = now;
    }
    let finished = live.finish("completed").unwrap();
    assert_eq!((finished.status, finished.summary.steps), (Status::Complete, 20));
    let session = Session::open(&finished.dir).unwrap();
    assert_eq!(session.meta.episode_origin, EpisodeOrigin::Driven { seed: 9, steps: 20 });
    assert_eq!(session.step_count(), 20);
    assert!(session.frame_count() > 0, "the simulated observer watched the drive");
    assert!(session.annotations.is_some(), "the simulated observer's marks are saved");
    let recording = session.recording();
    assert_eq!(verify(&recording, config).violations, vec![]);
    assert_eq!(
        recording.steps.iter().map(|s| i64::from(s.reward)).sum::<i64>(),
        finished.summary.total
    );
}
