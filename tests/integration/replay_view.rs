//! Snapshots of the Robotaxi replay view drawn from a reference episode.

use crate::support;

use empathic::app::action::Action;
use empathic::app::replay::ReplayState;
use empathic::robotaxi::Recording;
use empathic::ui::episode::{EpisodeView, MIN_SIZE};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn episode_2_at(step: usize) -> ReplayState {
    let recording = Recording::read(&support::reference("recordings/episode_2.record")).unwrap();
    let mut state = ReplayState::new("episode_2.record", recording);
    state.seek(step);
    state
}

fn draw(state: &ReplayState, theme: &Theme, width: u16, height: u16) -> Terminal<TestBackend> {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal
        .draw(|frame| frame.render_widget(EpisodeView::replay(state, theme), frame.area()))
        .unwrap();
    terminal
}

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

#[test]
fn step_13_at_80x24() {
    let terminal = draw(&episode_2_at(13), &theme(), 80, 24);
    assert_snapshot!(terminal.backend());
}

#[test]
fn step_13_at_120x40() {
    let terminal = draw(&episode_2_at(13), &theme(), 120, 40);
    assert_snapshot!(terminal.backend());
}

#[test]
fn at_the_minimum_size_and_below() {
    let (width, height) = MIN_SIZE;
    assert_snapshot!("minimum", draw(&episode_2_at(13), &theme(), width, height).backend());
    assert_snapshot!("too_small", draw(&episode_2_at(13), &theme(), width - 1, height).backend());
}

#[test]
fn help_overlay_lists_every_key() {
    let mut state = episode_2_at(0);
    state.update(Action::ToggleHelp);
    assert_snapshot!(draw(&state, &theme(), 80, 24).backend());
}

#[test]
fn styles_follow_theme_roles() {
    let theme = theme();
    let terminal = draw(&episode_2_at(13), &theme, 80, 24);
    assert_snapshot!(support::style_runs(terminal.backend().buffer(), &theme));
}

#[test]
fn every_size_down_to_nothing_renders_without_panicking() {
    let state = episode_2_at(100);
    let theme = theme();
    for width in 0..=MIN_SIZE.0 + 2 {
        for height in 0..=MIN_SIZE.1 + 2 {
            draw(&state, &theme, width, height);
        }
    }
}

#[test]
fn playing_changes_the_frame() {
    let mut state = episode_2_at(0);
    let before = draw(&state, &theme(), 80, 24).backend().to_string();
    state.update(Action::TogglePlay);
    state.update(Action::Tick(std::time::Duration::from_secs(2)));
    let after = draw(&state, &theme(), 80, 24).backend().to_string();
    assert_ne!(before, after);
    assert!(after.contains("2 / 200"), "{after}");
    assert!(after.contains("playing"), "{after}");
}
