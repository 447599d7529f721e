//! The Robotaxi episode view: the field beside the episode's figures.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::TooSmall;
use super::fit::{Part, Rank, fit};
use super::focus::draw_panels;
use super::panels::ranking_label;
use super::robotaxi::{self, FieldWidget, object_style, object_symbol};
use super::theme::Theme;
use crate::app::episode::{EpisodeSnapshot, Playback};
use crate::app::focus::Focus;
use crate::app::robotaxi_playback::RobotaxiPlayback;
use crate::robotaxi::{ObjectKind, RewardMapping};

/// The smallest terminal the view works in.
pub const MIN_SIZE: (u16, u16) = (robotaxi::MIN_SIZE.0 + 2 + PANEL_WIDTH, robotaxi::MIN_SIZE.1 + 2);
/// The width of the figures and the legend beside the field.
pub const PANEL_WIDTH: u16 = 26;
/// Rows the episode figures need, borders included.
const FIGURES_HEIGHT: u16 = 9;

/// Draws an episode snapshot with the keys of the view showing it.
///
/// ```text
/// ┌ Robotaxi · title ───────────┐┌ Episode ────────┐
/// │                             ││ step, reward,   │
/// │        the field            ││ return, policy, │
/// │                             │├ Legend ─────────┤
/// │                             ││ objects         │
/// └─────────────────────────────┘└─────────────────┘
/// ```
pub struct EpisodeView<'a> {
    pub snapshot: EpisodeSnapshot<'a>,
    /// The focus over the field, the figures and the legend, in a view that has one.
    pub focus: Option<Focus>,
    pub theme: &'a Theme,
}

impl Widget for EpisodeView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            TooSmall { needed: MIN_SIZE, theme: self.theme }.render(area, buf);
            return;
        }
        let [field_area, side] =
            Layout::horizontal([Constraint::Min(0), Constraint::Length(PANEL_WIDTH)]).areas(area);
        let legend_height = ObjectKind::ALL.len() as u16 + 2;
        let (figures, legend) = if side.height >= FIGURES_HEIGHT + legend_height {
            let [figures, legend] =
                Layout::vertical([Constraint::Min(0), Constraint::Length(legend_height)])
                    .areas(side);
            (figures, Some(legend))
        } else {
            (side, None)
        };
        let areas = [Some(field_area), Some(figures), legend];
        let draw = |panel, at, buf: &mut Buffer| match panel {
            0 => self.field(at, buf),
            1 => self.figures(at, buf),
            _ => self.legend(at, buf),
        };
        draw_panels(self.focus, &areas, area, self.theme, buf, draw);
    }
}

impl<'a> EpisodeView<'a> {
    /// The view of a replay.
    pub fn replay(state: &'a RobotaxiPlayback, theme: &'a Theme) -> Self {
        Self { snapshot: state.snapshot(), focus: None, theme }
    }
}

impl EpisodeView<'_> {
    fn field(&self, area: Rect, buf: &mut Buffer) {
        let title = fit(&self.field_title(), usize::from(area.width.saturating_sub(2)));
        let block = Block::bordered().border_style(self.theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        FieldWidget { field: self.snapshot.field, theme: self.theme, mask: None }
            .render(inner, buf);
    }

    /// " Robotaxi · participant · episode · ...": the pieces of the title that fit, the
    /// first cut short if need be, the later ones dropped whole (never a dangling " · ").
    fn field_title(&self) -> Vec<Part<'static>> {
        let mut parts = vec![Part::one(Rank::High, Span::styled(" Robotaxi ", self.theme.title))];
        let pieces = self.snapshot.title.split(" · ").filter(|piece| !piece.is_empty());
        for (index, piece) in pieces.enumerate() {
            let part = Part::one(Rank::Low, Span::styled(format!("· {piece} "), self.theme.dim));
            parts.push(if index == 0 { part.cuttable() } else { part });
        }
        parts
    }

    fn figures(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let reward_style = match s.reward {
            r if r > 0 => theme.positive,
            r if r < 0 => theme.negative,
            _ => theme.text,
        };
        let row = |label: &'static str, value: Span<'static>| {
            Line::from(vec![Span::styled(format!("{label:<8}"), theme.dim), value])
        };
        let total_style = if s.total < 0 { theme.negative } else { theme.value };
        let mut lines = vec![
            row("step", Span::styled(format!("{} / {}", s.step, s.last), theme.value)),
            row("reward", Span::styled(format!("{:+}", s.reward), reward_style)),
            row("return", Span::styled(format!("{:+}", s.total), total_style)),
        ];
        if let Some(kind) = s.taken {
            lines.push(row("took", Span::styled(kind.name(), object_style(theme, kind))));
        }
        if let Some(&ranking) = s.ranking.and_then(|r| RewardMapping::RANKINGS.get(r)) {
            let label = ranking_label(ranking);
            lines.push(row("follows", Span::styled(label, theme.posterior_map)));
        }
        if let Some(target) = s.policy_target {
            lines
                .push(row("policy", Span::styled(format!("go for {}", target.name()), theme.text)));
        }
        lines.push(Line::default());
        lines.push(playback_line(s.playback, theme));
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(" Episode ", theme.title));
        Paragraph::new(lines).block(block).render(area, buf);
    }

    fn legend(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let rewards = self.snapshot.rewards;
        let lines: Vec<Line> = ObjectKind::ALL
            .into_iter()
            .map(|kind| {
                Line::from(vec![
                    Span::styled(format!(" {} ", object_symbol(kind)), object_style(theme, kind)),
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

fn playback_line(playback: Playback, theme: &Theme) -> Line<'static> {
    let (status, pace) = match playback {
        Playback::Playing { steps_per_second } => ("▶ playing", Some(steps_per_second)),
        Playback::Paused { steps_per_second } => ("❚❚ paused", Some(steps_per_second)),
        Playback::Driving { steps_per_second } => ("◆ you drive", Some(steps_per_second)),
        Playback::Finished => ("■ finished", None),
    };
    let mut spans = vec![Span::styled(status, theme.value)];
    if let Some(pace) = pace {
        spans.push(Span::styled(format!("  {pace} steps/s"), theme.text));
    }
    Line::from(spans)
}
