//! Tab moves the focus over the panels of the view on screen and `z` zooms the focused
//! one: every panel of every view is reached and zoomed, the focus is drawn in heavy
//! lines in its theme role (also without colour), and Observe's second row, not laid out
//! below 40 rows, is drawn zoomed when focused.

use crate::support::{app_on, draw_app, style_runs};

use empathic::app::action::Action;
use empathic::app::shell::App;
use empathic::app::view_id::ViewId;
use empathic::ui::theme::{BUILT_IN, ColorMode, Theme};
use insta::assert_snapshot;
use ratatui::buffer::Buffer;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

fn draw(app: &App, width: u16, height: u16) -> Buffer {
    draw_app(app, &theme(), width, height).backend().buffer().clone()
}

/// The application on `view` with the focus moved `tabs` panels on.
fn focused(view: ViewId, tabs: usize) -> App {
    let mut app = app_on(view);
    for _ in 0..tabs {
        app.update(Action::NextPanel);
    }
    app
}

fn text(buf: &Buffer) -> String {
    empathic::ui::buffer_text(buf)
}

/// The row of the focused panel's top edge, its first heavy corner and its last (a
/// group of panels focused as one, Replay's playback, is framed from its first to last).
fn heavy_top(buf: &Buffer) -> (u16, u16, u16) {
    let area = buf.area;
    let cells = (0..area.height).flat_map(|y| (0..area.width).map(move |x| (x, y)));
    let (left, top) = cells.clone().find(|&p| buf[p].symbol() == "┏").unwrap_or_default();
    let right = (0..area.width).rev().find(|&x| buf[(x, top)].symbol() == "┓");
    (top, left, right.unwrap_or_default())
}

fn heavy_corners(buf: &Buffer) -> usize {
    buf.content().iter().filter(|cell| cell.symbol() == "┏").count()
}

#[test]
fn every_panel_of_every_view_zooms_over_the_view() {
    for view in ViewId::ALL {
        for (width, height) in [(80, 24), (160, 48)] {
            let mut drawn: Vec<String> = Vec::new();
            for (panel, name) in view.panels().iter().enumerate() {
                let mut app = focused(view, panel);
                app.update(Action::ToggleZoom);
                let buf = draw(&app, width, height);
                let (top, left, right) = heavy_top(&buf);
                let across = top <= 2 && right - left + 3 >= width;
                assert!(across, "{view:?} {name} at {width}x{height}:\n{}", text(&buf));
                assert!(!drawn.contains(&text(&buf)), "{view:?} {name} drawn as another panel");
                drawn.push(text(&buf));
            }
        }
    }
}

#[test]
fn tab_reaches_every_panel_and_shows_one_focus() {
    for view in ViewId::ALL {
        let panels = view.panels().len();
        for panel in 0..=panels {
            let buf = draw(&focused(view, panel), 80, 24);
            assert!(heavy_corners(&buf) >= 1, "{view:?} panel {panel}:\n{}", text(&buf));
        }
        let round = draw(&focused(view, panels), 80, 24);
        assert_eq!(text(&round), text(&draw(&focused(view, 0), 80, 24)), "{view:?} wraps");
    }
}

#[test]
fn the_focus_shows_in_every_theme_with_and_without_colour() {
    for (name, _) in BUILT_IN {
        for mode in [ColorMode::TrueColor, ColorMode::Indexed, ColorMode::None] {
            let theme = Theme::load(Some(name), mode).unwrap();
            let terminal = draw_app(&focused(ViewId::Observe, 4), &theme, 80, 24);
            let buf = terminal.backend().buffer();
            let corner = buf.content().iter().find(|cell| cell.symbol() == "┏");
            let corner = corner.unwrap_or_else(|| panic!("{name} {mode:?}: no focus"));
            assert_eq!(corner.style().add_modifier, theme.focus.add_modifier, "{name} {mode:?}");
        }
    }
}

#[test]
fn observe_draws_its_second_row_zoomed_when_focused_below_40_rows() {
    let entropy = ViewId::Observe.panels().iter().position(|&p| p == "Belief entropy").unwrap();
    let mut zoomed = focused(ViewId::Observe, entropy);
    zoomed.update(Action::ToggleZoom);
    let hidden = focused(ViewId::Observe, entropy);
    let body = |app: &App| {
        let text = text(&draw(app, 80, 24));
        text.lines().take(23).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(body(&hidden), body(&zoomed), "all but the hint line (q quits, not unzooms)");
    assert!(body(&hidden).contains("Belief entropy"));
    assert_ne!(text(&draw(&hidden, 160, 48)), text(&draw(&zoomed, 160, 48)), "laid out");
}

#[test]
fn the_help_names_the_focused_panel_and_the_focus_keys() {
    let mut app = focused(ViewId::Observe, 4);
    app.update(Action::ToggleHelp);
    let text = draw_app(&app, &theme(), 80, 30).backend().to_string();
    assert!(text.contains("Observe keys · Mapping focused"), "{text}");
    for key in ["next panel", "previous panel", "zoom"] {
        assert!(text.contains(key), "{key} in {text}");
    }
}

/// Observe with its mapping focused, then zoomed, at 80x24 and 160x48; the focus role's
/// cells at 80x24.
#[test]
fn observe_focused_and_zoomed() {
    let theme = theme();
    let mut app = focused(ViewId::Observe, 4);
    for (width, height) in [(80, 24), (160, 48)] {
        let name = format!("observe_mapping_focused_{width}x{height}");
        assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
    }
    let terminal = draw_app(&app, &theme, 80, 24);
    assert_snapshot!("observe_focus_styles_80x24", style_runs(terminal.backend().buffer(), &theme));
    app.update(Action::ToggleZoom);
    for (width, height) in [(80, 24), (160, 48)] {
        let name = format!("observe_mapping_zoomed_{width}x{height}");
        assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
    }
}
