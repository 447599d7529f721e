//! The reports' figures as SVG text (plotters' SVG backend: no fonts or system libraries
//! needed; text is left to the SVG viewer).

use plotters::prelude::*;

use super::ExperimentError;

const SIZE: (u32, u32) = (720, 420);

/// The palette of line figures, one colour per series in turn.
const COLOURS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// A line of a figure.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// One bar per label, in the order given, on a y axis from `y_range.0` to `y_range.1`.
pub fn bars(
    title: &str,
    y_label: &str,
    labels: &[String],
    values: &[f64],
    y_range: (f64, f64),
) -> Result<String, ExperimentError> {
    let mut svg = String::new();
    draw(title, &mut svg, |root| {
        let mut chart = framed(root, title)
            .build_cartesian_2d((0..labels.len().max(1)).into_segmented(), y_range.0..y_range.1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(labels.len().clamp(1, 40))
            .x_label_formatter(&|segment| match segment {
                SegmentValue::CenterOf(index) => labels.get(*index).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .y_desc(y_label)
            .draw()?;
        chart.draw_series(values.iter().enumerate().map(|(i, &value)| {
            let mut bar = Rectangle::new(
                [(SegmentValue::Exact(i), 0.0), (SegmentValue::Exact(i + 1), value)],
                COLOURS[0].filled(),
            );
            bar.set_margin(0, 0, 6, 6);
            bar
        }))?;
        Ok(())
    })?;
    Ok(svg)
}

/// Lines over a shared x axis, with a legend of their names.
pub fn lines(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<String, ExperimentError> {
    let points = || series.iter().flat_map(|s| s.points.iter().copied());
    let (x_max, y_min, y_max) = points()
        .fold((1.0_f64, 0.0_f64, 0.0_f64), |(x, lo, hi), (px, py)| {
            (x.max(px), lo.min(py), hi.max(py))
        });
    let pad = ((y_max - y_min) * 0.05).max(0.05);
    let mut svg = String::new();
    draw(title, &mut svg, |root| {
        let mut chart =
            framed(root, title).build_cartesian_2d(0.0..x_max, (y_min - pad)..(y_max + pad))?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        for (index, line) in series.iter().enumerate() {
            let colour = COLOURS[index % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(line.points.iter().copied(), colour.stroke_width(2)))?
                .label(line.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
        if series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    })?;
    Ok(svg)
}

/// Labelled points, each drawn as a dot with its label beside it.
pub fn labelled_points(
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[(String, f64, f64)],
) -> Result<String, ExperimentError> {
    let span = |values: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) =
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if lo.is_finite() {
            let pad = ((hi - lo) * 0.1).max(0.05);
            (lo - pad, hi + pad)
        } else {
            (0.0, 1.0)
        }
    };
    let x_range = span(&mut points.iter().map(|p| p.1));
    let y_range = span(&mut points.iter().map(|p| p.2));
    let mut svg = String::new();
    draw(title, &mut svg, |root| {
        let mut chart =
            framed(root, title).build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        chart.draw_series(points.iter().map(|(label, x, y)| {
            EmptyElement::at((*x, *y))
                + Circle::new((0, 0), 4, COLOURS[0].filled())
                + Text::new(label.clone(), (6, -6), ("sans-serif", 12))
        }))?;
        Ok(())
    })?;
    Ok(svg)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Every figure's caption, margin and axis-label room.
fn framed<'a, 'b>(root: &'a Area<'b>, title: &str) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50);
    builder
}
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn draw(
    title: &str,
    svg: &mut String,
    body: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<(), ExperimentError> {
    let failed = |error: &dyn std::fmt::Display| ExperimentError::Figure {
        title: title.to_owned(),
        message: error.to_string(),
    };
    let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| failed(&e))?;
    body(&root).map_err(|e| failed(&e))?;
    root.present().map_err(|e| failed(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bars_and_lines_are_svg_with_their_labels() {
        let labels = vec!["s01".to_owned(), "s02".to_owned()];
        let svg = bars("tau per subject", "tau", &labels, &[0.5, -1.0 / 3.0], (-1.0, 1.0)).unwrap();
        assert!(svg.starts_with("<svg"), "{svg}");
        assert!(svg.contains("tau per subject") && svg.contains("s02"), "{svg}");
        assert_eq!(svg.matches("<rect").count(), 3, "background and two bars");
        let series = [
            Series { name: "uniform".to_owned(), points: vec![(0.0, 0.0), (1.0, 0.5)] },
            Series { name: "P(worst) = 0.9".to_owned(), points: vec![(0.0, -1.0), (1.0, 1.0)] },
        ];
        let svg = lines("tau against events", "events", "tau", &series).unwrap();
        assert!(svg.contains("P(worst) = 0.9") && svg.contains("events"));
    }

    #[test]
    fn labelled_points_draw_one_dot_and_label_each() {
        let points =
            [("recycle-can".to_owned(), 2.0, 0.6), ("drop-beside-bin".to_owned(), 0.0, 0.4)];
        let svg = labelled_points("score against return", "return", "score", &points).unwrap();
        assert_eq!(svg.matches("<circle").count(), 2, "{svg}");
        assert!(svg.contains("recycle-can") && svg.contains("drop-beside-bin"), "{svg}");
    }

    #[test]
    fn empty_figures_still_draw() {
        assert!(bars("none", "tau", &[], &[], (-1.0, 1.0)).unwrap().starts_with("<svg"));
        assert!(lines("none", "x", "y", &[]).unwrap().starts_with("<svg"));
        assert!(labelled_points("none", "x", "y", &[]).unwrap().starts_with("<svg"));
    }
}
