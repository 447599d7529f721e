//! The Practice view: a drive recorded as a session from its first key (driven to its
//! end headless and read back), and the view drawn from fixed states.

use std::path::Path;
use std::time::{Duration, Instant};

use empathic::app::action::Action;
use empathic::app::capture::SourceStatus;
use empathic::app::episode::{EpisodeSnapshot, Playback};
use empathic::app::focus::Focus;
use empathic::app::practice::PracticeState;
use empathic::app::recording::{
    Finished, RecordingRun as _, RecordingSession, RecordingSetup, RecordingSnapshot,
    RecordingState, ShownSnapshot,
};
use empathic::app::session_slot::SessionMessage;
use empathic::app::view::View as _;
use empathic::app::view_id::ViewId;
use empathic::app::work::Effect;
use empathic::robotaxi::episode::Summary;
use empathic::robotaxi::verify::verify;
use empathic::robotaxi::{EpisodeConfig, Heading, Recording, RewardConfig};
use empathic::session::Session;
use empathic::session::format::{EpisodeOrigin, Status};
use empathic::ui::practice::{PracticeShown, PracticeView};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::support;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

/// Performs what the view asked for as the application's runtime does, recording into
/// `sessions` instead of `sessions-recorded/`.
fn perform(practice: &mut PracticeState, sessions: &Path) {
    for effect in practice.take_effects() {
        match effect {
            Effect::StartPractice(setup) => {
                let setup = RecordingSetup { sessions_dir: sessions.to_owned(), ..*setup };
                let started = RecordingSession::start(setup, Instant::now());
                practice.receive(SessionMessage::Started(
                    started.map(Box::new).map_err(|e| e.to_string()),
                ));
            }
            Effect::FinishPractice { session, reason } => {
                let finished = session.finish(&reason).map(Box::new).map_err(|e| e.to_string());
                practice.receive(SessionMessage::Finished(finished));
            }
            other => panic!("the Practice view asked for {other:?}"),
        }
    }
}

#[test]
fn a_practice_driven_to_its_end_is_saved_as_a_complete_practice_session() {
    let dir = tempfile::tempdir().unwrap();
    let mut practice = empathic::cli::app::bundled_practice().unwrap();
    practice.update(Action::Tick(Duration::from_secs(3)));
    perform(&mut practice, dir.path());
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "nothing before a key");
    let mut turns = Heading::ALL.iter().cycle();
    for _ in 0..400 {
        practice.update(Action::Steer(*turns.next().unwrap()));
        perform(&mut practice, dir.path());
        practice.update(Action::Tick(Duration::from_millis(700)));
        perform(&mut practice, dir.path());
    }
    let finished = practice.saved().expect("finalised once the tail was recorded");
    assert_eq!((finished.status, finished.summary.steps), (Status::Complete, 200));
    let session = Session::open(&finished.dir).unwrap();
    assert!(session.recovered.is_empty(), "{:?}", session.recovered);
    assert_eq!(session.meta.status, Status::Complete);
    assert_eq!(session.meta.condition, "practice");
    assert_eq!(session.meta.participant, "app");
    assert_eq!(session.meta.episode_origin, EpisodeOrigin::Driven { seed: 0, steps: 200 });
    assert_eq!(session.meta.end.as_ref().unwrap().reason, "completed");
    assert_eq!(session.step_count(), 200);
    let recording = session.recording();
    assert_eq!(verify(&recording, EpisodeConfig::STUDY).violations, vec![]);
    let total: i64 = recording.steps.iter().map(|s| i64::from(s.reward)).sum();
    assert_eq!(total, finished.summary.total);
    let untrainable = session.untrainable().unwrap();
    assert!(untrainable.contains("practice drive"), "{untrainable}");
    assert!(!practice.is_recording() && !practice.animating());
}

#[test]
fn stopping_a_practice_saves_it_aborted_and_its_keys_go_dim() {
    let dir = tempfile::tempdir().unwrap();
    let mut practice = empathic::cli::app::bundled_practice().unwrap();
    let enabled =
        |p: &PracticeState, action| p.keys().iter().any(|b| b.action == action && b.enabled);
    assert!(!enabled(&practice, Action::Cancel), "nothing to stop before the drive");
    practice.update(Action::TogglePlay);
    perform(&mut practice, dir.path());
    practice.update(Action::Tick(Duration::from_secs(5)));
    assert_eq!(practice.session().unwrap().position().0, 6, "space started the drive");
    assert!(enabled(&practice, Action::Cancel));
    practice.update(Action::Cancel);
    perform(&mut practice, dir.path());
    let finished = practice.saved().unwrap();
    assert_eq!((finished.status, finished.summary.steps), (Status::Aborted, 6));
    let session = Session::open(&finished.dir).unwrap();
    assert_eq!(session.meta.end.unwrap().reason, "stopped by the user");
    let enabled_now: Vec<Action> =
        practice.keys().iter().filter(|b| b.enabled).map(|b| b.action).collect();
    assert_eq!(enabled_now, vec![Action::Confirm], "only driving again is left");
}

#[test]
fn after_a_saved_drive_enter_records_another_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut practice = empathic::cli::app::bundled_practice().unwrap();
    practice.update(Action::Confirm);
    assert!(practice.take_effects().is_empty(), "nothing to drive again before a drive");
    for seconds in [2, 4] {
        practice.update(Action::TogglePlay);
        perform(&mut practice, dir.path());
        practice.update(Action::Tick(Duration::from_secs(seconds)));
        practice.update(Action::Cancel);
        perform(&mut practice, dir.path());
        practice.update(Action::Confirm);
    }
    let drives: Vec<&Finished> = practice.drives().collect();
    let steps: Vec<usize> = drives.iter().map(|d| d.summary.steps).collect();
    assert_eq!(steps, vec![2, 4], "both drives kept, oldest first");
    assert_ne!(drives[0].dir, drives[1].dir);
    for drive in drives {
        let session = Session::open(&drive.dir).unwrap();
        assert_eq!(
            (session.meta.status, session.step_count()),
            (Status::Aborted, drive.summary.steps)
        );
    }
    assert!(practice.saved().is_none() && !practice.is_recording(), "a third is ready");
    let field = practice.preview().field.clone();
    assert_eq!(field, empathic::cli::app::bundled_practice().unwrap().preview().field.clone());
}

fn recording() -> Recording {
    support::study_episode(2)
}

/// Step 13 of episode 2 driven 11.7 s in, the simulated observer streaming.
fn running(recording: &Recording) -> RecordingSnapshot<'_> {
    let step = &recording.steps[13];
    RecordingSnapshot {
        episode: ShownSnapshot::Robotaxi(EpisodeSnapshot {
            title: "app · practice-seed0",
            field: &step.field,
            step: 13,
            last: 200,
            reward: step.reward,
            total: 5,
            taken: None,
            policy_target: None,
            ranking: None,
            rewards: RewardConfig::STUDY,
            playback: Playback::Driving { steps_per_second: 1.2 },
        }),
        session: "app-practice-seed0",
        source: SourceStatus {
            label: "simulated observer, person 0 (seed 0, paper-like)",
            simulated: true,
            frames: 351,
            fps: 30.0,
            since_last_frame: Some(Duration::from_millis(20)),
            tracking: Some(0.98),
            ..SourceStatus::default()
        },
        recording: RecordingState::Recording,
    }
}

/// The view drawn into a test terminal (two rows less than the application's, its tab
/// bar and hint line).
fn draw(shown: PracticeShown<'_>, width: u16, height: u16) -> Terminal<TestBackend> {
    let theme = theme();
    let mut terminal = Terminal::new(TestBackend::new(width, height - 2)).unwrap();
    let view = PracticeView { shown, focus: Focus::default(), theme: &theme };
    terminal.draw(|frame| frame.render_widget(view, frame.area())).unwrap();
    terminal
}

#[test]
fn a_drive_being_recorded_says_where_at_80x24_and_160x48() {
    let recording = recording();
    for (width, height) in [(80, 24), (160, 48)] {
        let folder = "sessions-recorded/app-practice-seed0".to_owned();
        let shown = PracticeShown::Running(running(&recording), folder);
        let terminal = draw(shown, width, height);
        let frame = terminal.backend().to_string();
        assert!(frame.contains("● REC sessions-recorded/app-practice-seed0"), "{frame}");
        assert_snapshot!(format!("running_{width}x{height}"), terminal.backend());
    }
}

#[test]
fn a_saved_drive_says_what_was_saved() {
    let finished = Finished {
        dir: "sessions-recorded/app-practice-seed0".into(),
        status: Status::Complete,
        summary: Summary { steps: 200, total: 14, pickups: [3, 2, 1] },
        frames: 6120,
        clock: None,
        faces_note: None,
    };
    let terminal = draw(PracticeShown::Saved(&finished, true), 80, 24);
    let frame = terminal.backend().to_string();
    assert!(frame.contains("■ saved sessions-recorded/app-practice-seed0 · complete"), "{frame}");
    assert_snapshot!("saved_80x24", terminal.backend());
    let theme = theme();
    let styles = support::style_runs(terminal.backend().buffer(), &theme);
    assert_snapshot!("saved_styles_80x24", styles);
    let once = draw(PracticeShown::Saved(&finished, false), 80, 24).backend().to_string();
    assert!(once.contains("complete, 200 steps, return +14, 6120") && !once.contains("Enter"));
}

#[test]
fn a_drive_that_could_not_start_is_a_warning() {
    let practice = empathic::cli::app::bundled_practice().unwrap();
    let problem = "the session did not start: creating sessions-recorded: permission denied";
    let terminal = draw(PracticeShown::Failed(practice.plan(), problem), 80, 24);
    let frame = terminal.backend().to_string();
    assert!(frame.contains("permission denied") && frame.contains("not recorded"), "{frame}");
    let styles = support::style_runs(terminal.backend().buffer(), &theme());
    assert_snapshot!("failed_styles_80x24", styles);
}

#[test]
fn a_drive_asked_for_and_left_before_it_starts_waits_for_the_person() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = support::app_on(ViewId::Practice);
    app.update(Action::TogglePlay);
    // The person looks at Train before the runtime has started the session.
    app.update(Action::ShowView(ViewId::Train));
    perform(&mut app.views.practice, dir.path());
    app.update(Action::Tick(Duration::from_secs(5)));
    let session = app.views.practice.session().expect("recording");
    assert_eq!(session.position().0, 0, "the bus waits while Train is shown");
    app.update(Action::ShowView(ViewId::Practice));
    app.update(Action::TogglePlay);
    app.update(Action::Tick(Duration::from_secs(5)));
    assert_eq!(app.views.practice.session().unwrap().position().0, 6, "and drives once back");
}

#[test]
fn a_drive_recording_behind_another_view_is_said_on_the_tab_bar() {
    let dir = tempfile::tempdir().unwrap();
    let theme = theme();
    let mut app = support::app_on(ViewId::Practice);
    app.update(Action::TogglePlay);
    perform(&mut app.views.practice, dir.path());
    app.update(Action::Tick(Duration::from_secs(2)));
    let tab_bar = |app: &_, width| support::tab_bar(app, &theme, width);
    assert!(!tab_bar(&app, 160).contains("REC"), "the view on screen says it itself");
    app.update(Action::ShowView(ViewId::Observe));
    for width in [80, 160] {
        let bar = tab_bar(&app, width);
        assert!(bar.trim_end().ends_with("● REC Practice ❚❚"), "{bar}");
    }
    let observe = support::draw_app(&app, &theme, 80, 24).backend().to_string();
    assert!(!observe.contains("recording"), "Observe records nothing: {observe}");
}
