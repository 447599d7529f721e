//! The Live view: the belief-driven agent's field, the belief it drives from, its
//! entropy over the session, what the mapping read in the latest pickup's window, and
//! the status of the reaction source and the recording.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::episode::{self, EpisodeView};
use super::fit::{Part, Rank, fit};
use super::focus::{draw_panels, mark_focus_group};
use super::panels::{
    au_plot, belief_notes, class_bars, entropy_plot, head_plot, max_entropy, posterior_bars,
    ranking_label, simulated_mark,
};
use super::record::{RecordingStatus, STATUS_ROWS};
use super::robotaxi;
use super::series::Bars;
use super::theme::Theme;
use crate::app::focus::Focus;
use crate::app::learning::{LearningFinished, LearningSnapshot};
use crate::app::live::{LivePlan, LiveStage, LiveState};
use crate::app::recording::ShownSnapshot;
use crate::inference::RANKING_COUNT;
use crate::inference::map_preferring;
use crate::reactions::trace::PLOT_SPAN_S;
use crate::report::counted;
use crate::robotaxi::RewardMapping;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (80, 22);
/// Rows of the posterior panel (six bars) and of the mapping panel (three).
const POSTERIOR_ROWS: u16 = RANKING_COUNT as u16 + 2;
const MAPPING_ROWS: u16 = 3 + 2;
/// The narrowest the posterior and mapping bars are drawn beside a larger field: wide
/// enough for the posterior's title whole.
const BARS_MIN_WIDTH: u16 = 56;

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
/// ┌ Robotaxi · session ┐┌ Episode ─────┐┌ Posterior · H 1.34 · 3 pickups · beta 1 ┐
/// │ the field, as large││ step, return,││ six bars, the MAP one marked            │
/// │ as its share allows││ ranking      │└─────────────────────────────────────────┘
/// │                    ││ followed,    │┌ Mapping · latest pickup ────────────────┐
/// │                    ││ ▶ / ❚❚       │└─────────────────────────────────────────┘
/// └────────────────────┘└──────────────┘ (the session's figures, when there is room)
/// ┌ AU intensity ──────┐┌ Nod / shake energy ┐┌ Belief entropy (nats) ────────────┐
/// └────────────────────┘└────────────────────┘└───────────────────────────────────┘
///  ● REC session folder · source (simulated sources marked)
///  fps · last frame · tracked · bad lines · clock offset
/// ```
///
/// Before and after the session, text takes the playback's place. A zoomed panel takes
/// all but the status (and the session's figures).
pub struct LiveView<'a> {
    pub shown: LiveShown<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

/// Where each panel goes.
struct Areas {
    /// The field and the episode's figures, or the text said instead of them.
    playback: Rect,
    posterior: Rect,
    mapping: Rect,
    /// Below the mapping, when the playback is taller than the two.
    figures: Rect,
    aus: Rect,
    head: Rect,
    entropy: Rect,
    status: Rect,
}

impl Areas {
    fn of(area: Rect) -> Self {
        let field = field_size(area);
        let top_rows = (field.1 + 2).max(POSTERIOR_ROWS + MAPPING_ROWS);
        let [top, plots, status] = Layout::vertical([
            Constraint::Length(top_rows),
            Constraint::Min(0),
            Constraint::Length(STATUS_ROWS),
        ])
        .areas(area);
        let playback_width = field.0 + 2 + episode::PANEL_WIDTH;
        let [playback, right] =
            Layout::horizontal([Constraint::Length(playback_width), Constraint::Min(0)]).areas(top);
        let [posterior, mapping, figures] = Layout::vertical([
            Constraint::Length(POSTERIOR_ROWS),
            Constraint::Length(MAPPING_ROWS),
            Constraint::Min(0),
        ])
        .areas(right);
        let [aus, head, entropy] = Layout::horizontal([Constraint::Fill(1); 3]).areas(plots);
        Self { playback, posterior, mapping, figures, aus, head, entropy, status }
    }
}

/// The field's size: as large as three fifths of the height allow (the plots keep the
/// rest) and the width beside the episode's figures and the bars.
fn field_size(area: Rect) -> (u16, u16) {
    let columns = area.width.saturating_sub(2 + episode::PANEL_WIDTH + BARS_MIN_WIDTH);
    let rows = (area.height.saturating_sub(STATUS_ROWS) * 3 / 5).saturating_sub(2);
    let scale = robotaxi::scale_within(columns, rows);
    (robotaxi::MIN_SIZE.0 * scale, robotaxi::MIN_SIZE.1 * scale)
}

impl Widget for LiveView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let areas = Areas::of(area);
        let panels =
            [areas.playback, areas.posterior, areas.mapping, areas.aus, areas.head, areas.entropy]
                .map(Some);
        let body = areas.playback.union(areas.entropy);
        draw_panels(
            Some(self.focus),
            &panels,
            body,
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.playback(at, buf),
                1 => self.posterior(at, buf),
                2 => self.mapping(at, buf),
                3 => self.aus(at, buf),
                4 => self.head(at, buf),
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
    /// The agent's field beside the episode's figures, or what is said in their place
    /// before and after the session.
    fn playback(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let waiting = |text: &str, style| note(" Live · belief-driven agent ", text, style, theme);
        match &self.shown {
            LiveShown::Running(snapshot) => {
                if let ShownSnapshot::Robotaxi(episode) = &snapshot.live.episode {
                    EpisodeView { snapshot: *episode, focus: None, theme }.render(area, buf);
                    if self.focus.panel == 0 {
                        mark_focus_group(area, theme, buf);
                    }
                }
            }
            LiveShown::Saved(finished, _) => {
                let name = |ranking: usize| {
                    RewardMapping::RANKINGS
                        .get(ranking)
                        .map_or_else(|| ranking.to_string(), |&r| ranking_label(r))
                };
                let text = format!("{}. q leaves.", finished.summary_naming(name));
                note(" Live · saved ", &text, theme.text, theme).render(area, buf);
            }
            LiveShown::Ready(plan) => waiting(&plan_text(plan), theme.text).render(area, buf),
            LiveShown::Busy(_, doing) => {
                waiting(&format!("{doing} ..."), theme.dim).render(area, buf);
            }
            LiveShown::Failed(_, problem) => waiting(problem, theme.warning).render(area, buf),
        }
    }

    /// The AU intensities of the last seconds (none before and after the session).
    fn aus(&self, area: Rect, buf: &mut Buffer) {
        let none = Vec::new();
        let (aus, span) = match &self.shown {
            LiveShown::Running(snapshot) => (&snapshot.aus, snapshot.span.clone()),
            _ => (&none, -PLOT_SPAN_S..0.0),
        };
        au_plot(aus, &span, self.theme).render(area, buf);
    }

    /// Nod and shake energy of the last seconds (none before and after the session).
    fn head(&self, area: Rect, buf: &mut Buffer) {
        let none = [Vec::new(), Vec::new()];
        let (energy, span) = match &self.shown {
            LiveShown::Running(snapshot) => (&snapshot.energy, snapshot.span.clone()),
            _ => (&none, -PLOT_SPAN_S..0.0),
        };
        head_plot(energy, &span, self.theme).render(area, buf);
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
                    posterior_bars(&snapshot.belief, Some(snapshot.map), theme),
                )
            }
            LiveShown::Saved(finished, _) => {
                let pickups = counted(finished.updates, "pickup", "pickups");
                let map = map_preferring(&finished.final_belief, finished.last.map);
                (
                    "Belief after the tail",
                    belief_notes(finished.final_entropy, &pickups, finished.rule, theme),
                    posterior_bars(&finished.final_belief, Some(map), theme),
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
        let mut parts = vec![
            Part::one(Rank::Middle, Span::styled(format!(" {}", plan.source), theme.text))
                .cuttable(),
        ];
        if plan.simulated {
            parts.push(simulated_mark(theme));
        }
        parts.push(Part::one(Rank::High, Span::styled(" · not recording yet", theme.dim)));
        Paragraph::new(fit(&parts, usize::from(area.width))).render(area, buf);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_takes_its_share_of_larger_terminals() {
        let size = |width, height| field_size(Rect::new(0, 0, width, height));
        assert_eq!(size(80, 22), robotaxi::MIN_SIZE);
        assert_eq!(size(120, 40), robotaxi::LARGE_SIZE);
        assert_eq!(size(160, 46), (48, 24));
        assert_eq!(size(100, 39), robotaxi::MIN_SIZE, "the bars keep their width");
    }
}
