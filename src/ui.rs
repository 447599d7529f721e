//! The views: each draws state it is given (never the clock, never a mutation).
//!
//! - [`theme`]: styles by role from `themes/*.toml`.
//! - [`annotate`]: the Annotate view (channel marks over the reaction stream).
//! - [`focus`]: the panel focus drawn (a heavy border, or the panel zoomed).
//! - [`fit`]: a line of parts kept by rank when it is too narrow (status lines, titles).
//! - [`robotaxi`]: the Robotaxi field.
//! - [`study`]: the study's screens.
//! - [`episode`]: a Robotaxi episode with its figures (replay, live, driving).
//! - [`live`]: the Live view (the belief-driven agent, its belief, entropy, mapping).
//! - [`observe`]: the Observe view (playbacks, reaction plots, mapping, belief).
//! - [`panels`]: a recorded session's reaction, mapping and belief panels.
//! - [`practice`]: the Practice view (the driven episode and its recording).
//! - [`proxy`]: the proxy test (masked field, ranking, reaction stream).
//! - [`record`]: a session being recorded: the episode, the source's and recording's
//!   status (the Record view, and the status rows Practice and Study share).
//! - [`replay`]: the Replay view (any session, with its event timeline).
//! - [`series`]: reusable panels: a time series and labelled bars.
//! - [`shell`]: the application's frame (tab bar, the view on screen, hints, help).
//! - [`evaluate`]: the Evaluate view (H1, priors, H3, online learning).
//! - [`train`]: the Train view (loss curves, the run, trials, progress).
//! - [`trajectory`]: the Robot sorting view (the arm from above and the side, figures).
//!
//! Shared pieces live here: the hint line and help overlay built from a key table,
//! the "terminal too small" notice, and rendering any widget to text for tests and
//! bug reports.

pub mod annotate;
pub mod episode;
pub mod evaluate;
pub mod fit;
pub mod focus;
pub mod live;
pub mod observe;
pub mod panels;
pub mod practice;
pub mod proxy;
pub mod record;
pub mod replay;
pub mod robotaxi;
pub mod series;
pub mod shell;
pub mod study;
pub mod theme;
pub mod train;
pub mod trajectory;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Flex, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};

use crate::app::keymap::{Binding, key_label};
use theme::Theme;

/// One line of the most useful keys of a view, as many as fit whole (the help lists all).
pub struct HintLine<'a> {
    pub table: &'a [Binding],
    pub theme: &'a Theme,
}

impl Widget for HintLine<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let mut spans = vec![Span::raw(" ")];
        let mut width = 1;
        for binding in self.table.iter().filter(|b| b.hint) {
            let key = binding.keys.first().map_or_else(String::new, |&k| key_label(k));
            let help = format!(" {}  ", binding.help);
            let (key_width, help_width) = (Span::raw(&key).width(), Span::raw(&help).width());
            if width + key_width + Span::raw(help.trim_end()).width() > usize::from(area.width) {
                break;
            }
            width += key_width + help_width;
            let key_style = if binding.enabled { self.theme.key } else { self.theme.dim };
            spans.push(Span::styled(key, key_style));
            spans.push(Span::styled(help, self.theme.dim));
        }
        Paragraph::new(Line::from(spans)).render(area, buf);
    }
}

/// Every key of a view, centred over it.
pub struct HelpOverlay<'a> {
    pub title: &'a str,
    pub table: &'a [Binding],
    pub theme: &'a Theme,
}

/// Width of the help in one column, and of each of its two columns when the keys do not
/// fit one below the other.
const HELP_WIDTH: u16 = 44;
const HELP_COLUMN: (usize, usize) = (38, 12);

impl Widget for HelpOverlay<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let rows = usize::from(area.height.saturating_sub(2));
        let two = self.table.len() > rows;
        let (column, key_width) = if two { HELP_COLUMN } else { (usize::from(HELP_WIDTH), 18) };
        let entry = |binding: &Binding| {
            let keys: Vec<String> = binding.keys.iter().map(|&k| key_label(k)).collect();
            let (key_style, help_style) = if binding.enabled {
                (self.theme.key, self.theme.text)
            } else {
                (self.theme.dim, self.theme.dim)
            };
            // Only a left column needs its help padded to where the right one starts.
            let help_width = if two { column.saturating_sub(key_width + 1) } else { 0 };
            vec![
                Span::styled(format!(" {:<key_width$}", keys.join(" ")), key_style),
                Span::styled(format!("{:<help_width$}", binding.help), help_style),
            ]
        };
        let height = if two { self.table.len().div_ceil(2) } else { self.table.len() };
        let lines: Vec<Line> = (0..height)
            .map(|row| {
                let mut spans = entry(&self.table[row]);
                if let Some(right) = self.table.get(row + height).filter(|_| two) {
                    spans.extend(entry(right));
                }
                Line::from(spans)
            })
            .collect();
        let width = if two { 2 * column as u16 + 2 } else { HELP_WIDTH };
        let height = (height as u16 + 2).min(area.height);
        let [row] = Layout::vertical([Constraint::Length(height)]).flex(Flex::Center).areas(area);
        let [popup] = Layout::horizontal([Constraint::Length(width.min(area.width))])
            .flex(Flex::Center)
            .areas(row);
        Clear.render(popup, buf);
        let title = Span::styled(format!(" {} ", self.title), self.theme.title);
        let block = Block::bordered().border_style(self.theme.border).title(title);
        Paragraph::new(lines).block(block).render(popup, buf);
    }
}

/// Shown instead of a view whose minimum size the terminal does not reach.
pub struct TooSmall<'a> {
    pub needed: (u16, u16),
    pub theme: &'a Theme,
}

impl Widget for TooSmall<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let text = format!(
            "Terminal too small: {}x{}, needs {}x{}. Enlarge it or press q.",
            area.width, area.height, self.needed.0, self.needed.1
        );
        Paragraph::new(Span::styled(text, self.theme.warning))
            .wrap(Wrap { trim: true })
            .render(area, buf);
    }
}

/// Renders a widget into a buffer of the given size and returns it as text lines.
pub fn render_to_text(widget: impl Widget, width: u16, height: u16) -> String {
    let area = Rect::new(0, 0, width, height);
    let mut buf = Buffer::empty(area);
    widget.render(area, &mut buf);
    buffer_text(&buf)
}

/// The characters of a buffer, one line per row, trailing spaces kept.
pub fn buffer_text(buf: &Buffer) -> String {
    let area = buf.area;
    let mut text = String::new();
    for y in area.top()..area.bottom() {
        let mut skip = 0;
        for x in area.left()..area.right() {
            if skip > 0 {
                skip -= 1;
                continue;
            }
            let symbol = buf[(x, y)].symbol();
            skip = unicode_width(symbol).saturating_sub(1);
            text.push_str(symbol);
        }
        text.push('\n');
    }
    text
}

fn unicode_width(symbol: &str) -> usize {
    ratatui::text::Span::raw(symbol).width()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::keymap::global;
    use crate::ui::theme::ColorMode;

    #[test]
    fn the_hint_line_shows_only_the_keys_that_fit_whole() {
        let theme = Theme::default_for(ColorMode::None);
        let table = global();
        let hints = |width| render_to_text(HintLine { table: &table, theme: &theme }, width, 1);
        assert_eq!(hints(24), " ? help  q quit         \n");
        assert_eq!(hints(25).trim_end(), " ? help  q quit", "'Tab next panel' needs 15");
        assert!(hints(31).contains("Tab next panel"), "{}", hints(31));
    }
}
