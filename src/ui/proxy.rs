//! The proxy test view: the masked field (object types as anonymous colours, no reward,
//! return or object name anywhere), the ranking being entered, and the observer's
//! reaction stream at the step on screen.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::fit::fit;
use super::focus::draw_panels;
use super::panels::{Panels, SessionPanel};
use super::robotaxi::{self, FieldWidget, Mask};
use super::theme::Theme;
use crate::app::focus::Focus;
use crate::app::proxy::{ProxyTest, Stage};
use crate::robotaxi::ObjectKind;
use crate::session::format::MaskColour;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
const SIDE_WIDTH: u16 = 34;
/// Rows of the field, small and large.
const FIELD_ROWS: (u16, u16) = (robotaxi::MIN_SIZE.1 + 4, robotaxi::LARGE_SIZE.1 + 2);
const LARGE_FROM: u16 = 40;

/// Draws a proxy test.
///
/// ```text
/// ┌ Proxy test · masked replay ───────────┐┌ Your ranking ───────────┐
/// │  the field, objects as b / o / v      ││ proxy, step, playback,  │
/// │                                       ││ the ranking so far      │
/// └───────────────────────────────────────┘└─────────────────────────┘
/// ┌ AU intensity ┐┌ Nod / shake energy ┐┌ Tracking confidence ┐
/// └──────────────┘└────────────────────┘└─────────────────────┘
///  source · fps · dropped · clock offset
/// ```
///
/// A zoomed panel takes all but the status.
pub struct ProxyView<'a> {
    pub state: &'a ProxyTest,
    pub focus: Focus,
    pub theme: &'a Theme,
}

/// The theme style of a mask colour.
pub fn mask_style(theme: &Theme, colour: MaskColour) -> Style {
    match colour {
        MaskColour::Blue => theme.mask_blue,
        MaskColour::Orange => theme.mask_orange,
        MaskColour::Violet => theme.mask_violet,
    }
}

impl Widget for ProxyView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let rows = if area.height >= LARGE_FROM { FIELD_ROWS.1 } else { FIELD_ROWS.0 };
        let [top, plots, status] =
            Layout::vertical([Constraint::Length(rows), Constraint::Min(0), Constraint::Length(1)])
                .areas(area);
        let [field, side] =
            Layout::horizontal([Constraint::Min(0), Constraint::Length(SIDE_WIDTH)]).areas(top);
        let snapshot = self.state.panels();
        let panels = Panels { snapshot: &snapshot, theme: self.theme };
        let [aus, head, confidence] = Panels::reactions_row(plots);
        let areas = [Some(field), Some(side), aus, head, confidence];
        draw_panels(
            Some(self.focus),
            &areas,
            top.union(plots),
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.field(at, buf),
                1 => self.side(at, buf),
                _ => panels.draw_nth(&SessionPanel::REACTIONS, panel - 2, at, buf),
            },
        );
        Paragraph::new(fit(&panels.source_parts(), usize::from(status.width))).render(status, buf);
    }
}

impl ProxyView<'_> {
    fn mask(&self) -> Mask {
        let masking = self.state.masking();
        ObjectKind::ALL.map(|kind| {
            let colour = masking.colour(kind);
            (colour.initial(), mask_style(self.theme, colour))
        })
    }

    fn field(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let title = Line::from(vec![
            Span::styled(" Proxy test ", theme.title),
            Span::styled("· masked replay ", theme.dim),
        ]);
        let block = Block::bordered().border_style(theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        let episode = self.state.episode();
        FieldWidget { field: episode.field, theme, mask: Some(self.mask()) }.render(inner, buf);
    }

    fn side(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let state = self.state;
        let episode = state.episode();
        let row = |label: &'static str, value: String| {
            Line::from(vec![
                Span::styled(format!("{label:<7}"), theme.dim),
                Span::styled(value, theme.value),
            ])
        };
        let mut lines = vec![
            row(
                "proxy",
                if state.proxy().is_empty() { "?".to_owned() } else { state.proxy().to_owned() },
            ),
            row("step", format!("{} / {}", episode.step, episode.last)),
            Line::default(),
        ];
        match state.stage() {
            Stage::Naming => {
                lines.push(Line::styled("Type your proxy id, then Enter:", theme.text));
                lines.push(Line::styled(format!("{}▏", state.proxy()), theme.value));
            }
            Stage::Unnamed => {
                lines.push(Line::styled("Enter to type your proxy id.", theme.text));
            }
            Stage::Ranking | Stage::Saving => {
                lines.push(Line::styled(
                    "Which colour pays most? Press the colours, most rewarding first:",
                    theme.text,
                ));
                lines.push(self.ranking_line());
            }
            Stage::Done(stored) => {
                lines.push(self.ranking_line());
                if let Some((_, tau)) = state.answer() {
                    lines.push(row("tau", format!("{tau:+.2} against the truth")));
                }
                let (text, style) = match stored {
                    Ok(file) => (format!("stored in {file}"), theme.text),
                    Err(problem) => (problem.clone(), theme.warning),
                };
                lines.push(Line::styled(text, style));
            }
        }
        if !state.stores() && !matches!(state.stage(), Stage::Naming | Stage::Unnamed) {
            lines.push(Line::styled("practice: answers are scored, not stored", theme.dim));
        }
        if let Some(problem) = state.problem() {
            lines.push(Line::styled(problem.to_owned(), theme.warning));
        }
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(" Your ranking ", theme.title));
        Paragraph::new(lines).block(block).wrap(Wrap { trim: true }).render(area, buf);
    }

    /// `1 b blue  2 o orange  3 _`: the colours ranked so far.
    fn ranking_line(&self) -> Line<'static> {
        let theme = self.theme;
        let ranked = self.state.ranked();
        let mut spans = Vec::new();
        for place in 0..MaskColour::ALL.len() {
            spans.push(Span::styled(format!("{} ", place + 1), theme.dim));
            match ranked.get(place) {
                Some(&colour) => {
                    spans.push(Span::styled(
                        colour.initial().to_string(),
                        mask_style(theme, colour),
                    ));
                    spans.push(Span::styled(format!(" {}  ", colour.name()), theme.text));
                }
                None => spans.push(Span::styled("_  ", theme.dim)),
            }
        }
        Line::from(spans)
    }
}
