//! The robot-trajectory view: the arm and the table from above and from the side, the
//! trajectory's figures below.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Context, Line as Segment, Rectangle};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::TooSmall;
use super::focus::draw_panels;
use super::theme::Theme;
use crate::app::focus::Focus;
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::trajectory_snapshot::TrajectorySnapshot;
use crate::sorting::arm::Vec3;
use crate::sorting::table::{ObjectKind, Table};
use crate::sorting::trajectory::Placement;

/// The smallest terminal the view works in.
pub const MIN_SIZE: (u16, u16) = (60, 16);
const FIGURES_HEIGHT: u16 = 5;

/// Draws a trajectory snapshot with the keys of the view showing it.
///
/// ```text
/// ┌ Robot sorting · title ─────────────────────────────────┐
/// │┌ From above ──────────────┐┌ From the side ───────────┐│
/// ││  arm, objects, bin       ││  arm, objects, bin       ││
/// │└──────────────────────────┘└──────────────────────────┘│
/// │ time, playback, return / segment, holding / legend     │
/// └────────────────────────────────────────────────────────┘
/// ```
pub struct TrajectoryView<'a> {
    pub snapshot: TrajectorySnapshot<'a>,
    /// The focus over the two projections and the figures, in a view that has one (a
    /// zoomed panel takes the whole frame).
    pub focus: Option<Focus>,
    pub theme: &'a Theme,
}

impl<'a> TrajectoryView<'a> {
    /// The view of a playback.
    pub fn playback(state: &'a TrajectoryPlayback, theme: &'a Theme) -> Self {
        Self { snapshot: state.snapshot(), focus: None, theme }
    }
}

impl Widget for TrajectoryView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            TooSmall { needed: MIN_SIZE, theme: self.theme }.render(area, buf);
            return;
        }
        let title = Line::from(vec![
            Span::styled(" Robot sorting ", self.theme.title),
            Span::styled(format!("· {} ", self.snapshot.title), self.theme.dim),
        ]);
        let block = Block::bordered().border_style(self.theme.border).title(title);
        let inner = block.inner(area);
        block.render(area, buf);
        let [views, figures] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(FIGURES_HEIGHT)]).areas(inner);
        let [above, side] = Self::halves(views);
        let areas = [Some(above), Some(side), Some(figures)];
        draw_panels(self.focus, &areas, inner, self.theme, buf, |panel, at, buf| match panel {
            0 => self.projection(Projection::Above, at, buf),
            1 => self.projection(Projection::Side, at, buf),
            _ => self.figures(at, buf),
        });
    }
}

/// How the 3-D scene is flattened.
#[derive(Debug, Clone, Copy)]
enum Projection {
    /// Looking down, the robot's forward (x) up the screen, its left (y) to the left.
    Above,
    /// Looking from the robot's right: forward to the right, up (z) up.
    Side,
}

impl Projection {
    fn title(self) -> &'static str {
        match self {
            Self::Above => " From above ",
            Self::Side => " From the side ",
        }
    }

    fn flat(self, p: Vec3) -> (f64, f64) {
        match self {
            Self::Above => (-p[1], p[0]),
            Self::Side => (p[0], p[2]),
        }
    }

    fn bounds(self) -> ([f64; 2], [f64; 2]) {
        match self {
            Self::Above => ([-0.75, 0.75], [-0.15, 0.85]),
            Self::Side => ([-0.15, 0.85], [-0.02, 1.0]),
        }
    }
}

/// A style's colour for canvas strokes (none: the terminal's default).
fn stroke(style: Style) -> Color {
    style.fg.unwrap_or(Color::Reset)
}

fn object_style(theme: &Theme, kind: ObjectKind) -> Style {
    match kind {
        ObjectKind::Can => theme.positive,
        ObjectKind::Other => theme.negative,
    }
}

impl TrajectoryView<'_> {
    /// The arm and the table from above and from the side, halves of `area`.
    pub fn render_scene(&self, area: Rect, buf: &mut Buffer) {
        let [above, side] = Self::halves(area);
        self.projection(Projection::Above, above, buf);
        self.projection(Projection::Side, side, buf);
    }

    fn halves(area: Rect) -> [Rect; 2] {
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area)
    }

    fn projection(&self, projection: Projection, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let snapshot = &self.snapshot;
        let (x_bounds, y_bounds) = projection.bounds();
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(projection.title(), theme.title));
        Canvas::default()
            .block(block)
            .marker(Marker::Braille)
            .x_bounds(x_bounds)
            .y_bounds(y_bounds)
            .paint(|ctx| {
                draw_table(ctx, projection, snapshot.table, theme);
                draw_arm(ctx, projection, &snapshot.pose.points, theme);
                for (index, (id, position, placement)) in snapshot.scene.iter().enumerate() {
                    let Some(object) = snapshot.table.object(id) else { continue };
                    let (x, y) = projection.flat(*position);
                    let mut style = object_style(theme, object.kind);
                    if *placement == Placement::InBin {
                        style = style.patch(theme.dim);
                    }
                    ctx.print(x, y, Span::styled(format!("{}", index + 1), style));
                }
            })
            .render(area, buf);
    }

    fn figures(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = &self.snapshot;
        let label =
            |id: &str| s.table.object(id).map_or_else(|| id.to_owned(), |o| o.label.clone());
        let status = if s.playing { "▶ playing" } else { "❚❚ paused" };
        let total_style = match s.total {
            t if t > 0 => theme.positive,
            t if t < 0 => theme.negative,
            _ => theme.value,
        };
        let timing = Line::from(vec![
            Span::styled(" time ", theme.dim),
            Span::styled(format!("{:.2} / {:.2} s", s.time_s, s.duration_s), theme.value),
            Span::styled("   return ", theme.dim),
            Span::styled(format!("{:+}", s.total), total_style),
            Span::styled(format!("   {status} at {}x", s.speed), theme.text),
        ]);
        let target = s.sample.target.as_deref().map_or_else(String::new, |t| {
            if t == "bin" { " → the bin".to_owned() } else { format!(" → {}", label(t)) }
        });
        let (track, track_style) = if s.sample.on_track {
            ("on track", theme.positive)
        } else {
            ("off track", theme.negative)
        };
        let held = s.sample.attached.as_deref().map_or_else(|| "nothing".to_owned(), label);
        let segment = Line::from(vec![
            Span::styled(" now ", theme.dim),
            Span::styled(format!("{}{target}", s.sample.segment.name()), theme.value),
            Span::styled(" (", theme.dim),
            Span::styled(track, track_style),
            Span::styled(")   holding ", theme.dim),
            Span::styled(held, theme.text),
        ]);
        let mut legend = vec![Span::raw(" ")];
        for (index, object) in s.table.objects.iter().enumerate() {
            legend.push(Span::styled(format!("{}", index + 1), object_style(theme, object.kind)));
            legend.push(Span::styled(
                format!(" {} {:+}  ", object.label, object.kind.binned_reward()),
                theme.text,
            ));
        }
        legend.push(Span::styled("▭ bin", theme.key));
        let block = Block::bordered().border_style(theme.border);
        Paragraph::new(vec![timing, segment, Line::from(legend)]).block(block).render(area, buf);
    }
}

/// The robot's base, drawn as a square this wide (metres).
const BASE: f64 = 0.12;

fn draw_table(ctx: &mut Context, projection: Projection, table: &Table, theme: &Theme) {
    let base_height = match projection {
        Projection::Above => BASE,
        Projection::Side => 0.05,
    };
    let (base_x, _) = projection.flat([-BASE / 2.0, BASE / 2.0, 0.0]);
    let base_y = if let Projection::Above = projection { -BASE / 2.0 } else { 0.0 };
    ctx.draw(&Rectangle {
        x: base_x,
        y: base_y,
        width: BASE,
        height: base_height,
        color: stroke(theme.dim),
    });
    let bin = &table.bin;
    let corner = match projection {
        Projection::Above => [bin.x - bin.depth / 2.0, bin.y + bin.width / 2.0, 0.0],
        Projection::Side => [bin.x - bin.depth / 2.0, 0.0, 0.0],
    };
    let (x, y) = projection.flat(corner);
    let (width, height) = match projection {
        Projection::Above => (bin.width, bin.depth),
        Projection::Side => (bin.depth, bin.height),
    };
    ctx.draw(&Rectangle { x, y, width, height, color: stroke(theme.key) });
    if let Projection::Side = projection {
        let (x_bounds, _) = projection.bounds();
        ctx.draw(&Segment {
            x1: x_bounds[0],
            y1: 0.0,
            x2: x_bounds[1],
            y2: 0.0,
            color: stroke(theme.border),
        });
    }
}

fn draw_arm(ctx: &mut Context, projection: Projection, points: &[Vec3], theme: &Theme) {
    for pair in points.windows(2) {
        let (x1, y1) = projection.flat(pair[0]);
        let (x2, y2) = projection.flat(pair[1]);
        ctx.draw(&Segment { x1, y1, x2, y2, color: stroke(theme.title) });
    }
}
