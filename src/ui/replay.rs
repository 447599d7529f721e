//! The replay view: the field beside the episode's figures, a hint line below.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::robotaxi::{self, FieldWidget, object_style, object_symbol};
use super::theme::Theme;
use super::{HelpOverlay, HintLine, TooSmall};
use crate::app::keymap::REPLAY;
use crate::app::replay::ReplayState;
use crate::robotaxi::ObjectKind;

/// The smallest terminal the view works in.
pub const MIN_SIZE: (u16, u16) = (
    robotaxi::MIN_SIZE.0 + 2 + PANEL_WIDTH,
    robotaxi::MIN_SIZE.1 + 3,
);
const PANEL_WIDTH: u16 = 26;
/// Rows the episode figures need, borders included.
const EPISODE_PANEL_HEIGHT: u16 = 9;

/// Draws a [`ReplayState`].
///
/// ```text
/// ┌ Robotaxi · title ───────────┐┌ Episode ────────┐
/// │                             ││ step, reward,   │
/// │        the field            ││ return, policy, │
/// │                             │├ Legend ─────────┤
/// │                             ││ objects         │
/// └─────────────────────────────┘└─────────────────┘
///  hint line (keys)
/// ```
pub struct ReplayView<'a> {
    pub state: &'a ReplayState,
    pub theme: &'a Theme,
}

impl Widget for ReplayView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            TooSmall {
                needed: MIN_SIZE,
                theme: self.theme,
            }
            .render(area, buf);
            return;
        }
        let [main, hints] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(1)]).areas(area);
        let [field_area, side] =
            Layout::horizontal([Constraint::Min(0), Constraint::Length(PANEL_WIDTH)]).areas(main);
        let title = Line::from(vec![
            Span::styled(" Robotaxi ", self.theme.title),
            Span::styled(format!("· {} ", self.state.title()), self.theme.dim),
        ]);
        let block = Block::bordered()
            .border_style(self.theme.border)
            .title(title);
        let inner = block.inner(field_area);
        block.render(field_area, buf);
        FieldWidget {
            field: &self.state.current().field,
            theme: self.theme,
        }
        .render(inner, buf);
        let legend_height = ObjectKind::ALL.len() as u16 + 2;
        if side.height >= EPISODE_PANEL_HEIGHT + legend_height {
            let [episode, legend] =
                Layout::vertical([Constraint::Min(0), Constraint::Length(legend_height)])
                    .areas(side);
            self.episode_panel(episode, buf);
            self.legend(legend, buf);
        } else {
            self.episode_panel(side, buf);
        }
        HintLine {
            table: REPLAY,
            theme: self.theme,
        }
        .render(hints, buf);
        if self.state.help_shown() {
            HelpOverlay {
                title: "Replay keys",
                table: REPLAY,
                theme: self.theme,
            }
            .render(area, buf);
        }
    }
}

impl ReplayView<'_> {
    fn episode_panel(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let state = self.state;
        let (step, last) = state.position();
        let reward = state.current().reward;
        let reward_style = match reward {
            r if r > 0 => theme.positive,
            r if r < 0 => theme.negative,
            _ => theme.text,
        };
        let total = state.return_so_far();
        let row = |label: &'static str, value: Span<'static>| {
            Line::from(vec![Span::styled(format!("{label:<8}"), theme.dim), value])
        };
        let mut lines = vec![
            row(
                "step",
                Span::styled(format!("{step} / {last}"), theme.value),
            ),
            row("reward", Span::styled(format!("{reward:+}"), reward_style)),
            row(
                "return",
                Span::styled(
                    format!("{total:+}"),
                    if total < 0 {
                        theme.negative
                    } else {
                        theme.value
                    },
                ),
            ),
        ];
        if let Some(kind) = state.taken() {
            lines.push(row(
                "took",
                Span::styled(kind.name(), object_style(theme, kind)),
            ));
        }
        if let Some(target) = state.policy_target() {
            lines.push(row(
                "policy",
                Span::styled(format!("go for {}", target.name()), theme.text),
            ));
        }
        let status = if state.is_playing() {
            "▶ playing"
        } else {
            "❚❚ paused"
        };
        lines.push(Line::default());
        lines.push(Line::from(vec![
            Span::styled(status, theme.value),
            Span::styled(
                format!("  {} steps/s", state.steps_per_second()),
                theme.text,
            ),
        ]));
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(" Episode ", theme.title));
        Paragraph::new(lines).block(block).render(area, buf);
    }

    fn legend(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let rewards = self.state.config().rewards;
        let lines: Vec<Line> = ObjectKind::ALL
            .into_iter()
            .map(|kind| {
                Line::from(vec![
                    Span::styled(
                        format!(" {} ", object_symbol(kind)),
                        object_style(theme, kind),
                    ),
                    Span::styled(
                        format!(" {:<11}{:+}", kind.name(), rewards.reward(kind)),
                        theme.text,
                    ),
                ])
            })
            .collect();
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(" Legend ", theme.title));
        Paragraph::new(lines).block(block).render(area, buf);
    }
}
