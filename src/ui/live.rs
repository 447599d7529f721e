//! The Live view: the belief-driven agent's field, the belief it drives from, its
//! entropy over the session, what the mapping read in the latest pickup's window, and
//! the status of the reaction source and the recording.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::focus::draw_panels;
use super::panels::{belief_notes, class_bars, entropy_plot, max_entropy, posterior_bars};
use super::record::{RecordingStatus, STATUS_ROWS};
use super::robotaxi::{self, FieldWidget};
use super::series::Bars;
use super::theme::Theme;
use crate::app::focus::Focus;
use crate::app::learning::{LearningFinished, LearningSnapshot, most_probable};
use crate::app::live::{LivePlan, LiveStage, LiveState};
use crate::app::recording::ShownSnapshot;
use crate::inference::RANKING_COUNT;
use crate::report::counted;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
/// Rows of the posterior panel (six bars) and of the mapping panel (three).
const POSTERIOR_ROWS: u16 = RANKING_COUNT as u16 + 2;
const MAPPING_ROWS: u16 = 3 + 2;
/// From this height on the field is drawn large.
const LARGE_FROM: u16 = 40;

/// What the view shows of the Live view's state.
#[derive(Debug, Clone)]
#[expect(clippy::large_enum_variant, reason = "made once per frame and drawn, never stored")]
pub enum LiveShown<'a> {
    /// Not started: what Enter starts.
    Ready(&'a LivePlan),
    /// Asked to start or to finish: the runtime is at it.
    Busy(&'a LivePlan, &'static str),
    Running(LearningSnapshot<'a>),
    /// Saved, with the entropy of every step it showed.
    Saved(&'a LearningFinished, &'a [(f64, f64)]),
    Failed(&'a LivePlan, &'a str),
}

impl<'a> LiveShown<'a> {
    pub fn of(state: &'a LiveState) -> Self {
        let plan = state.plan();
        match state.stage() {
            LiveStage::Ready => Self::Ready(plan),
            LiveStage::Starting => Self::Busy(plan, "starting the session"),
            LiveStage::Finishing => Self::Busy(plan, "saving the session"),
            LiveStage::Running(session) => Self::Running(session.learning_snapshot()),
            LiveStage::Saved(finished) => Self::Saved(finished, state.entropy_history()),
            LiveStage::Failed(problem) => Self::Failed(plan, problem),
        }
    }
}

/// Draws the Live view.
///
/// ```text
/// ┌ Live · step 12/200 · return +6 ┐┌ Posterior · 3 pickups · beta 1 ┐
/// │ the field (large from 40 rows) ││ six bars, the MAP one marked   │
/// │                                │└────────────────────────────────┘
/// │                                │┌ Mapping · latest pickup ───────┐
/// └────────────────────────────────┘└────────────────────────────────┘
/// ┌ Belief entropy (nats) ──────────────────────────────────────────┐
/// └─────────────────────────────────────────────────────────────────┘
///  ● REC session folder · source (simulated sources marked)
///  fps · last frame · tracked · bad lines · clock offset
/// ```
///
/// A zoomed panel takes all but the status (and the session's figures).
pub struct LiveView<'a> {
    pub shown: LiveShown<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

/// Where each panel goes.
struct Areas {
    /// The field, or the text said instead of it.
    field: Rect,
    posterior: Rect,
    mapping: Rect,
    /// Below the mapping, when the field is taller than the two.
    figures: Rect,
    entropy: Rect,
    status: Rect,
}

impl Areas {
    /// The panels' places; `text` gives the field's place to text (half the width).
    fn of(area: Rect, text: bool) -> Self {
        let field =
            if area.height >= LARGE_FROM { robotaxi::LARGE_SIZE } else { robotaxi::MIN_SIZE };
        let top_rows = (field.1 + 2).max(POSTERIOR_ROWS + MAPPING_ROWS);
        let [top, entropy, status] = Layout::vertical([
            Constraint::Length(top_rows),
            Constraint::Min(0),
            Constraint::Length(STATUS_ROWS),
        ])
        .areas(area);
        let left = if text { Constraint::Percentage(50) } else { Constraint::Length(field.0 + 2) };
        let [field, right] = Layout::horizontal([left, Constraint::Min(0)]).areas(top);
        let [posterior, mapping, figures] = Layout::vertical([
            Constraint::Length(POSTERIOR_ROWS),
            Constraint::Length(MAPPING_ROWS),
            Constraint::Min(0),
        ])
        .areas(right);
        Self { field, posterior, mapping, figures, entropy, status }
    }
}

impl Widget for LiveView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let areas = Areas::of(area, !matches!(self.shown, LiveShown::Running(_)));
        let panels = [areas.field, areas.posterior, areas.mapping, areas.entropy].map(Some);
        let body = areas.field.union(areas.entropy);
        draw_panels(
            Some(self.focus),
            &panels,
            body,
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.field(at, buf),
                1 => self.posterior(at, buf),
                2 => self.mapping(at, buf),
                _ => self.entropy(at, buf),
            },
        );
        if !self.focus.zoomed {
            self.session(areas.figures, buf);
        }
        self.status(areas.status, buf);
    }
}

impl LiveView<'_> {
    /// The agent's field, or what is said in its place before and after the session.
    fn field(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let waiting = |text: &str, style| note(" Live · belief-driven agent ", text, style, theme);
        match &self.shown {
            LiveShown::Running(snapshot) => {
                if let ShownSnapshot::Robotaxi(episode) = &snapshot.live.episode {
                    let title = Line::from(vec![
                        Span::styled(" Live ", theme.title),
                        Span::styled(
                            format!(
                                "· step {}/{} · return {:+} ",
                                episode.step, episode.last, episode.total
                            ),
                            theme.dim,
                        ),
                    ]);
                    let block = Block::bordered().border_style(theme.border).title(title);
                    let inner = block.inner(area);
                    block.render(area, buf);
                    FieldWidget { field: episode.field, theme, mask: None }.render(inner, buf);
                }
            }
            LiveShown::Saved(finished, _) => {
                let text = format!("{}. q leaves.", finished.summary());
                note(" Live · saved ", &text, theme.text, theme).render(area, buf);
            }
            LiveShown::Ready(plan) => waiting(&plan_text(plan), theme.text).render(area, buf),
            LiveShown::Busy(_, doing) => {
                waiting(&format!("{doing} ..."), theme.dim).render(area, buf);
            }
            LiveShown::Failed(_, problem) => waiting(problem, theme.warning).render(area, buf),
        }
    }

    fn posterior(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let (title, notes, bars) = match &self.shown {
            LiveShown::Running(snapshot) => {
                let entropy = snapshot.entropy.last().map_or_else(max_entropy, |p| p.1);
                let pickups = counted(snapshot.updates, "pickup", "pickups");
                (
                    "Posterior",
                    belief_notes(entropy, &pickups, snapshot.rule, theme),
                    posterior_bars(&snapshot.belief, snapshot.map, theme),
                )
            }
            LiveShown::Saved(finished, _) => {
                let pickups = counted(finished.updates, "pickup", "pickups");
                (
                    "Belief after the tail",
                    belief_notes(finished.final_entropy, &pickups, finished.rule, theme),
                    posterior_bars(
                        &finished.final_belief,
                        most_probable(&finished.final_belief),
                        theme,
                    ),
                )
            }
            _ => {
                let uniform = [1.0 / RANKING_COUNT as f64; RANKING_COUNT];
                ("Posterior · prior", Vec::new(), posterior_bars(&uniform, None, theme))
            }
        };
        Bars { title, notes, bars, theme }.render(area, buf);
    }

    fn mapping(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let latest = match &self.shown {
            LiveShown::Running(snapshot) => snapshot.latest,
            _ => None,
        };
        let Some(latest) = latest else {
            let text = match self.shown {
                LiveShown::Saved(..) => "the session is saved",
                _ => "no pickup read yet",
            };
            return note(" Mapping ", text, theme.dim, theme).render(area, buf);
        };
        let title = format!("Mapping · {} at step {}", latest.kind.name(), latest.step);
        let bars = class_bars(latest.probabilities, theme);
        Bars { title: &title, notes: Vec::new(), bars, theme }.render(area, buf);
    }

    fn entropy(&self, area: Rect, buf: &mut Buffer) {
        let start = [(0.0, max_entropy())];
        let points = match &self.shown {
            LiveShown::Running(snapshot) => &snapshot.entropy[..],
            LiveShown::Saved(_, entropy) => entropy,
            _ => &start,
        };
        entropy_plot(points, self.theme).render(area, buf);
    }

    /// The session's clock and folder, where there is room below the mapping.
    fn session(&self, area: Rect, buf: &mut Buffer) {
        let LiveShown::Running(snapshot) = &self.shown else { return };
        if area.height >= 3 {
            let text = format!(
                "session clock {:.1} s · {} learned from · recording into {}",
                snapshot.elapsed_s,
                counted(snapshot.updates, "pickup", "pickups"),
                snapshot.dir.display()
            );
            note(" Session ", &text, self.theme.text, self.theme).render(area, buf);
        }
    }

    fn status(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let plan = match &self.shown {
            LiveShown::Running(snapshot) => {
                let live = &snapshot.live;
                let folder = snapshot.dir.display().to_string();
                let (source, recording) = (live.source, live.recording);
                return RecordingStatus { session: &folder, source, recording, theme }
                    .render(area, buf);
            }
            LiveShown::Saved(finished, _) => {
                let line = Line::from(vec![
                    Span::styled(" ■ saved ", theme.positive),
                    Span::styled(finished.dir.display().to_string(), theme.value),
                    Span::styled(format!(" · {}", finished.status.name()), theme.dim),
                ]);
                return Paragraph::new(line).render(area, buf);
            }
            LiveShown::Ready(plan) | LiveShown::Busy(plan, _) | LiveShown::Failed(plan, _) => plan,
        };
        let mut spans = vec![Span::styled(format!(" {}", plan.source), theme.text)];
        if plan.simulated {
            spans.push(Span::styled(" SIMULATED ", theme.simulated));
        }
        spans.push(Span::styled(" · not recording yet", theme.dim));
        Paragraph::new(Line::from(spans)).render(area, buf);
    }
}

/// What Enter starts.
fn plan_text(plan: &LivePlan) -> String {
    format!(
        "Enter starts a live session: the belief-driven agent drives Robotaxi ({} steps at \
         {} a second) from the belief the mapping {} builds of the reactions of {}. It is \
         recorded as participant {} into a new folder in {}.",
        plan.steps,
        plan.steps_per_second,
        plan.model,
        plan.source,
        plan.participant,
        plan.sessions_dir.display(),
    )
}

/// A titled box of wrapped text.
pub(super) fn note<'a>(
    title: &'a str,
    text: &str,
    style: Style,
    theme: &'a Theme,
) -> Paragraph<'a> {
    let block =
        Block::bordered().border_style(theme.border).title(Span::styled(title, theme.title));
    Paragraph::new(Span::styled(text.to_owned(), style)).block(block).wrap(Wrap { trim: true })
}
