//! The panels of a recorded session beside its playback (Observe, Replay): reaction
//! plots, the mapping's class probabilities for the latest event, the posterior over
//! the six rankings and its entropy.

use std::ops::Range;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Span;
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::fit::{Part, Rank};
use super::robotaxi::object_symbol;
use super::series::{Bar, Bars, Series, TimeSeries};
use super::theme::Theme;
use crate::app::observe::PanelsSnapshot;
use crate::inference::{RANKING_COUNT, UpdateRule};
use crate::reactions::trace::{PLOT_SPAN_S, Points};
use crate::report::counted;
use crate::robotaxi::ObjectKind;
use crate::robotaxi::planner::RewardMapping;

/// The reward classes the mapping tells apart, in its output order.
const CLASSES: [&str; 3] = ["-5", "-1", "+6"];

/// A recorded session's panels, in the order of the views' panel lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionPanel {
    Aus,
    Head,
    Mapping,
    Posterior,
    Spectrum,
    Confidence,
    Entropy,
}

impl SessionPanel {
    /// Every panel, the first row's four before the second row's three.
    pub const ALL: [Self; 7] = [
        Self::Aus,
        Self::Head,
        Self::Mapping,
        Self::Posterior,
        Self::Spectrum,
        Self::Confidence,
        Self::Entropy,
    ];
    /// The reaction stream alone: what a proxy test and the annotator show, the mapping
    /// and the belief left out.
    pub const REACTIONS: [Self; 3] = [Self::Aus, Self::Head, Self::Confidence];
}

/// The panels at one moment, drawn in one or two rows.
///
/// ```text
/// ┌ AU intensity ┐┌ Head motion ┐┌ Mapping ──┐┌ Posterior ──┐   first row
/// ┌ Head spectrum ┐┌ Tracking confidence ┐┌ Entropy ────────┐   second row
/// ```
pub struct Panels<'a> {
    pub snapshot: &'a PanelsSnapshot<'a>,
    pub theme: &'a Theme,
}

impl Panels<'_> {
    /// Where [`SessionPanel::ALL`] go: the first row, and below it the second when `two`
    /// holds (else its panels are not laid out).
    pub fn rows(area: Rect, two: bool) -> [Option<Rect>; 7] {
        let [first, second] = if two {
            Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(area)
        } else {
            [area, Rect::default()]
        };
        let [aus, head, mapping, posterior] =
            Layout::horizontal([Constraint::Fill(1); 4]).areas(first);
        let [spectrum, confidence, entropy] =
            Layout::horizontal([Constraint::Fill(1); 3]).areas(second);
        let second = |area| Some(area).filter(|_| two);
        [
            Some(aus),
            Some(head),
            Some(mapping),
            Some(posterior),
            second(spectrum),
            second(confidence),
            second(entropy),
        ]
    }

    /// Where [`SessionPanel::REACTIONS`] go: side by side.
    pub fn reactions_row(area: Rect) -> [Option<Rect>; 3] {
        Layout::horizontal([Constraint::Fill(1); 3]).areas::<3>(area).map(Some)
    }

    /// Draws the panel at `index` of `panels` (if there is one) into `area`.
    pub fn draw_nth(&self, panels: &[SessionPanel], index: usize, area: Rect, buf: &mut Buffer) {
        if let Some(&panel) = panels.get(index) {
            self.draw(panel, area, buf);
        }
    }

    /// Draws one panel into `area`.
    pub fn draw(&self, panel: SessionPanel, area: Rect, buf: &mut Buffer) {
        match panel {
            SessionPanel::Aus => self.au_plot(area, buf),
            SessionPanel::Head => self.head_plot(area, buf),
            SessionPanel::Mapping => self.mapping(area, buf),
            SessionPanel::Posterior => self.posterior(area, buf),
            SessionPanel::Spectrum => self.spectrum(area, buf),
            SessionPanel::Confidence => self.confidence_plot(area, buf),
            SessionPanel::Entropy => self.entropy(area, buf),
        }
    }

    fn au_plot(&self, area: Rect, buf: &mut Buffer) {
        let s = self.snapshot;
        au_plot(&s.aus, &s.span, self.theme).render(area, buf);
    }

    fn head_plot(&self, area: Rect, buf: &mut Buffer) {
        let s = self.snapshot;
        head_plot(&s.energy, &s.span, self.theme).render(area, buf);
    }

    fn confidence_plot(&self, area: Rect, buf: &mut Buffer) {
        let s = self.snapshot;
        let series =
            vec![Series { name: "confidence", points: &s.confidence, style: self.theme.plot_c }];
        TimeSeries {
            title: "Tracking confidence",
            notes: Vec::new(),
            series,
            x_bounds: [s.span.start, s.span.end],
            y_bounds: [0.0, 1.0],
            theme: self.theme,
        }
        .render(area, buf);
    }

    fn spectrum(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = self.snapshot;
        let (nod, shake): (Points, Points) =
            s.spectrum.as_ref().map_or_else(Default::default, |spectrum| {
                let points = |values: &[f64]| -> Points {
                    values.iter().enumerate().skip(1).map(|(k, &v)| (k as f64, v)).collect()
                };
                (points(&spectrum.nod), points(&spectrum.shake))
            });
        let bins = nod.len().max(1) as f64;
        let low = nod.iter().chain(&shake).map(|p| p.1).fold(-0.1, f64::min);
        let high = nod.iter().chain(&shake).map(|p| p.1).fold(0.1, f64::max);
        let series = vec![
            Series { name: "nod", points: &nod, style: theme.plot_a },
            Series { name: "shake", points: &shake, style: theme.plot_b },
        ];
        TimeSeries {
            title: "Head-motion spectrum (bin)",
            notes: Vec::new(),
            series,
            x_bounds: [1.0, bins],
            y_bounds: [low, high],
            theme,
        }
        .render(area, buf);
    }

    fn entropy(&self, area: Rect, buf: &mut Buffer) {
        let s = self.snapshot;
        let mut points = vec![(s.span.end.min(0.0), max_entropy())];
        points.extend(s.taken.iter().map(|p| (p.ready_s, p.entropy)));
        points.push((s.span.end, points.last().map_or(max_entropy(), |p| p.1)));
        entropy_plot(&points, self.theme).render(area, buf);
    }

    fn mapping(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = self.snapshot;
        let Some(mapping) = s.mapping else {
            return self.note("Mapping", s.unmapped, area, buf);
        };
        let Some(latest) = s.taken.last() else {
            return self.note(
                &format!("Mapping · {}", mapping.name),
                "no event read yet",
                area,
                buf,
            );
        };
        let object = latest.event.object.map_or("?", ObjectKind::name);
        let title = format!("Mapping · {object} {:+}", latest.event.value);
        let Some(probabilities) = latest.probabilities else {
            let text = "the session recorded the belief, not the mapping's reading";
            return self.note(&title, text, area, buf);
        };
        let bars = class_bars(probabilities.map(f64::from), theme);
        Bars { title: &title, notes: Vec::new(), bars, theme }.render(area, buf);
    }

    fn posterior(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let s = self.snapshot;
        let Some(mapping) = s.mapping else {
            return self.note("Posterior", s.unmapped, area, buf);
        };
        let latest = s.taken.last();
        let uniform = [1.0 / RANKING_COUNT as f64; RANKING_COUNT];
        let posterior = latest.map_or(&uniform, |p| &p.posterior);
        let bars = posterior_bars(posterior, latest.map(|p| p.map), theme);
        let entropy = latest.map_or_else(max_entropy, |p| p.entropy);
        let events = latest.map_or(0, |_| s.taken.len());
        let notes = belief_notes(entropy, &counted(events, "event", "events"), mapping.rule, theme);
        Bars { title: "Posterior", notes, bars, theme }.render(area, buf);
    }

    /// Where the reactions come from, as parts of a status line: source (cut first, but
    /// SIMULATED kept), fps, lines dropped, clock offset. A recorded session is never
    /// recorded again, so nothing is said of recording (a session recording behind the
    /// view is said on the tab bar).
    pub fn source_parts(&self) -> Vec<Part<'static>> {
        let theme = self.theme;
        let source = self.snapshot.source;
        let mut parts = vec![
            Part::one(Rank::Middle, Span::styled(format!(" {}", source.label), theme.text))
                .cuttable(),
        ];
        if source.simulated {
            parts.push(Part::one(Rank::High, Span::styled(" SIMULATED ", theme.simulated)));
        }
        let offset = source.offset_s.map_or_else(|| "unknown".to_owned(), |o| format!("{o:+.2} s"));
        let dropped = if source.dropped > 0 { Rank::Middle } else { Rank::Low };
        let dim = |rank, text: String| Part::one(rank, Span::styled(text, theme.dim));
        parts.extend([
            dim(Rank::Low, format!(" · {:.1} fps", source.fps)),
            dim(dropped, format!(" · {} dropped", source.dropped)),
            dim(Rank::Low, format!(" · clock offset {offset}")),
        ]);
        parts
    }

    fn note(&self, title: &str, text: &str, area: Rect, buf: &mut Buffer) {
        let block = Block::bordered()
            .border_style(self.theme.border)
            .title(Span::styled(format!(" {title} "), self.theme.title));
        Paragraph::new(Span::styled(text.to_owned(), self.theme.dim))
            .block(block)
            .wrap(Wrap { trim: true })
            .render(area, buf);
    }
}

/// A simulated source's mark on a status line, kept at any width.
pub fn simulated_mark(theme: &Theme) -> Part<'static> {
    Part::new(Rank::High, vec![Span::raw(" "), Span::styled("SIMULATED", theme.simulated)])
}

/// The largest entropy a belief over the six rankings has (the uniform one's), nats.
pub fn max_entropy() -> f64 {
    (RANKING_COUNT as f64).ln()
}

/// The plotted action units' intensities over `span` (reaction-clock seconds).
pub fn au_plot<'a>(
    aus: &'a [(&'static str, Points)],
    span: &Range<f64>,
    theme: &'a Theme,
) -> TimeSeries<'a> {
    let styles = [theme.plot_a, theme.plot_b, theme.plot_c];
    let series = aus
        .iter()
        .zip(styles)
        .map(|((name, points), style)| Series { name, points, style })
        .collect();
    let notes =
        vec![Part::one(Rank::Low, Span::styled(format!(" · last {PLOT_SPAN_S:.0} s"), theme.dim))];
    TimeSeries {
        title: "AU intensity",
        notes,
        series,
        x_bounds: [span.start, span.end],
        y_bounds: [0.0, 5.0],
        theme,
    }
}

/// Nod and shake energy over `span` (reaction-clock seconds).
pub fn head_plot<'a>(
    energy: &'a [Points; 2],
    span: &Range<f64>,
    theme: &'a Theme,
) -> TimeSeries<'a> {
    let [nod, shake] = energy;
    let series = vec![
        Series { name: "nod", points: nod, style: theme.plot_a },
        Series { name: "shake", points: shake, style: theme.plot_b },
    ];
    let high = nod.iter().chain(shake).map(|p| p.1).fold(0.1, f64::max);
    TimeSeries {
        title: "Nod / shake energy",
        notes: Vec::new(),
        series,
        x_bounds: [span.start, span.end],
        y_bounds: [0.0, high],
        theme,
    }
}

/// Bars of the mapping's `[P(-5), P(-1), P(+6)]` for one window, the likeliest marked.
pub fn class_bars(probabilities: [f64; 3], theme: &Theme) -> Vec<Bar> {
    let best = argmax(&probabilities);
    CLASSES
        .iter()
        .zip(probabilities)
        .enumerate()
        .map(|(class, (label, p))| Bar {
            label: (*label).to_owned(),
            value: p,
            style: if class == 2 { theme.positive } else { theme.negative },
            marked: class == best,
        })
        .collect()
}

/// Bars of a belief over the six rankings, each labelled by its three object symbols,
/// the MAP one (if known) marked.
pub fn posterior_bars(
    posterior: &[f64; RANKING_COUNT],
    map: Option<usize>,
    theme: &Theme,
) -> Vec<Bar> {
    RewardMapping::RANKINGS
        .iter()
        .zip(posterior)
        .enumerate()
        .map(|(index, (&ranking, &value))| Bar {
            label: ranking_label(ranking),
            value,
            style: theme.value,
            marked: map == Some(index),
        })
        .collect()
}

/// How a belief update rule is named in a panel's title.
pub fn rule_label(rule: UpdateRule) -> String {
    match rule {
        UpdateRule::Tempered { beta } => format!("beta {beta}"),
        UpdateRule::AuthorsOnline => "exp(P)".to_owned(),
    }
}

/// What a posterior's title says after its name: the entropy (`H`, nats; kept while
/// anything is), the evidence it has seen, and the update rule.
pub fn belief_notes(
    entropy: f64,
    evidence: &str,
    rule: UpdateRule,
    theme: &Theme,
) -> Vec<Part<'static>> {
    vec![
        Part::one(Rank::High, Span::styled(format!(" · H {entropy:.2}"), theme.value)),
        Part::one(Rank::Middle, Span::styled(format!(" · {evidence}"), theme.title)),
        Part::one(Rank::Low, Span::styled(format!(" · {}", rule_label(rule)), theme.title)),
    ]
}

/// The belief's entropy over time (`(seconds, nats)` points), from 0 to [`max_entropy`].
pub fn entropy_plot<'a>(points: &'a [(f64, f64)], theme: &'a Theme) -> TimeSeries<'a> {
    let start = points.first().map_or(0.0, |p| p.0);
    let end = points.last().map_or(0.0, |p| p.0).max(start + 1.0);
    TimeSeries {
        title: "Belief entropy (nats)",
        notes: Vec::new(),
        series: vec![Series { name: "entropy", points, style: theme.plot_a }],
        x_bounds: [start, end],
        y_bounds: [0.0, max_entropy()],
        theme,
    }
}

/// The three object symbols, most rewarded first: how the views name a ranking.
pub fn ranking_label(ranking: RewardMapping) -> String {
    let mut kinds = ObjectKind::ALL;
    kinds.sort_by_key(|&kind| std::cmp::Reverse(ranking.value(kind)));
    kinds.iter().map(|&kind| object_symbol(kind)).collect()
}

fn argmax(values: &[f64]) -> usize {
    values.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(index, _)| index)
}
