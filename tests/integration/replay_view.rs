//! The Replay view: snapshots of a bundled Robotaxi session with its panels and timeline,
//! a robot sorting session replayed, and `render --view replay`.

use crate::support::{self, app_on, draw_app};

use empathic::app::action::Action;
use empathic::app::view_id::ViewId;
use empathic::ui::shell::min_size;
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

#[test]
fn step_13_at_80x24() {
    let terminal = draw_app(&app_on(ViewId::Replay), &theme(), 80, 24);
    assert_snapshot!(terminal.backend());
}

#[test]
fn step_13_at_120x40() {
    let terminal = draw_app(&app_on(ViewId::Replay), &theme(), 120, 40);
    assert_snapshot!(terminal.backend());
}

#[test]
fn at_the_minimum_size_and_below() {
    let (width, height) = min_size(ViewId::Replay);
    let app = app_on(ViewId::Replay);
    assert_snapshot!("minimum", draw_app(&app, &theme(), width, height).backend());
    assert_snapshot!("too_small", draw_app(&app, &theme(), width - 1, height).backend());
}

#[test]
fn help_overlay_lists_every_key() {
    let mut app = app_on(ViewId::Replay);
    app.views.replay.seek(0);
    app.update(Action::ToggleHelp);
    assert_snapshot!(draw_app(&app, &theme(), 80, 24).backend());
}

#[test]
fn styles_follow_theme_roles() {
    let theme = theme();
    let terminal = draw_app(&app_on(ViewId::Replay), &theme, 80, 24);
    assert_snapshot!(support::style_runs(terminal.backend().buffer(), &theme));
}

#[test]
fn playing_changes_the_frame() {
    let mut app = app_on(ViewId::Replay);
    app.views.replay.seek(0);
    let before = draw_app(&app, &theme(), 80, 24).backend().to_string();
    app.update(Action::TogglePlay);
    app.update(Action::Tick(std::time::Duration::from_secs(2)));
    let after = draw_app(&app, &theme(), 80, 24).backend().to_string();
    assert_ne!(before, after);
    assert!(after.contains("2 / 40"), "{after}");
    assert!(after.contains("playing"), "{after}");
}

#[test]
fn the_timeline_marks_every_pickup_and_n_seeks_to_the_next() {
    let mut app = app_on(ViewId::Replay);
    app.views.replay.seek(0);
    let marks: Vec<usize> = app.views.replay.marks().iter().map(|m| m.index).collect();
    assert!(marks.len() >= 3, "{marks:?}");
    app.press(crossterm::event::KeyEvent::from(crossterm::event::KeyCode::Char('n')));
    assert_eq!(app.views.replay.position().0, marks[0]);
    let text = draw_app(&app, &theme(), 160, 48).backend().to_string();
    assert!(text.contains("1/") && text.contains("by now"), "{text}");
    assert!(text.contains("Posterior") && text.contains("AU intensity"), "{text}");
}

/// `render --view replay` of `session` at `at`.
fn render(session: &std::path::Path, at: &str) -> std::process::Output {
    let session = session.to_str().unwrap();
    let args = ["render", "--view", "replay", "--session", session, "--at", at, "--size", "160x48"];
    support::empathic(&args)
}

#[test]
fn a_robot_sorting_session_replays_with_its_reactions_and_events() {
    let dir = tempfile::tempdir().unwrap();
    let session = support::robot_session(dir.path());
    let output = render(&session, "6s");
    assert!(output.status.success(), "{}", support::stderr(&output));
    let text = support::stdout(&output);
    assert!(text.contains("Robot sorting") && text.contains("6.0 / "), "{text}");
    assert!(text.contains("▲ grasp") && text.contains('▼'), "{text}");
    assert!(
        text.contains("a robot session: the belief") && text.contains("Robotaxi objects"),
        "{text}"
    );
    assert!(text.contains("SIMULATED"), "{text}");
    let past = render(&session, "100000");
    assert_eq!(past.status.code(), Some(2), "{}", support::stderr(&past));
}

#[test]
fn a_live_session_replays_with_the_belief_it_recorded_at_its_own_pace() {
    use empathic::app::replay::{ReplayState, Replayed};
    use empathic::reactions::features::Stride;
    use empathic::session::Session;

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let args = ["live", "--headless", "--participant", "p1", "--steps", "30", "--pace", "10"];
    let output =
        support::empathic(&[&args[..], &["--tail", "1", "--out", out.to_str().unwrap()]].concat());
    assert!(output.status.success(), "{}", support::stderr(&output));
    let folder = std::fs::read_dir(&out).unwrap().next().unwrap().unwrap().path();
    let session = Session::open(&folder).unwrap();
    let mut replay = ReplayState::of(&session, None, Stride::new(1).unwrap()).unwrap();
    let Replayed::Episode(playback) = replay.shown() else { panic!("a Robotaxi session") };
    assert!((playback.steps_per_second() - 10.0).abs() < 1e-12, "the session's pace");
    replay.seek(30);
    let panels = replay.snapshot().panels;
    let mapping = panels.mapping.expect("the recorded belief, with no checkpoint given");
    assert!(mapping.name.ends_with("as recorded"), "{}", mapping.name);
    let recorded = session.steps[30].belief.unwrap();
    let latest = panels.taken.last().expect("the belief moved in 30 steps");
    let apart = latest.posterior.iter().zip(recorded).map(|(a, b)| (a - b).abs());
    assert!(apart.fold(0.0, f64::max) < 1e-9, "the belief the last step was shown under");
    assert_eq!(latest.probabilities, None, "the mapping's reading was not recorded");
    let Replayed::Episode(playback) = replay.shown() else { unreachable!("a Robotaxi session") };
    let followed = session.steps[30].ranking.expect("a live step records the ranking followed");
    assert_eq!(playback.snapshot().ranking, Some(followed));
    let frame = render(&folder, "30");
    assert!(frame.status.success(), "{}", support::stderr(&frame));
    assert!(support::stdout(&frame).contains("follows"), "{}", support::stdout(&frame));
}

#[test]
fn the_focused_playback_is_heavy_around_field_episode_and_legend_alike() {
    let app = app_on(ViewId::Replay);
    assert_eq!(app.focus(ViewId::Replay).panel, 0, "the playback has the focus");
    for (width, height, rows) in [(80, 24, 10), (160, 48, 18)] {
        let text = draw_app(&app, &theme(), width, height).backend().to_string();
        let playback: Vec<&str> = text.lines().skip(1).take(rows).collect();
        let light = playback.iter().any(|row| row.contains(['│', '─', '┌', '┐', '└', '┘']));
        assert!(!light, "{}", playback.join("\n"));
    }
}
