//! The Observe view: the two playbacks side by side, the reaction plots, and what the
//! mapping and the belief make of the events, with a status line.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::fit::{Part, Rank, fit};
use super::focus::draw_panels;
use super::panels::{Panels, SessionPanel};
use super::robotaxi::{self, FieldWidget};
use super::theme::Theme;
use super::trajectory::TrajectoryView;
use crate::app::focus::Focus;
use crate::app::observe::ObserveSnapshot;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
/// From this height on, a second row of panels (spectrum, confidence, entropy).
const TWO_ROWS_FROM: u16 = 40;

/// Draws the Observe view's snapshot.
///
/// ```text
/// ┌ Robotaxi · session ─┐┌ Robot sorting · trajectory ───────────────┐
/// │ the field, scaled   ││ from above          from the side         │
/// └─────────────────────┘└───────────────────────────────────────────┘
/// ┌ AU intensity ┐┌ Head motion ┐┌ Mapping ──┐┌ Posterior ──┐
/// └──────────────┘└─────────────┘└───────────┘└─────────────┘
/// ┌ Head spectrum ┐┌ Tracking confidence ┐┌ Entropy ────────┐   (40 rows and more)
/// └───────────────┘└─────────────────────┘└─────────────────┘
///  source · fps · dropped · clock offset · time · return
/// ```
///
/// A zoomed panel, or one of the second row below 40 rows, takes all but the status.
pub struct ObserveView<'a> {
    pub snapshot: ObserveSnapshot<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

impl Widget for ObserveView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let two_rows = area.height >= TWO_ROWS_FROM;
        let scale = field_scale(area);
        let (width, height) = robotaxi::MIN_SIZE;
        let [playbacks, plots, status] = Layout::vertical([
            Constraint::Length(height * scale + 2),
            Constraint::Min(0),
            Constraint::Length(1),
        ])
        .areas(area);
        // A field drawn larger than its smallest shares the row with the robot.
        let taxi_width =
            if scale > 1 { Constraint::Fill(1) } else { Constraint::Length(width + 4) };
        let [taxi, robot] = Layout::horizontal([taxi_width, Constraint::Fill(1)]).areas(playbacks);
        let [aus, head, mapping, posterior, spectrum, confidence, entropy] =
            Panels::rows(plots, two_rows);
        let areas =
            [Some(taxi), Some(robot), aus, head, mapping, posterior, spectrum, confidence, entropy];
        let panels = self.panels();
        draw_panels(
            Some(self.focus),
            &areas,
            playbacks.union(plots),
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.taxi(at, buf),
                1 => self.robot(at, buf),
                _ => panels.draw_nth(&SessionPanel::ALL, panel - 2, at, buf),
            },
        );
        self.status(status, buf);
    }
}

/// How many times its smallest the field is drawn: as large as half the width and three
/// fifths of the height allow (the plots keep the rest), once at least.
fn field_scale(area: Rect) -> u16 {
    let rows = (area.height.saturating_sub(1) * 3 / 5).saturating_sub(2);
    robotaxi::scale_within((area.width / 2).saturating_sub(4), rows)
}

impl ObserveView<'_> {
    fn panels(&self) -> Panels<'_> {
        Panels { snapshot: &self.snapshot.panels, theme: self.theme }
    }

    fn taxi(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let title = Line::from(vec![
            Span::styled(" Robotaxi ", theme.title),
            Span::styled(format!("· {} · step {}/{} ", s.title, s.step, s.last), theme.dim),
        ]);
        let block = Block::bordered().border_style(theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        FieldWidget { field: s.field, theme, mask: None }.render(inner, buf);
    }

    fn robot(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let title = Line::from(vec![
            Span::styled(" Robot sorting ", theme.title),
            Span::styled(format!("· {} ", s.robot.title), theme.dim),
        ]);
        let block = Block::bordered().border_style(theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        let view = TrajectoryView { snapshot: s.robot.clone(), focus: None, theme };
        view.render_scene(inner, buf);
    }

    /// The source's status, then the clock, play state, speed and return (kept first).
    fn status(&self, area: Rect, buf: &mut Buffer) {
        let s = &self.snapshot;
        let playing = if s.playing { "▶" } else { "❚❚" };
        let mut parts = self.panels().source_parts();
        let text = format!(" · {playing} {:.1} s x{} · return {:+}", s.session_s, s.speed, s.total);
        parts.push(Part::one(Rank::High, Span::styled(text, self.theme.dim)));
        Paragraph::new(fit(&parts, usize::from(area.width))).render(area, buf);
    }
}
