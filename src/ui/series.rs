//! Reusable panels: a time series (feature plots, loss curves, entropy) and labelled
//! bars (class probabilities, the posterior), each drawing into any area.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Widget};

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
    pub series: Vec<Series<'a>>,
    pub x_bounds: [f64; 2],
    pub y_bounds: [f64; 2],
    pub theme: &'a Theme,
}

impl Widget for TimeSeries<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        // The title names the lines in their own styles (a legend box would hide data).
        let mut title = vec![Span::styled(format!(" {} ", self.title), theme.title)];
        if self.series.len() > 1 {
            for series in &self.series {
                title.push(Span::styled(format!("{} ", series.name), series.style));
            }
        }
        let block = Block::bordered().border_style(theme.border).title(Line::from(title));
        let datasets = self
            .series
            .iter()
            .map(|series| {
                Dataset::default()
                    .name(series.name)
                    .marker(Marker::Braille)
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
    pub bars: Vec<Bar>,
    pub theme: &'a Theme,
}

impl Widget for Bars<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let block = Block::bordered()
            .border_style(theme.border)
            .title(Span::styled(format!(" {} ", self.title), theme.title));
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
                series,
                x_bounds: [0.0, 1.0],
                y_bounds: [0.0, 2.0],
                theme: &theme,
            };
            render_to_text(plot, width, height);
            let bars =
                vec![Bar { label: "x".into(), value: 0.5, style: theme.value, marked: true }];
            render_to_text(Bars { title: "b", bars, theme: &theme }, width, height);
        }
    }

    #[test]
    fn a_bar_is_as_long_as_its_value() {
        let theme = Theme::default_for(ColorMode::None);
        let bars = vec![
            Bar { label: "a".into(), value: 0.25, style: theme.value, marked: false },
            Bar { label: "b".into(), value: 1.0, style: theme.value, marked: true },
        ];
        let text = render_to_text(Bars { title: "b", bars, theme: &theme }, 30, 4);
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows[1].matches('█').count(), 5, "{text}");
        assert_eq!(rows[2].matches('█').count(), 19, "the inner width less label and value");
        assert!(rows[2].contains("1.00 ◀") && !rows[1].contains('◀'), "{text}");
    }
}
