//! The Live view (the belief-driven agent learning online) drawn from fixed states: a
//! session running with the simulated observer, one saved, and `render --view live`.

use std::path::Path;
use std::time::Duration;

use empathic::app::action::Action;
use empathic::app::capture::SourceStatus;
use empathic::app::episode::{EpisodeSnapshot, Playback};
use empathic::app::focus::Focus;
use empathic::app::learning::{LearningFinished, LearningSnapshot};
use empathic::app::recording::{RecordingSnapshot, RecordingState, ShownSnapshot};
use empathic::app::view_id::ViewId;
use empathic::inference::UpdateRule;
use empathic::inference::map_preferring;
use empathic::online::{BeliefUpdate, OnlineStep};
use empathic::robotaxi::{ObjectKind, Recording, RewardConfig};
use empathic::session::clock::ClockEstimate;
use empathic::session::format::Status;
use empathic::ui::live::{LiveShown, LiveView};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::support::{self, empathic, stdout};

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

fn recording() -> Recording {
    support::study_episode(2)
}

const SOURCE: SourceStatus<'static> = SourceStatus {
    label: "simulated observer, person 0 (seed 0, paper-like)",
    simulated: true,
    frames: 1204,
    fps: 30.0,
    since_last_frame: Some(Duration::from_millis(20)),
    tracking: Some(0.98),
    bad_lines: 0,
    clock: Some(ClockEstimate { offset_s: 0.003, spread_s: 0.001, samples: 40 }),
    restarts: 0,
    restart_cause: None,
    rewrite: None,
    face: 0,
    other_faces: 0,
    missing_file: None,
    lsl: None,
    problem: None,
    openface: None,
    video_fps: None,
};

/// A channel of the last 8 s sampled at 10 Hz: `height` above 0 in waves of phase `phase`.
fn wave(phase: f64, height: f64) -> Vec<(f64, f64)> {
    (0..=80)
        .map(|i| {
            let t = 3.7 + f64::from(i) / 10.0;
            (t, height * (1.0 + (t + phase).sin()) / 2.0)
        })
        .collect()
}

/// Step 13 of episode 2 shown 11.7 s in, three pickups read, the belief leaning to
/// the passenger-first rankings.
fn running(recording: &Recording) -> LearningSnapshot<'_> {
    let step = &recording.steps[13];
    let episode = EpisodeSnapshot {
        title: "p7 · online-seed0 · learning online",
        field: &step.field,
        step: 13,
        last: 200,
        reward: step.reward,
        total: 5,
        taken: None,
        policy_target: Some(ObjectKind::Passenger),
        ranking: Some(0),
        rewards: RewardConfig::STUDY,
        playback: Playback::Playing { steps_per_second: 1.2 },
    };
    let live = RecordingSnapshot {
        episode: ShownSnapshot::Robotaxi(episode),
        session: "p7-online-seed0",
        source: SOURCE,
        recording: RecordingState::Recording,
    };
    let entropy = [1.792, 1.792, 1.61, 1.61, 1.35, 1.2, 1.2, 0.98, 0.98, 0.9, 0.9, 0.85, 0.85, 0.8];
    LearningSnapshot {
        live,
        belief: [0.46, 0.31, 0.08, 0.05, 0.06, 0.04],
        map: 0,
        entropy: entropy.iter().enumerate().map(|(i, &e)| (i as f64 / 1.2, e)).collect(),
        latest: Some(BeliefUpdate {
            step: 9,
            kind: ObjectKind::Passenger,
            probabilities: [0.07, 0.18, 0.75],
            anchor_frame: 310,
        }),
        updates: 3,
        rule: UpdateRule::BAYES,
        span: 3.7..11.7,
        aus: vec![("AU12", wave(0.0, 2.0)), ("AU04", wave(1.0, 0.6)), ("AU15", wave(2.0, 0.3))],
        energy: [wave(0.5, 0.4), wave(1.5, 0.1)],
        elapsed_s: 11.7,
        dir: Path::new("sessions-recorded/p7-online-seed0"),
    }
}

fn saved() -> LearningFinished {
    let belief = [0.81, 0.12, 0.02, 0.01, 0.03, 0.01];
    LearningFinished {
        dir: "sessions-recorded/p7-online-seed0".into(),
        status: Status::Complete,
        steps: 200,
        total: 23,
        frames: 7310,
        faces_note: None,
        last: OnlineStep {
            step: 200,
            t_s: 166.7,
            reward: 0,
            total: 23,
            belief,
            entropy: 0.69,
            map: 0,
            map_tau: 1.0,
            events: 14,
            following: Some(0),
        },
        updates: 15,
        final_belief: belief,
        final_entropy: 0.66,
        rule: UpdateRule::BAYES,
    }
}

fn draw(shown: LiveShown<'_>, theme: &Theme, width: u16, height: u16) -> Terminal<TestBackend> {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    let view = LiveView { shown, focus: Focus::default(), theme };
    terminal.draw(|frame| frame.render_widget(view, frame.area())).unwrap();
    terminal
}

#[test]
fn a_running_session_at_80x24_and_160x48() {
    let theme = theme();
    let recording = recording();
    for (width, height) in [(80, 22), (160, 46)] {
        let shown = LiveShown::Running(running(&recording));
        let name = format!("running_{width}x{}", height + 2);
        let terminal = draw(shown, &theme, width, height);
        let status = terminal.backend().to_string().lines().nth_back(1).unwrap().to_owned();
        assert!(status.contains("● REC") && status.contains("SIMULATED"), "{status}");
        assert_snapshot!(name, terminal.backend());
    }
}

#[test]
fn the_episode_says_its_return_whole_the_ranking_followed_and_a_pause() {
    let theme = theme();
    let recording = recording();
    let mut running = running(&recording);
    let ShownSnapshot::Robotaxi(episode) = &mut running.live.episode else { unreachable!() };
    (episode.step, episode.total, episode.ranking) = (130, 130, Some(3));
    episode.playback = Playback::Paused { steps_per_second: 10.0 };
    let text = draw(LiveShown::Running(running), &theme, 80, 22).backend().to_string();
    assert!(text.contains("step    130 / 200") && text.contains("return  +130"), "{text}");
    assert!(text.contains("follows ≡■☺") && text.contains("❚❚ paused  10 steps/s"), "{text}");
}

#[test]
fn the_face_is_plotted_beside_the_entropy() {
    let theme = theme();
    let recording = recording();
    for (width, height) in [(80, 22), (160, 46)] {
        let text = draw(LiveShown::Running(running(&recording)), &theme, width, height)
            .backend()
            .to_string();
        let plots = text.lines().find(|line| line.contains("AU intensity")).unwrap_or_default();
        assert!(plots.contains("Nod / shake energy") && plots.contains("Belief entropy"), "{text}");
    }
}

#[test]
fn a_tie_marks_the_ranking_the_agent_follows() {
    let theme = theme();
    let recording = recording();
    let tied = [0.3, 0.3, 0.1, 0.1, 0.1, 0.1];
    let running =
        LearningSnapshot { belief: tied, map: map_preferring(&tied, 1), ..running(&recording) };
    let text = draw(LiveShown::Running(running), &theme, 80, 22).backend().to_string();
    let marked: Vec<&str> = text.lines().filter(|line| line.contains("0.30 ◀")).collect();
    assert_eq!(marked.len(), 1, "{text}");
    assert!(marked[0].contains("☺■≡"), "{text}");
}

#[test]
fn a_saved_session_at_80x24() {
    let theme = theme();
    let finished = saved();
    let entropy = [(0.0, 1.792), (50.0, 1.1), (166.7, 0.69)];
    let shown = LiveShown::Saved(&finished, &entropy);
    assert_snapshot!(draw(shown, &theme, 80, 22).backend());
}

#[test]
fn one_pickup_is_said_in_the_singular() {
    let theme = theme();
    let recording = recording();
    let running = LearningSnapshot { updates: 1, ..running(&recording) };
    let text = draw(LiveShown::Running(running), &theme, 160, 46).backend().to_string();
    assert!(
        text.contains("Posterior · H 0.80 · 1 pickup · ") && text.contains("1 pickup learned"),
        "{text}"
    );
    let finished = LearningFinished { updates: 1, ..saved() };
    let shown = LiveShown::Saved(&finished, &[(0.0, 1.792)]);
    let text = draw(shown, &theme, 160, 46).backend().to_string();
    assert!(
        text.contains("tail · H 0.66 · 1 pickup ") && text.contains("1 pickup learned"),
        "{text}"
    );
}

#[test]
fn the_map_ranking_and_the_simulated_source_are_marked_in_their_roles() {
    let theme = theme();
    let recording = recording();
    let terminal = draw(LiveShown::Running(running(&recording)), &theme, 160, 46);
    let buffer = terminal.backend().buffer();
    let cells: Vec<_> =
        (0..buffer.area.height).flat_map(|y| (0..buffer.area.width).map(move |x| (x, y))).collect();
    let markers: Vec<_> = cells.iter().filter(|&&(x, y)| buffer[(x, y)].symbol() == "◀").collect();
    assert_eq!(markers.len(), 2, "the MAP ranking and the likeliest class");
    for &&(x, y) in &markers {
        assert_eq!(buffer[(x, y)].style().fg, theme.posterior_map.fg);
    }
    let text = terminal.backend().to_string();
    assert!(text.contains("simulated observer") && text.contains("● REC"), "{text}");
    let simulated = cells.iter().any(|&(x, y)| buffer[(x, y)].style().fg == theme.simulated.fg);
    assert!(simulated, "{text}");
}

#[test]
fn render_draws_the_live_view_ready_to_start() {
    let output = empathic(&["render", "--view", "live", "--size", "80x24"]);
    let frame = stdout(&output);
    assert!(output.status.success(), "{frame}");
    assert!(frame.contains("Enter starts a live session"), "{frame}");
    assert!(frame.contains("SIMULATED") && frame.contains("sessions-recorded"), "{frame}");
    assert!(frame.contains("SIMULATED · not recording yet"), "kept whole at 80x24: {frame}");
    let session = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
    let args = ["render", "--view", "live", "--session", session.to_str().unwrap()];
    let refused = empathic(&args);
    assert_eq!(refused.status.code(), Some(2), "{}", support::stderr(&refused));
    assert!(support::stderr(&refused).contains("records a new session"));
}

#[test]
fn once_started_the_hint_no_longer_offers_to_start() {
    let theme = theme();
    let mut app = support::app_on(ViewId::Live);
    let hint = |app: &_| {
        let text = support::draw_app(app, &theme, 80, 24).backend().to_string();
        text.lines().last().unwrap_or_default().to_owned()
    };
    assert!(hint(&app).contains("Enter start the live session"), "{}", hint(&app));
    app.update(Action::Start);
    assert!(
        !hint(&app).contains("Enter") && hint(&app).contains("stop and save"),
        "{}",
        hint(&app)
    );
}

#[test]
fn a_live_session_behind_another_view_is_said_on_the_tab_bar() {
    use empathic::app::learning::{LearningSession, LearningSetup};
    use empathic::app::session_slot::SessionMessage;
    use empathic::app::work::{Effect, Message};

    let dir = tempfile::tempdir().unwrap();
    let theme = theme();
    let mut app = support::app_on(ViewId::Live);
    app.update(Action::Start);
    for effect in app.take_effects() {
        let Effect::StartLive(setup) = effect else { panic!("the Live view asked for {effect:?}") };
        let setup = LearningSetup { sessions_dir: dir.path().to_owned(), ..*setup };
        let started = LearningSession::start(setup, std::time::Instant::now());
        let started = started.map(Box::new).map_err(|e| e.to_string());
        app.receive(Message::Live(SessionMessage::Started(started)));
    }
    app.update(Action::Tick(Duration::from_secs(1)));
    let tab_bar = |app: &_, width| support::tab_bar(app, &theme, width);
    assert!(!tab_bar(&app, 160).contains("REC"), "the view on screen says it itself");
    app.update(Action::ShowView(ViewId::Observe));
    for width in [80, 160] {
        let bar = tab_bar(&app, width);
        assert!(bar.trim_end().ends_with("● REC Live"), "{bar}");
    }
}
