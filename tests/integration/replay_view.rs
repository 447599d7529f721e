//! Snapshots of the Robotaxi replay view drawn from a reference episode.

use crate::support::{self, app_on, draw_app};

use empathic::app::action::Action;
use empathic::app::view::ViewId;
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
    assert!(after.contains("2 / 200"), "{after}");
    assert!(after.contains("playing"), "{after}");
}
