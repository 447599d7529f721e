//! Snapshots of the record view: the episode with the status of the reaction source and
//! the recording, simulated sources labelled, stalls flagged; and `empathic record`'s
//! application locked on it.

use crate::support;

use std::time::{Duration, Instant};

use empathic::app::capture::{ReactionPlan, SourceStatus};
use empathic::app::episode::{EpisodeSnapshot, Playback};
use empathic::app::record::RecordRun;
use empathic::app::recording::{
    RecordingRun as _, RecordingSession, RecordingSetup, RecordingSnapshot, RecordingState,
    ShownSnapshot,
};
use empathic::app::shell::{App, LockedView};
use empathic::reactions::live::RestartCause;
use empathic::reactions::observer::{Difficulty, Population};
use empathic::robotaxi::EpisodeConfig;
use empathic::robotaxi::{ObjectKind, Recording, RewardConfig};
use empathic::session::clock::ClockEstimate;
use empathic::session::plan::ShownEpisode;
use empathic::study::protocol::StudyAgent;
use empathic::ui::record::{MIN_SIZE, RecordView};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn recording() -> Recording {
    support::study_episode(2)
}

fn simulated_source() -> SourceStatus<'static> {
    SourceStatus {
        label: "simulated observer, person 3 (seed 1, easy)",
        simulated: true,
        frames: 402,
        fps: 30.0,
        since_last_frame: Some(Duration::from_millis(33)),
        tracking: Some(0.97),
        clock: Some(ClockEstimate { offset_s: 0.004, spread_s: 0.002, samples: 300 }),
        ..SourceStatus::default()
    }
}

fn stalled_source() -> SourceStatus<'static> {
    SourceStatus {
        label: "OpenFace webcam.csv",
        frames: 4020,
        since_last_frame: Some(Duration::from_millis(3200)),
        bad_lines: 2,
        clock: Some(ClockEstimate { offset_s: -12.503, spread_s: 0.018, samples: 300 }),
        restarts: 1,
        restart_cause: Some(RestartCause::Replaced),
        ..SourceStatus::default()
    }
}

fn snapshot<'a>(
    recording: &'a Recording,
    source: SourceStatus<'a>,
    state: RecordingState<'a>,
) -> RecordingSnapshot<'a> {
    let step = &recording.steps[13];
    let episode = EpisodeSnapshot {
        title: "p07 · episode_2",
        field: &step.field,
        step: 13,
        last: 200,
        reward: step.reward,
        total: 5,
        taken: Some(ObjectKind::Passenger),
        policy_target: Some(ObjectKind::Passenger),
        ranking: None,
        rewards: RewardConfig::STUDY,
        playback: Playback::Playing { steps_per_second: 1.2 },
    };
    let episode = ShownSnapshot::Robotaxi(episode);
    RecordingSnapshot { episode, session: "p07-episode_2", source, recording: state }
}

fn draw(view: RecordView<'_>, width: u16, height: u16) -> Terminal<TestBackend> {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|frame| frame.render_widget(view, frame.area())).unwrap();
    terminal
}

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

#[test]
fn a_simulated_source_recording_at_80x24() {
    let (recording, theme) = (recording(), theme());
    let s = snapshot(&recording, simulated_source(), RecordingState::Recording);
    let terminal = draw(RecordView { snapshot: s, theme: &theme }, 80, 24);
    let text = terminal.backend().to_string();
    assert!(text.contains("easy) SIMULATED"), "said beside the source: {text}");
    assert_snapshot!(terminal.backend());
}

#[test]
fn a_stalled_source_in_the_tail_at_120x40() {
    let (recording, theme) = (recording(), theme());
    let tail = RecordingState::Tail { remaining: Duration::from_millis(2500) };
    let s = snapshot(&recording, stalled_source(), tail);
    assert_snapshot!(draw(RecordView { snapshot: s, theme: &theme }, 120, 40).backend());
}

#[test]
fn waiting_failed_and_saved_states() {
    let (recording, theme) = (recording(), theme());
    let waiting = SourceStatus {
        since_last_frame: None,
        frames: 0,
        clock: None,
        problem: Some("the source failed: cannot read webcam.csv"),
        ..stalled_source()
    };
    let failed = RecordingState::Failed("cannot write sessions/p07/timeline.jsonl: No space left");
    let s = snapshot(&recording, waiting, failed);
    assert_snapshot!("failed", draw(RecordView { snapshot: s, theme: &theme }, 80, 24).backend());
    let s = snapshot(&recording, simulated_source(), RecordingState::Done);
    assert_snapshot!("saved", draw(RecordView { snapshot: s, theme: &theme }, 80, 24).backend());
}

#[test]
fn at_the_minimum_size_below_it_and_in_tiny_areas() {
    let (recording, theme) = (recording(), theme());
    let s = snapshot(&recording, simulated_source(), RecordingState::Recording);
    let (width, height) = MIN_SIZE;
    assert_snapshot!(
        "minimum",
        draw(RecordView { snapshot: s.clone(), theme: &theme }, width, height).backend()
    );
    assert_snapshot!(
        "too_small",
        draw(RecordView { snapshot: s.clone(), theme: &theme }, width, height - 1).backend()
    );
    for (w, h) in [(1, 1), (0, 0), (3, 40), (200, 2)] {
        draw(RecordView { snapshot: s.clone(), theme: &theme }, w, h);
    }
}

#[test]
fn styles_mark_simulated_sources_and_stalls() {
    let (recording, theme) = (recording(), theme());
    let s = snapshot(&recording, simulated_source(), RecordingState::Recording);
    let terminal = draw(RecordView { snapshot: s, theme: &theme }, 80, 24);
    let runs = support::style_runs(terminal.backend().buffer(), &theme);
    let status: Vec<&str> = runs.lines().skip(22).collect();
    assert_snapshot!("simulated_styles", status.join("\n"));
    assert!(status[0].contains("simulated"), "{status:?}");
    let s = snapshot(&recording, stalled_source(), RecordingState::Recording);
    let terminal = draw(RecordView { snapshot: s, theme: &theme }, 80, 24);
    let runs = support::style_runs(terminal.backend().buffer(), &theme);
    let status: Vec<&str> = runs.lines().skip(22).collect();
    assert!(status[1].contains("warning"), "a stall is a warning: {status:?}");
    assert!(!status[0].contains("simulated"), "{status:?}");
}

#[test]
fn a_robot_trajectory_recording_at_80x24() {
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting");
    let (trajectory, table) = empathic::sorting::load_checked(
        &bundled.join("wrong-then-can.csv"),
        &bundled.join("table.json"),
    )
    .unwrap();
    let shown = empathic::app::trajectory_snapshot::TrajectoryOnTable {
        title: "p07 · wrong-then-can",
        trajectory: &trajectory,
        table: &table,
    };
    let s = RecordingSnapshot {
        episode: ShownSnapshot::Sorting(shown.at(160, true, 1.0)),
        session: "p07-wrong-then-can",
        source: simulated_source(),
        recording: RecordingState::Recording,
    };
    let theme = theme();
    let terminal = draw(RecordView { snapshot: s, theme: &theme }, 80, 24);
    let text = format!("{:?}", terminal.backend());
    assert!(text.contains("simulated observer"), "{text}");
    assert_snapshot!(terminal.backend());
}

#[test]
fn a_missing_followed_file_and_other_faces_are_said() {
    let (recording, theme) = (recording(), theme());
    let missing = SourceStatus {
        since_last_frame: None,
        frames: 0,
        clock: None,
        missing_file: Some("webcam.csv"),
        ..stalled_source()
    };
    let s = snapshot(&recording, missing, RecordingState::Recording);
    let text = format!("{}", draw(RecordView { snapshot: s, theme: &theme }, 160, 40).backend());
    assert!(text.contains("FILE MISSING: webcam.csv (waiting for OpenFace)"), "{text}");
    let two_faces = SourceStatus { face: 1, other_faces: 310, ..stalled_source() };
    let s = snapshot(&recording, two_faces, RecordingState::Recording);
    let text = format!("{}", draw(RecordView { snapshot: s, theme: &theme }, 160, 40).backend());
    assert!(text.contains("face 1 (310 rows of other faces left out)"), "{text}");
}

/// The application locked on a recording into `dir` of the study agent's episode of
/// seed 0, as `empathic record` opens it, 5 s into the episode.
fn recording_in_the_application(dir: &std::path::Path) -> App<LockedView> {
    let setup = RecordingSetup {
        sessions_dir: dir.to_owned(),
        name: None,
        participant: "p07".into(),
        condition: "observe".into(),
        notes: String::new(),
        episode: ShownEpisode::play(StudyAgent::Mixed, 0, EpisodeConfig::STUDY).into(),
        steps_per_second: 1.2,
        reactions: ReactionPlan::Simulated {
            population: Population::new(1, Difficulty::Easy),
            person: 3,
            session: 0,
        },
        tail: Duration::from_secs(4),
        outlets: None,
    };
    let start = Instant::now();
    let mut live = RecordingSession::start(setup, start).unwrap();
    for _ in 0..10 {
        live.update(empathic::app::action::Action::Tick(Duration::from_millis(500)));
    }
    App::locked_on(LockedView::Record(RecordRun::Episode(live)))
}

#[test]
fn the_recording_in_the_application_names_only_itself_at_80x24_and_160x48() {
    let dir = tempfile::tempdir().unwrap();
    let (app, theme) = (recording_in_the_application(dir.path()), theme());
    for (name, width, height) in [("record_80x24", 80, 24), ("record_160x48", 160, 48)] {
        let terminal = support::draw_app(&app, &theme, width, height);
        assert_snapshot!(name, support::without_live_status(&terminal));
        let text = terminal.backend().to_string();
        assert!(text.contains("● REC p07-mixed-seed0 · simulated observer"), "{text}");
    }
}

#[test]
fn the_help_of_a_recording_lists_its_keys_and_no_views() {
    let dir = tempfile::tempdir().unwrap();
    let (mut app, theme) = (recording_in_the_application(dir.path()), theme());
    app.update(empathic::app::action::Action::ToggleHelp);
    let help = support::without_live_status(&support::draw_app(&app, &theme, 80, 24));
    assert_snapshot!("record_help", help);
    for shown in ["Record keys", "pause/go on", "stop and save", "help"] {
        assert!(help.contains(shown), "{shown}: {help}");
    }
    for view in empathic::app::view_id::ViewId::ALL {
        assert!(!help.contains(view.title()), "{view:?} is offered: {help}");
    }
}
