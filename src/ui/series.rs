//! Reusable panels: a time series (feature plots, loss curves, entropy) and labelled
//! bars (class probabilities, the posterior), each drawing into any area.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Widget};

use super::fit::{Part, Rank, fit};
use super::theme::Theme;

/// One line of a time series.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: &'a [(f64, f64)],
    pub style: Style,
}

/// Lines over a shared time axis, in a titled box; the value range is fixed so that
/// the plot does not jump as data scroll by.
pub struct TimeSeries<'a> {
    pub title: &'a str,
    /// What the title says after the lines' names (see [`panel_block`]).
    pub notes: Vec<Part<'a>>,
    pub series: Vec<Series<'a>>,
    pub x_bounds: [f64; 2],
    pub y_bounds: [f64; 2],
    pub theme: &'a Theme,
}

/// The markers that tell lines apart where colours cannot (no colour, or a theme that
/// draws every line in one colour), with the symbol the title shows for each.
const DISTINCT_MARKERS: [(Marker, &str); 3] =
    [(Marker::Braille, "⠒"), (Marker::Dot, "•"), (Marker::Block, "█")];

impl TimeSeries<'_> {
    /// Whether every line has one colour (none, or the theme's only one), so that only
    /// their markers can tell them apart.
    fn colours_alike(&self) -> bool {
        let mut colours = self.series.iter().map(|series| series.style.fg);
        let first = colours.next();
        self.series.len() > 1 && colours.all(|colour| Some(colour) == first)
    }
}

impl Widget for TimeSeries<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let by_marker = self.colours_alike();
        let marker = |index: usize| {
            if by_marker {
                DISTINCT_MARKERS[index % DISTINCT_MARKERS.len()]
            } else {
                (Marker::Braille, "")
            }
        };
        // The title names the lines in their own styles (a legend box would hide data),
        // each after its marker's symbol when the markers tell them apart.
        let mut notes = Vec::new();
        if self.series.len() > 1 {
            for (index, series) in self.series.iter().enumerate() {
                let (_, symbol) = marker(index);
                let name = format!(" {symbol}{}", series.name);
                notes.push(Part::one(Rank::High, Span::styled(name, series.style)));
            }
        }
        notes.extend(self.notes.iter().cloned());
        let block = panel_block(self.title, notes, area.width, theme);
        let datasets = self
            .series
            .iter()
            .enumerate()
            .map(|(index, series)| {
                Dataset::default()
                    .name(series.name)
                    .marker(marker(index).0)
                    .graph_type(GraphType::Line)
                    .style(series.style)
                    .data(series.points)
            })
            .collect();
        let [low, high] = self.y_bounds;
        let labels = [format!("{low:.1}"), format!("{high:.1}")];
        Chart::new(datasets)
            .block(block)
            .legend_position(None)
            .x_axis(Axis::default().bounds(self.x_bounds))
            .y_axis(
                Axis::default()
                    .bounds(self.y_bounds)
                    .labels(labels.map(|l| Span::styled(l, theme.dim))),
            )
            .render(area, buf);
    }
}

/// One labelled bar with its value.
pub struct Bar {
    pub label: String,
    /// In `0..=1`.
    pub value: f64,
    pub style: Style,
    /// Drawn with a marker (the MAP ranking, the most probable class).
    pub marked: bool,
}

/// Horizontal bars, one a row: label, bar, value.
pub struct Bars<'a> {
    pub title: &'a str,
    /// What the title says after the name (see [`panel_block`]).
    pub notes: Vec<Part<'a>>,
    pub bars: Vec<Bar>,
    pub theme: &'a Theme,
}

impl Widget for Bars<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let block = panel_block(self.title, self.notes, area.width, theme);
        let inner = block.inner(area);
        block.render(area, buf);
        let label_width = self.bars.iter().map(|b| b.label.chars().count()).max().unwrap_or(0);
        // label, a space, the bar, " 0.00", the marker
        let bar_width = usize::from(inner.width).saturating_sub(label_width + 8);
        let lines: Vec<Line> = self
            .bars
            .iter()
            .map(|bar| {
                let filled = (bar.value.clamp(0.0, 1.0) * bar_width as f64).round() as usize;
                let marker = if bar.marked { " ◀" } else { "  " };
                let label_style = if bar.marked { theme.posterior_map } else { theme.text };
                Line::from(vec![
                    Span::styled(format!("{:<label_width$} ", bar.label), label_style),
                    Span::styled("█".repeat(filled), bar.style),
                    Span::styled("·".repeat(bar_width - filled), theme.dim),
                    Span::styled(format!(" {:.2}", bar.value), theme.value),
                    Span::styled(marker, theme.posterior_map),
                ])
            })
            .collect();
        Paragraph::new(lines).render(inner, buf);
    }
}

/// A panel's box `width` columns wide: its title on the top border followed by its
/// notes when they all fit there; else the title alone on top (cut with `…` if it must)
/// and the notes on the bottom border, as many as fit by rank.
pub fn panel_block<'a>(title: &str, notes: Vec<Part<'a>>, width: u16, theme: &Theme) -> Block<'a> {
    let room = usize::from(width.saturating_sub(2));
    let name = Part::one(Rank::High, Span::styled(format!(" {title}"), theme.title)).cuttable();
    let mut top = vec![name];
    let all = notes.iter().chain(&top).map(|p| Line::from(p.spans.clone()).width()).sum::<usize>();
    let block = Block::bordered().border_style(theme.border);
    if all < room {
        top.extend(notes);
        top.push(Part::one(Rank::High, Span::raw(" ")));
        return block.title(fit(&top, room));
    }
    top.push(Part::one(Rank::Low, Span::raw(" ")));
    let block = block.title(fit(&top, room));
    let mut bottom = fit(&notes, room.saturating_sub(2));
    // The notes begin with their separator from what went before: on a border of their
    // own, the first one's goes.
    if let Some(first) = bottom.spans.first_mut() {
        let text = first.content.trim_start_matches([' ', '·']).to_owned();
        first.content = text.into();
    }
    if bottom.width() == 0 {
        return block;
    }
    bottom.spans.insert(0, Span::raw(" "));
    bottom.spans.push(Span::raw(" "));
    block.title_bottom(bottom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ui::render_to_text;
    use crate::ui::theme::ColorMode;

    #[test]
    fn panels_draw_into_tiny_areas() {
        let theme = Theme::default_for(ColorMode::None);
        let points = [(0.0, 1.0), (1.0, 2.0)];
        for (width, height) in [(0, 0), (1, 1), (3, 2), (12, 4)] {
            let series = vec![Series { name: "a", points: &points, style: theme.plot_a }];
            let plot = TimeSeries {
                title: "t",
                notes: Vec::new(),
                series,
                x_bounds: [0.0, 1.0],
                y_bounds: [0.0, 2.0],
                theme: &theme,
            };
            render_to_text(plot, width, height);
            let bars =
                vec![Bar { label: "x".into(), value: 0.5, style: theme.value, marked: true }];
            render_to_text(
                Bars { title: "b", notes: Vec::new(), bars, theme: &theme },
                width,
                height,
            );
        }
    }

    #[test]
    fn lines_of_one_colour_are_told_apart_by_their_markers() {
        let rising = [(0.0, 0.0), (1.0, 2.0)];
        let falling = [(0.0, 2.0), (1.0, 0.0)];
        let draw = |theme: &Theme| {
            let series = vec![
                Series { name: "up", points: &rising, style: theme.plot_a },
                Series { name: "down", points: &falling, style: theme.plot_b },
            ];
            let plot = TimeSeries {
                title: "t",
                notes: Vec::new(),
                series,
                x_bounds: [0.0, 1.0],
                y_bounds: [0.0, 2.0],
                theme,
            };
            render_to_text(plot, 30, 8)
        };
        let plain = draw(&Theme::default_for(ColorMode::None));
        assert!(plain.contains("⠒up") && plain.contains("•down"), "{plain}");
        assert!(plain.contains('•'.to_string().repeat(2).as_str()), "the second line in dots");
        let high_contrast = Theme::load(Some("high-contrast"), ColorMode::TrueColor).unwrap();
        assert!(draw(&high_contrast).contains("•down"), "one colour for every line");
        let coloured = draw(&Theme::default_for(ColorMode::TrueColor));
        assert!(coloured.contains(" up down") && !coloured.contains('•'), "{coloured}");
    }

    #[test]
    fn a_bar_is_as_long_as_its_value() {
        let theme = Theme::default_for(ColorMode::None);
        let bars = vec![
            Bar { label: "a".into(), value: 0.25, style: theme.value, marked: false },
            Bar { label: "b".into(), value: 1.0, style: theme.value, marked: true },
        ];
        let text =
            render_to_text(Bars { title: "b", notes: Vec::new(), bars, theme: &theme }, 30, 4);
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows[1].matches('█').count(), 5, "{text}");
        assert_eq!(rows[2].matches('█').count(), 19, "the inner width less label and value");
        assert!(rows[2].contains("1.00 ◀") && !rows[1].contains('◀'), "{text}");
    }
}
