//! The panel focus drawn: the focused panel's border in heavy lines and the focus role,
//! or the focused panel alone over the view when it is zoomed.

use ratatui::buffer::Buffer;
use ratatui::layout::{Position, Rect};

use super::theme::Theme;
use crate::app::focus::Focus;

/// Draws a view's panels with `draw` (given a panel's place in the view's panel list and
/// its area) where `areas` puts them, `None` for a panel not laid out at this size, and
/// marks the focused one. A zoomed focus, or one on a panel not laid out, draws that
/// panel alone over `whole` instead, so Tab reaches every panel at any size. Without a
/// focus (a panel group shown where Tab does not reach it) the panels are drawn as laid
/// out.
pub fn draw_panels(
    focus: Option<Focus>,
    areas: &[Option<Rect>],
    whole: Rect,
    theme: &Theme,
    buf: &mut Buffer,
    mut draw: impl FnMut(usize, Rect, &mut Buffer),
) {
    let focused = focus.map(|focus| {
        let laid_out = areas.get(focus.panel).copied().flatten().filter(|_| !focus.zoomed);
        (focus.panel, laid_out)
    });
    if let Some((panel, None)) = focused {
        draw(panel, whole, buf);
        return mark_focus(whole, theme, buf);
    }
    for (panel, area) in areas.iter().enumerate() {
        if let Some(area) = area {
            draw(panel, *area, buf);
        }
    }
    if let Some((_, Some(area))) = focused {
        mark_focus(area, theme, buf);
    }
}

/// Redraws the border of the panel drawn in `area` in heavy lines and the focus role; the
/// title and anything else on the edge is left as it is.
pub fn mark_focus(area: Rect, theme: &Theme, buf: &mut Buffer) {
    let area = area.intersection(buf.area);
    if area.is_empty() {
        return;
    }
    let (left, right, top, bottom) = (area.left(), area.right() - 1, area.top(), area.bottom() - 1);
    let rows = (top..=bottom).flat_map(|y| [Position::new(left, y), Position::new(right, y)]);
    let columns = (left..=right).flat_map(|x| [Position::new(x, top), Position::new(x, bottom)]);
    for position in rows.chain(columns) {
        let cell = &mut buf[position];
        if let Some(heavy) = heavy(cell.symbol()) {
            // Reset first: the border's own modifiers (a dim one) would blur the focus.
            cell.reset();
            cell.set_symbol(heavy).set_style(theme.focus);
        }
    }
}

/// Redraws every box drawn in `area` (a group of panels focused as one) in heavy lines
/// and the focus role: their seams too, so that no box of the group stays light. Only for
/// groups whose contents draw no box lines.
pub fn mark_focus_group(area: Rect, theme: &Theme, buf: &mut Buffer) {
    let area = area.intersection(buf.area);
    for position in area.positions() {
        let cell = &mut buf[position];
        if let Some(heavy) = heavy(cell.symbol()) {
            cell.reset();
            cell.set_symbol(heavy).set_style(theme.focus);
        }
    }
}

/// The heavy form of a light border line.
fn heavy(symbol: &str) -> Option<&'static str> {
    Some(match symbol {
        "─" => "━",
        "│" => "┃",
        "┌" => "┏",
        "┐" => "┓",
        "└" => "┗",
        "┘" => "┛",
        "├" => "┣",
        "┤" => "┫",
        "┬" => "┳",
        "┴" => "┻",
        "┼" => "╋",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use ratatui::widgets::{Block, Widget};

    use super::*;
    use crate::ui::buffer_text;
    use crate::ui::theme::ColorMode;

    fn boxes(focus: Focus, areas: &[Option<Rect>]) -> (String, Buffer) {
        let theme = Theme::default_for(ColorMode::TrueColor);
        let whole = Rect::new(0, 0, 12, 3);
        let mut buf = Buffer::empty(whole);
        draw_panels(Some(focus), areas, whole, &theme, &mut buf, |panel, area, buf| {
            Block::bordered().title(panel.to_string()).render(area, buf);
        });
        (buffer_text(&buf), buf)
    }

    #[test]
    fn the_focused_panel_is_drawn_heavy_in_the_focus_role() {
        let areas = [Some(Rect::new(0, 0, 6, 3)), Some(Rect::new(6, 0, 6, 3))];
        let (text, buf) = boxes(Focus { panel: 1, zoomed: false }, &areas);
        assert_eq!(text, "┌0───┐┏1━━━┓\n│    │┃    ┃\n└────┘┗━━━━┛\n");
        let theme = Theme::default_for(ColorMode::TrueColor);
        assert_eq!(buf[(6, 0)].fg, theme.focus.fg.unwrap_or_default());
        assert_eq!(buf[(7, 0)].symbol(), "1", "the title is left alone");
    }

    #[test]
    fn a_zoomed_panel_or_one_not_laid_out_is_drawn_alone_over_the_view() {
        let areas = [Some(Rect::new(0, 0, 6, 3)), None];
        let alone = "┏0━━━━━━━━━┓\n┃          ┃\n┗━━━━━━━━━━┛\n";
        assert_eq!(boxes(Focus { panel: 0, zoomed: true }, &areas).0, alone);
        let hidden = boxes(Focus { panel: 1, zoomed: false }, &areas).0;
        assert_eq!(hidden, alone.replace('0', "1"));
    }

    #[test]
    fn without_a_focus_the_panels_are_drawn_as_laid_out() {
        let theme = Theme::default_for(ColorMode::None);
        let mut buf = Buffer::empty(Rect::new(0, 0, 4, 2));
        let areas = [Some(Rect::new(0, 0, 4, 2)), None];
        draw_panels(None, &areas, buf.area, &theme, &mut buf, |panel, area, buf| {
            Block::bordered().title(panel.to_string()).render(area, buf);
        });
        assert_eq!(buffer_text(&buf), "┌0─┐\n└──┘\n");
    }

    #[test]
    fn a_group_focused_as_one_is_heavy_at_its_seams_too() {
        let theme = Theme::default_for(ColorMode::None);
        let mut buf = Buffer::empty(Rect::new(0, 0, 8, 2));
        Block::bordered().render(Rect::new(0, 0, 4, 2), &mut buf);
        Block::bordered().render(Rect::new(4, 0, 4, 2), &mut buf);
        mark_focus_group(buf.area, &theme, &mut buf);
        assert_eq!(buffer_text(&buf), "┏━━┓┏━━┓\n┗━━┛┗━━┛\n");
    }

    #[test]
    fn marking_an_area_off_the_buffer_does_nothing() {
        let theme = Theme::default_for(ColorMode::None);
        let mut buf = Buffer::empty(Rect::new(0, 0, 4, 2));
        mark_focus(Rect::new(10, 10, 3, 3), &theme, &mut buf);
        mark_focus(Rect::new(0, 0, 0, 0), &theme, &mut buf);
        assert_eq!(buffer_text(&buf), "    \n    \n");
    }
}
