//! The Replay view: any recorded session's playback (a Robotaxi episode or a robot
//! trajectory), its event timeline with the cursor, the reaction, mapping and belief
//! panels at the moment on screen, and a status line.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::episode::EpisodeView;
use super::fit::{Part, Rank, fit};
use super::focus::{draw_panels, mark_focus_group};
use super::panels::{Panels, SessionPanel};
use super::robotaxi::{self, object_style, object_symbol};
use super::theme::Theme;
use super::trajectory::TrajectoryView;
use crate::app::focus::Focus;
use crate::app::replay::{Mark, MarkKind, ReplaySnapshot, Replayed};
use crate::robotaxi::ObjectKind;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
/// Rows of the playback, small and large; the rest goes to the timeline and panels (at
/// 80x24 the posterior's six bars just fit).
const PLAYBACK_ROWS: (u16, u16) = (robotaxi::MIN_SIZE.1 + 2, robotaxi::LARGE_SIZE.1 + 2);
/// From this height on, the large playback and a second row of panels.
const TWO_ROWS_FROM: u16 = 40;
const TIMELINE_ROWS: u16 = 3;

/// Draws the Replay view's snapshot.
///
/// ```text
/// ┌ Robotaxi · session ──────────────────┐┌ Episode ─┐   or the robot's scene
/// └──────────────────────────────────────┘└──────────┘
/// ┌ Events · ☺ 2/5 ≡ 1/3 ■ 0/1 ────────────────────────┐
/// │──☺────≡──┃──☺───■──────☺──────────────────────────│   the cursor ┃
/// └────────────────────────────────────────────────────┘
/// ┌ AU intensity ┐┌ Head motion ┐┌ Mapping ──┐┌ Posterior ──┐   (and a second row
/// └──────────────┘└─────────────┘└───────────┘└─────────────┘    from 40 rows on)
///  source · fps · dropped · clock offset · time
/// ```
///
/// A zoomed panel, or one of the second row below 40 rows, takes all but the status.
pub struct ReplayView<'a> {
    pub snapshot: ReplaySnapshot<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

impl Widget for ReplayView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let two_rows = area.height >= TWO_ROWS_FROM;
        let playback_rows = if two_rows { PLAYBACK_ROWS.1 } else { PLAYBACK_ROWS.0 };
        let [playback, timeline, plots, status] = Layout::vertical([
            Constraint::Length(playback_rows),
            Constraint::Length(TIMELINE_ROWS),
            Constraint::Min(0),
            Constraint::Length(1),
        ])
        .areas(area);
        let [aus, head, mapping, posterior, spectrum, confidence, entropy] =
            Panels::rows(plots, two_rows);
        let areas = [
            Some(playback),
            Some(timeline),
            aus,
            head,
            mapping,
            posterior,
            spectrum,
            confidence,
            entropy,
        ];
        let panels = Panels { snapshot: &self.snapshot.panels, theme: self.theme };
        let body = playback.union(plots);
        draw_panels(
            Some(self.focus),
            &areas,
            body,
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.playback(at, buf),
                1 => self.timeline().render(at, buf),
                _ => panels.draw_nth(&SessionPanel::ALL, panel - 2, at, buf),
            },
        );
        let mut parts = panels.source_parts();
        let time = Span::styled(format!(" · {:.1} s", self.snapshot.session_s), self.theme.dim);
        parts.push(Part::one(Rank::High, time));
        Paragraph::new(fit(&parts, usize::from(status.width))).render(status, buf);
    }
}

impl ReplayView<'_> {
    fn timeline(&self) -> Timeline<'_> {
        let s = &self.snapshot;
        Timeline { marks: s.marks, index: s.index, last: s.last, theme: self.theme }
    }

    fn playback(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        match self.snapshot.shown {
            Replayed::Episode(replay) => {
                EpisodeView::replay(replay, theme).render(area, buf);
                // The field, its figures and legend are one panel: all heavy when focused.
                if self.focus.panel == 0 {
                    mark_focus_group(area, theme, buf);
                }
            }
            Replayed::Robot(playback) => {
                let snapshot = playback.snapshot();
                let playing = if snapshot.playing { "▶" } else { "❚❚" };
                let title = Line::from(vec![
                    Span::styled(" Robot sorting ", theme.title),
                    Span::styled(
                        format!(
                            "· {} · {playing} {:.1} / {:.1} s x{} · return {:+} ",
                            snapshot.title,
                            snapshot.time_s,
                            snapshot.duration_s,
                            snapshot.speed,
                            snapshot.total
                        ),
                        theme.dim,
                    ),
                ]);
                let block = Block::bordered().border_style(theme.border).title(title);
                let inner = block.inner(area);
                block.render(area, buf);
                TrajectoryView { snapshot, focus: None, theme }.render_scene(inner, buf);
            }
        }
    }
}

/// A strip of a playback's events across its whole length, the cursor marked.
pub struct Timeline<'a> {
    pub marks: &'a [Mark],
    pub index: usize,
    pub last: usize,
    pub theme: &'a Theme,
}

impl Timeline<'_> {
    fn look(&self, kind: MarkKind) -> (char, Style) {
        let theme = self.theme;
        let by_sign = |reward: i32| match reward {
            r if r > 0 => theme.positive,
            r if r < 0 => theme.negative,
            _ => theme.text,
        };
        match kind {
            MarkKind::Pickup { object, .. } => (object_symbol(object), object_style(theme, object)),
            MarkKind::Grasp => ('▲', theme.text),
            MarkKind::Release { reward, .. } => ('▼', by_sign(reward)),
            MarkKind::PlanChange => ('↺', theme.value),
        }
    }

    /// The title: per object, pickups by now of all; for a robot, the legend.
    fn title(&self) -> Line<'static> {
        let theme = self.theme;
        let by_now = self.marks.iter().filter(|m| m.index <= self.index).count();
        let mut spans = vec![Span::styled(" Events ", theme.title)];
        let pickups = |object: ObjectKind, marks: &mut dyn Iterator<Item = &Mark>| {
            marks
                .filter(|m| matches!(m.kind, MarkKind::Pickup { object: o, .. } if o == object))
                .count()
        };
        if self.marks.iter().any(|m| matches!(m.kind, MarkKind::Pickup { .. })) {
            for object in ObjectKind::ALL {
                let total = pickups(object, &mut self.marks.iter());
                let done =
                    pickups(object, &mut self.marks.iter().filter(|m| m.index <= self.index));
                spans.push(Span::styled(
                    object_symbol(object).to_string(),
                    object_style(theme, object),
                ));
                spans.push(Span::styled(format!(" {done}/{total} "), theme.text));
            }
        } else {
            spans.push(Span::styled("▲ grasp ▼ release ↺ plan change ", theme.dim));
        }
        spans.push(Span::styled(format!("· {by_now}/{} by now ", self.marks.len()), theme.dim));
        Line::from(spans)
    }
}

impl Widget for Timeline<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let block = Block::bordered().border_style(self.theme.border).title(self.title());
        let inner = block.inner(area);
        block.render(area, buf);
        if inner.width == 0 || inner.height == 0 {
            return;
        }
        let span = usize::from(inner.width - 1);
        let column =
            |index: usize| inner.x + (index.min(self.last) * span / self.last.max(1)) as u16;
        let y = inner.y;
        for x in inner.left()..inner.right() {
            buf[(x, y)].set_char('─').set_style(self.theme.dim);
        }
        for mark in self.marks {
            let (symbol, style) = self.look(mark.kind);
            buf[(column(mark.index), y)].set_char(symbol).set_style(style);
        }
        let cursor = &mut buf[(column(self.index), y)];
        if cursor.symbol() == "─" {
            cursor.set_char('┃');
        }
        cursor.set_style(self.theme.highlight);
    }
}
