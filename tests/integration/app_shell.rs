//! The application shell over every view: a snapshot matrix of sizes, switching, the
//! help, and tiny terminals.

use crate::support::{app_on, draw_app, style_runs};

use empathic::app::action::Action;
use empathic::app::view_id::ViewId;
use empathic::ui::shell::min_size;
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

fn theme() -> Theme {
    Theme::load(None, ColorMode::TrueColor).unwrap()
}

/// Every view at 80x24, 160x48, its minimum and one column below it; a view added to
/// `ViewId::ALL` without snapshots fails here.
#[test]
fn every_view_at_every_size() {
    let theme = theme();
    for view in ViewId::ALL {
        let app = app_on(view);
        let (width, height) = min_size(view);
        let sizes = [
            ("80x24", 80, 24),
            ("160x48", 160, 48),
            ("minimum", width, height),
            ("too_small", width - 1, height),
        ];
        for (suffix, width, height) in sizes {
            let name = format!("{}_{suffix}", view.slug());
            assert_snapshot!(name, draw_app(&app, &theme, width, height).backend());
        }
    }
}

#[test]
fn the_tab_bar_marks_the_view_on_screen() {
    let theme = theme();
    for view in ViewId::ALL {
        let terminal = draw_app(&app_on(view), &theme, 80, 24);
        let buffer = terminal.backend().buffer();
        let marked: String = (0..80)
            .filter(|&x| buffer[(x, 0)].style().bg == theme.highlight.bg)
            .map(|x| buffer[(x, 0)].symbol().to_owned())
            .collect();
        assert!(marked.contains(view.title()), "{view:?}: {marked:?}");
    }
}

#[test]
fn the_help_lists_the_view_keys_and_the_application_keys() {
    for view in ViewId::ALL {
        let mut app = app_on(view);
        app.update(Action::ToggleHelp);
        let text = draw_app(&app, &theme(), 80, 30).backend().to_string();
        assert!(text.contains(&format!("{} keys", view.title())), "{text}");
        for other in ViewId::ALL {
            assert!(text.contains(other.title()), "{other:?} missing in {text}");
        }
        assert!(text.contains("quit"), "{text}");
    }
}

#[test]
fn every_size_down_to_nothing_renders_without_panicking() {
    let theme = theme();
    for view in ViewId::ALL {
        let app = app_on(view);
        let (width, height) = min_size(view);
        for w in (0..=width + 2).step_by(3) {
            for h in 0..=height + 2 {
                draw_app(&app, &theme, w, h);
            }
        }
    }
}

#[test]
fn every_shipped_theme_draws_every_view() {
    for (name, _) in empathic::ui::theme::BUILT_IN {
        for mode in [ColorMode::TrueColor, ColorMode::Indexed, ColorMode::None] {
            let theme = Theme::load(Some(name), mode).unwrap();
            for view in ViewId::ALL {
                let text = draw_app(&app_on(view), &theme, 80, 24).backend().to_string();
                assert!(text.contains(view.title()), "{name} {mode:?} {view:?}");
            }
        }
    }
}

#[test]
fn the_map_ranking_is_marked_in_its_theme_role() {
    let theme = theme();
    let terminal = draw_app(&app_on(ViewId::Observe), &theme, 160, 48);
    let buffer = terminal.backend().buffer();
    let text = terminal.backend().to_string();
    let markers: Vec<_> = (0..buffer.area.height)
        .flat_map(|y| (0..buffer.area.width).map(move |x| (x, y)))
        .filter(|&(x, y)| buffer[(x, y)].symbol() == "◀")
        .collect();
    assert_eq!(markers.len(), 2, "the likeliest class and the MAP ranking: {text}");
    for (x, y) in markers {
        assert_eq!(buffer[(x, y)].style().fg, theme.posterior_map.fg);
    }
}

#[test]
fn observe_marks_simulated_reactions() {
    let theme = theme();
    let terminal = draw_app(&app_on(ViewId::Observe), &theme, 160, 48);
    let text = terminal.backend().to_string();
    assert!(text.contains("simulated observer") && text.contains("SIMULATED"), "{text}");
}

#[test]
fn with_the_mouse_a_tab_click_shows_its_view_and_the_wheel_steps() {
    use crossterm::event::{KeyModifiers, MouseButton, MouseEvent, MouseEventKind};
    use empathic::ui::shell::mouse_action;
    use ratatui::layout::Rect;

    let theme = theme();
    let at = |kind, column, row| MouseEvent { kind, column, row, modifiers: KeyModifiers::NONE };
    let click = |column| at(MouseEventKind::Down(MouseButton::Left), column, 0);
    for (width, height) in [(160, 48), (80, 24)] {
        let area = Rect::new(0, 0, width, height);
        let app = app_on(ViewId::Observe);
        let bar = draw_app(&app, &theme, width, height).backend().buffer().clone();
        let row: String = (0..width).map(|x| bar[(x, 0)].symbol().to_owned()).collect();
        for (digit, view) in (1..).zip(ViewId::ALL) {
            let label = if width >= 160 {
                format!("{digit} {}", view.title())
            } else {
                format!(" {digit} ")
            };
            let column = row.find(&label).unwrap_or_else(|| panic!("{label:?} in {row:?}"));
            let shown = mouse_action(&app, &theme, click(column as u16 + 1), area);
            assert_eq!(shown, Some(Action::ShowView(view)), "{width}x{height} {label:?}");
        }
        assert_eq!(mouse_action(&app, &theme, click(0), area), None, "the margin");
        let below = at(MouseEventKind::Down(MouseButton::Left), 10, 5);
        assert_eq!(mouse_action(&app, &theme, below, area), None);
        let wheel = at(MouseEventKind::ScrollDown, 40, 20);
        assert_eq!(mouse_action(&app, &theme, wheel, area), Some(Action::StepForward));
        let wheel = at(MouseEventKind::ScrollUp, 40, 20);
        assert_eq!(mouse_action(&app, &theme, wheel, area), Some(Action::StepBack));
    }
    let tiny = Rect::new(0, 0, 20, 6);
    assert_eq!(mouse_action(&app_on(ViewId::Observe), &theme, click(3), tiny), None);
}

/// The styles that carry meaning, by theme role: Observe's MAP ranking, likeliest class
/// and SIMULATED source; the proxy test's mask colours; Annotate's open mark (a warning);
/// the practice drive's SIMULATED source; the robot's can and other object (positive and
/// negative), and its track.
#[test]
fn styles_that_carry_meaning_in_each_view() {
    let theme = theme();
    for (view, width, height) in [
        (ViewId::Observe, 160, 48),
        (ViewId::Proxy, 80, 24),
        (ViewId::Annotate, 80, 24),
        (ViewId::Practice, 80, 24),
        (ViewId::Sorting, 80, 24),
    ] {
        let terminal = draw_app(&app_on(view), &theme, width, height);
        let name = format!("{}_styles_{width}x{height}", view.slug());
        assert_snapshot!(name, style_runs(terminal.backend().buffer(), &theme));
    }
}

#[test]
fn observe_gives_the_field_its_share_of_the_row_and_scales_it_to_its_pane() {
    let app = app_on(ViewId::Observe);
    for (width, height, walls) in [(120, 40, 32), (160, 48, 48)] {
        let text = draw_app(&app, &theme(), width, height).backend().to_string();
        let lines: Vec<Vec<char>> = text.lines().map(|line| line.chars().collect()).collect();
        let pane_end = lines[1].iter().position(|&c| c == '┓').unwrap_or_default();
        assert!(pane_end + 2 >= usize::from(width) / 2, "{text}");
        let widest = lines.iter().map(|line| line.iter().filter(|&&c| c == '░').count()).max();
        assert!(widest >= Some(walls), "{width}x{height}: {text}");
    }
}
