//! The Evaluate view: H1's per-subject tau bars with the Wilcoxon p and tau against
//! events, the prior-robustness curves, H3's trajectory ranking and the online-learning
//! traces, each as its part of the evaluation arrives, with a status line.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::focus::{draw_panels, mark_focus};
use super::series::{Series, TimeSeries};
use super::theme::Theme;
use crate::app::evaluate::{EvaluateState, Stage};
use crate::app::focus::Focus;
use crate::app::jobs::evaluation::{Part, RobotSessions};
use crate::online::OnlineSummary;
use crate::reactions::trace::Points;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (60, 16);
/// Rows the first row of panels keeps (a plot of a few rows) when H3 takes more.
const FIRST_ROW_MIN: u16 = 8;
/// Panels this wide name their statistics in full.
const WIDE_TITLES: u16 = 48;

/// Draws the Evaluate view.
///
/// ```text
/// ┌ H1 · tau per subject ┐┌ H1 · tau against events ┐┌ Priors · MAP tau ┐
/// └──────────────────────┘└─────────────────────────┘└──────────────────┘
/// ┌ H3 · trajectories by reactions ───┐┌ H2 · entropy ──┐┌ H2 · return ──┐
/// └───────────────────────────────────┘└────────────────┘└───────────────┘
///                                       (one above the other when narrow)
///  stage · SIMULATED data · rule · run
/// ```
///
/// A zoomed panel takes all but the status.
pub struct EvaluateView<'a> {
    pub state: &'a EvaluateState,
    pub focus: Focus,
    pub theme: &'a Theme,
}

impl Widget for EvaluateView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        // The second row takes half, or more to list every H3 trajectory (with its
        // header and borders) while the first keeps room for its plots.
        let trajectories = self.state.robot().map_or(0, |robot| robot.trajectories.len());
        let body = area.height.saturating_sub(1);
        let second_rows =
            (body / 2).max(trajectories as u16 + 3).min(body.saturating_sub(FIRST_ROW_MIN));
        let [first, second, status] = Layout::vertical([
            Constraint::Fill(1),
            Constraint::Length(second_rows),
            Constraint::Length(1),
        ])
        .areas(area);
        let [subjects, events, priors] = Layout::horizontal([Constraint::Fill(1); 3]).areas(first);
        let [robot, online] = Layout::horizontal([Constraint::Fill(1); 2]).areas(second);
        let areas = [subjects, events, priors, robot, online].map(Some);
        draw_panels(
            Some(self.focus),
            &areas,
            first.union(second),
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.subjects(at, buf),
                1 => self.tau_by_events(at, buf),
                2 => self.priors(at, buf),
                3 => self.robot(at, buf),
                _ => self.online(at, buf),
            },
        );
        self.status(status, buf);
    }
}

impl EvaluateView<'_> {
    /// The panel of a part not (yet) there: why.
    fn pending(&self, title: &str, part: Part, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let (text, style) = match (self.state.failure(part), self.state.stage()) {
            (Some(error), _) => (format!("{} failed: {error}", part.name()), theme.warning),
            (None, Stage::Ready) => ("Enter evaluates the run".to_owned(), theme.dim),
            (None, Stage::Running { .. }) => ("computing".to_owned(), theme.dim),
            (None, Stage::Cancelled) => ("cancelled before this part".to_owned(), theme.dim),
            (None, Stage::Finished | Stage::Failed(_)) => ("not computed".to_owned(), theme.dim),
        };
        let block = titled(title, theme);
        Paragraph::new(Span::styled(text, style))
            .wrap(Wrap { trim: true })
            .block(block)
            .render(area, buf);
    }

    fn subjects(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some(ranking) = self.state.ranking() else {
            return self.pending("H1 · tau per subject", Part::Ranking, area, buf);
        };
        let p = ranking.wilcoxon_p.map_or_else(|| "-".to_owned(), |p| format!("{p:.3}"));
        let title = if area.width >= WIDE_TITLES {
            format!("H1 · mean tau {:+.2} · Wilcoxon p {p}", ranking.mean_tau)
        } else {
            format!("H1 · tau {:+.2} · p {p}", ranking.mean_tau)
        };
        let block = titled(&title, theme);
        let inner = block.inner(area);
        block.render(area, buf);
        let rows: Vec<(String, f64)> =
            ranking.subjects.iter().map(|subject| (subject.id.clone(), subject.tau)).collect();
        SignedBars { rows: &rows, theme }.render(inner, buf);
    }

    fn tau_by_events(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some(ranking) = self.state.ranking() else {
            return self.pending("H1 · tau against events", Part::Ranking, area, buf);
        };
        let points: Points =
            ranking.tau_by_events.iter().map(|p| (p.events as f64, p.mean_tau)).collect();
        let series = vec![Series { name: "mean tau", points: &points, style: theme.plot_a }];
        tau_chart("H1 · mean tau against events", series, theme).render(area, buf);
    }

    fn priors(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let curves = self.state.priors();
        if curves.is_empty() {
            return self.pending("Priors · MAP tau", Part::Priors, area, buf);
        }
        let styles = [
            theme.plot_a,
            theme.plot_b,
            theme.plot_c,
            theme.positive,
            theme.negative,
            theme.posterior_map,
            theme.value,
        ];
        let points: Vec<Points> = curves
            .iter()
            .map(|curve| curve.points.iter().map(|p| (p.events as f64, p.mean_tau)).collect())
            .collect();
        let series = curves
            .iter()
            .zip(&points)
            .zip(styles.iter().cycle())
            .map(|((curve, points), &style)| Series { name: &curve.prior.name, points, style })
            .collect();
        tau_chart("Priors · MAP tau", series, theme).render(area, buf);
    }

    fn robot(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some(robot) = self.state.robot() else {
            return self.pending("H3 · trajectories by reactions", Part::Robot, area, buf);
        };
        let title = if area.width >= WIDE_TITLES {
            format!(
                "H3 · tau {:+.2} · p {:.3} (one-sided {:.3})",
                robot.tau, robot.p, robot.p_greater
            )
        } else {
            format!("H3 · tau {:+.2} · p {:.3}", robot.tau, robot.p)
        };
        let block = titled(&title, theme);
        let inner = block.inner(area);
        block.render(area, buf);
        let names = robot.trajectories.iter().map(|t| t.name.chars().count());
        let name = names.chain([10]).max().unwrap_or_default();
        let mut lines = vec![Line::from(Span::styled(
            format!("{:<name$}{:>6}{:>7}{:>8}", "trajectory", "return", "score", "persons"),
            theme.dim,
        ))];
        for trajectory in &robot.trajectories {
            let style = match trajectory.total.cmp(&0) {
                std::cmp::Ordering::Greater => theme.positive,
                std::cmp::Ordering::Less => theme.negative,
                std::cmp::Ordering::Equal => theme.text,
            };
            lines.push(Line::from(vec![
                Span::styled(format!("{:<name$}", trajectory.name), theme.text),
                Span::styled(format!("{:>+6}", trajectory.total), style),
                Span::styled(
                    format!("{:>7.3}{:>8}", trajectory.score, trajectory.subjects),
                    theme.value,
                ),
            ]));
        }
        Paragraph::new(lines).render(inner, buf);
    }

    fn online(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some(online) = self.state.online() else {
            return self.pending("H2 · online learning", Part::Online, area, buf);
        };
        let summary = &online.summary;
        // Entropy and returns side by side where there is room, else one above the other.
        let split =
            if area.width >= 2 * WIDE_TITLES { Direction::Horizontal } else { Direction::Vertical };
        let [entropy_area, returns_area] =
            Layout::default().direction(split).constraints([Constraint::Fill(1); 2]).areas(area);
        let styles = [theme.plot_a, theme.plot_b, theme.plot_c];
        let traces: Vec<(String, Points)> = online
            .trials
            .iter()
            .map(|trial| {
                let points = trial.steps.iter().map(|s| (s.step as f64, s.entropy)).collect();
                (format!("person {}", trial.person), points)
            })
            .collect();
        let last = traces.iter().flat_map(|t| &t.1).map(|p| p.0).fold(1.0, f64::max);
        let series = traces
            .iter()
            .zip(styles.iter().cycle())
            .map(|((name, points), &style)| Series { name, points, style })
            .collect();
        let title = if entropy_area.width >= WIDE_TITLES {
            format!(
                "H2 · entropy per step · beat random {}/{} · converged {}",
                summary.beat_random, summary.trials, summary.converged
            )
        } else {
            format!("H2 · entropy · beat random {}/{}", summary.beat_random, summary.trials)
        };
        let max_entropy = (crate::inference::RANKING_COUNT as f64).ln();
        TimeSeries {
            title: &title,
            notes: Vec::new(),
            series,
            x_bounds: [0.0, last],
            y_bounds: [0.0, max_entropy],
            theme,
        }
        .render(entropy_area, buf);
        self.returns(summary, returns_area, buf);
        if self.focus.panel == 4 {
            mark_focus(entropy_area, theme, buf);
            mark_focus(returns_area, theme, buf);
        }
    }

    /// H2's mean return so far at each step, the belief-driven agent's against the
    /// random policy's on the same fields.
    fn returns(&self, summary: &OnlineSummary, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let by_step = |means: &[f64]| -> Points {
            means.iter().enumerate().map(|(s, &r)| (s as f64, r)).collect()
        };
        let agent = by_step(&summary.mean_return_by_step);
        let random = by_step(&summary.mean_random_return_by_step);
        let values = agent.iter().chain(&random).map(|p| p.1);
        let (low, high) =
            values.fold((0.0_f64, 1.0_f64), |(low, high), v| (low.min(v), high.max(v)));
        let last = agent.iter().chain(&random).map(|p| p.0).fold(1.0, f64::max);
        let series = vec![
            Series { name: "agent", points: &agent, style: theme.plot_a },
            Series { name: "random", points: &random, style: theme.plot_b },
        ];
        let title = format!(
            "H2 · return {:+.1} vs random {:+.1}",
            summary.mean_return, summary.mean_random_return
        );
        TimeSeries {
            title: &title,
            notes: Vec::new(),
            series,
            x_bounds: [0.0, last],
            y_bounds: [low, high],
            theme,
        }
        .render(area, buf);
    }

    fn status(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let state = self.state;
        let (stage, style) = match state.stage() {
            Stage::Ready => ("ready: Enter evaluates".to_owned(), theme.text),
            Stage::Running { cancelling: false } => ("evaluating".to_owned(), theme.value),
            Stage::Running { cancelling: true } => {
                ("cancelling after this part".to_owned(), theme.warning)
            }
            Stage::Finished => ("done".to_owned(), theme.positive),
            Stage::Cancelled => ("cancelled".to_owned(), theme.warning),
            Stage::Failed(error) => (format!("failed: {error}"), theme.warning),
        };
        let mut spans = vec![Span::raw(" "), Span::styled(stage, style)];
        let plan = state.plan();
        if let Some(start) = state.start() {
            spans.push(Span::styled(
                format!(
                    " · {} · {} · {}, {} holdout events · ",
                    start.run.display(),
                    start.rule,
                    crate::report::counted(start.models, "model", "models"),
                    start.pool
                ),
                theme.dim,
            ));
            // The statement says SIMULATED itself when the data is.
            let style = if start.simulated { theme.simulated } else { theme.dim };
            spans.push(Span::styled(start.data.clone(), style));
        } else {
            spans.push(Span::styled(
                format!(" · run {} · {}", plan.run.display(), plan.rule),
                theme.dim,
            ));
        }
        if let RobotSessions::Simulated { .. } = plan.robot {
            spans.push(Span::styled(" · H3 and H2 on SIMULATED persons", theme.simulated));
        }
        Paragraph::new(Line::from(spans)).render(area, buf);
    }
}

/// Tau (`-1..=1`) against the number of events, from none to the most drawn.
fn tau_chart<'a>(title: &'a str, series: Vec<Series<'a>>, theme: &'a Theme) -> TimeSeries<'a> {
    let last = series.iter().flat_map(|s| s.points).map(|p| p.0).fold(1.0, f64::max);
    TimeSeries {
        title,
        notes: Vec::new(),
        series,
        x_bounds: [0.0, last],
        y_bounds: [-1.0, 1.0],
        theme,
    }
}

fn titled<'a>(title: &str, theme: &Theme) -> Block<'a> {
    Block::bordered()
        .border_style(theme.border)
        .title(Span::styled(format!(" {title} "), theme.title))
}

/// Bars from a centre line: negative values to the left, positive to the right, each
/// row a label, the bar over `-1..=1` and the value.
struct SignedBars<'a> {
    rows: &'a [(String, f64)],
    theme: &'a Theme,
}

impl Widget for SignedBars<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let label_width =
            self.rows.iter().map(|(label, _)| label.chars().count()).max().unwrap_or(0);
        // label, a space, two halves around the centre line, " +0.00"
        let half = usize::from(area.width).saturating_sub(label_width + 8) / 2;
        let lines: Vec<Line> = self
            .rows
            .iter()
            .map(|(label, value)| {
                let cells = (value.abs().min(1.0) * half as f64).round() as usize;
                let (left, right, style): (usize, usize, Style) = if *value < 0.0 {
                    (cells, 0, theme.negative)
                } else {
                    (0, cells, theme.positive)
                };
                Line::from(vec![
                    Span::styled(format!("{label:<label_width$} "), theme.text),
                    Span::styled("·".repeat(half - left), theme.dim),
                    Span::styled("█".repeat(left), style),
                    Span::styled("│", theme.border),
                    Span::styled("█".repeat(right), style),
                    Span::styled("·".repeat(half - right), theme.dim),
                    Span::styled(format!(" {value:+.2}"), theme.value),
                ])
            })
            .collect();
        Paragraph::new(lines).render(area, buf);
    }
}
