//! The Annotate view: the marks of every channel over the seconds up to the cursor, the
//! list of marks, and the reaction stream below (AU intensities, nod and shake energy,
//! tracking confidence). Nothing of the episode, its rewards, the mapping or the belief
//! is drawn: the marks must come from the face alone.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::fit::fit;
use super::focus::draw_panels;
use super::panels::{Panels, SessionPanel};
use super::theme::Theme;
use crate::app::annotate::{AnnotateSnapshot, Saving};
use crate::app::focus::Focus;
use crate::app::keymap::{ANNOTATE, key_label};
use crate::reactions::annotations::{CHANNELS, Channel};

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
/// Rows of the channel timeline: one a channel and its borders.
const TIMELINE_ROWS: u16 = CHANNELS as u16 + 2;
const LIST_WIDTH: (u16, u16) = (30, 44);
const WIDE_FROM: u16 = 120;
/// Label column of the timeline: key, channel name, open onset.
const LABEL_WIDTH: usize = 27;

/// Draws the Annotate view's snapshot.
///
/// ```text
/// ┌ Annotate · session · last 8 s ────────────────┐┌ Marks ─────────────────┐
/// │ s smile          ████····                     ││  1 smile   5.0–6.0 s   │
/// │ ... one row a channel, the cursor at the right ││  ...                   │
/// └────────────────────────────────────────────────┘└────────────────────────┘
/// ┌ AU intensity ┐┌ Nod / shake energy ┐┌ Tracking confidence ┐
/// └──────────────┘└────────────────────┘└─────────────────────┘
///  cursor · playback · saved · source
/// ```
///
/// A zoomed panel takes all but the two status lines.
pub struct AnnotateView<'a> {
    pub snapshot: AnnotateSnapshot<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

impl Widget for AnnotateView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let [top, plots, status, source] = Layout::vertical([
            Constraint::Length(TIMELINE_ROWS),
            Constraint::Min(0),
            Constraint::Length(1),
            Constraint::Length(1),
        ])
        .areas(area);
        let list_width = if area.width >= WIDE_FROM { LIST_WIDTH.1 } else { LIST_WIDTH.0 };
        let [timeline, list] =
            Layout::horizontal([Constraint::Min(0), Constraint::Length(list_width)]).areas(top);
        let panels = Panels { snapshot: &self.snapshot.panels, theme: self.theme };
        let [aus, head, confidence] = Panels::reactions_row(plots);
        let areas = [Some(timeline), Some(list), aus, head, confidence];
        draw_panels(
            Some(self.focus),
            &areas,
            top.union(plots),
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.timeline(at, buf),
                1 => self.list(at, buf),
                _ => panels.draw_nth(&SessionPanel::REACTIONS, panel - 2, at, buf),
            },
        );
        Paragraph::new(self.status()).render(status, buf);
        Paragraph::new(fit(&panels.source_parts(), usize::from(source.width))).render(source, buf);
    }
}

/// The key that marks `channel`, from the key table.
fn channel_key(channel: Channel) -> String {
    ANNOTATE
        .iter()
        .find(|b| b.action == crate::app::action::Action::Mark(channel))
        .and_then(|b| b.keys.first())
        .map_or_else(|| "?".to_owned(), |&k| key_label(k))
}

impl AnnotateView<'_> {
    fn timeline(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let title = Line::from(vec![
            Span::styled(format!(" {} ", s.title), theme.title),
            Span::styled("· reactions only ", theme.dim),
        ]);
        let block = Block::bordered().border_style(theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        let strip = usize::from(inner.width).saturating_sub(LABEL_WIDTH);
        let span = &s.panels.span;
        let per_cell = (span.end - span.start) / strip.max(1) as f64;
        let selected = s.selected.and_then(|i| s.intervals.get(i));
        let lines: Vec<Line> = Channel::ALL
            .iter()
            .map(|&channel| {
                let open = s.open[channel.index()];
                let label = match open {
                    Some(onset) => format!("{:<13} from {onset:.1}", channel.name()),
                    None => channel.name().to_owned(),
                };
                let mut spans = vec![
                    Span::styled(format!("{:>2} ", channel_key(channel)), theme.key),
                    Span::styled(
                        format!("{label:<width$}", width = LABEL_WIDTH - 3),
                        if open.is_some() { theme.warning } else { theme.text },
                    ),
                ];
                spans.extend((0..strip).map(|cell| {
                    let from = span.start + cell as f64 * per_cell;
                    let to = from + per_cell;
                    let covering = s
                        .intervals
                        .iter()
                        .find(|i| i.channel == channel && i.onset_s < to && i.offset_s >= from);
                    match covering {
                        Some(i) if Some(i) == selected => Span::styled("█", theme.highlight),
                        Some(_) => Span::styled("█", theme.value),
                        None if open.is_some_and(|onset| onset < to) => {
                            Span::styled("▒", theme.warning)
                        }
                        None => Span::styled("·", theme.dim),
                    }
                }));
                Line::from(spans)
            })
            .collect();
        Paragraph::new(lines).render(inner, buf);
    }

    fn list(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let title = Span::styled(format!(" Marks · {} ", s.intervals.len()), theme.title);
        let block = Block::bordered().border_style(theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        if s.intervals.is_empty() {
            let hint = "No marks yet. A channel's key marks its onset at the cursor, again \
                        its offset.";
            Paragraph::new(Span::styled(hint, theme.dim))
                .wrap(ratatui::widgets::Wrap { trim: true })
                .render(inner, buf);
            return;
        }
        let rows = usize::from(inner.height);
        let selected = s.selected.unwrap_or_default();
        let first = (selected + 1).saturating_sub(rows);
        let lines: Vec<Line> = s
            .intervals
            .iter()
            .enumerate()
            .skip(first)
            .take(rows)
            .map(|(index, interval)| {
                let text = format!(
                    "{:>3} {:<13}{:>6.1}–{:<5.1}",
                    index + 1,
                    interval.channel.name(),
                    interval.onset_s,
                    interval.offset_s
                );
                let style = if index == selected { theme.highlight } else { theme.text };
                Line::styled(text, style)
            })
            .collect();
        Paragraph::new(lines).render(inner, buf);
    }

    fn status(&self) -> Line<'static> {
        let theme = self.theme;
        let s = &self.snapshot;
        let playback =
            if s.playing { format!("playing {}x", s.speed) } else { "paused".to_owned() };
        let mut spans = vec![
            Span::styled(format!(" cursor {:.1} / {:.1} s", s.time_s, s.end_s), theme.value),
            Span::styled(format!(" · {playback} · "), theme.dim),
        ];
        spans.push(match s.saving {
            Saving::Unchanged => Span::styled("marks as loaded", theme.dim),
            Saving::Pending => Span::styled("saving", theme.dim),
            Saving::Saved(file) => Span::styled(format!("saved to {file}"), theme.text),
            Saving::Failed(problem) => Span::styled(problem.clone(), theme.warning),
            Saving::NotStored => Span::styled("not stored: a bundled session", theme.dim),
        });
        let open = s.open.iter().filter(|o| o.is_some()).count();
        if open > 0 {
            spans.push(Span::styled(format!(" · {open} open, saved at its offset"), theme.warning));
        }
        if let Some(problem) = s.problem {
            spans.push(Span::styled(format!(" · {problem}"), theme.warning));
        }
        Line::from(spans)
    }
}
