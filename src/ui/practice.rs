//! The Practice view: the episode the person drives, and where it is recorded.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::episode::EpisodeView;
use super::fit::{Part, Rank, fit};
use super::focus::mark_focus;
use super::live::note;
use super::panels::simulated_mark;
use super::record::{RecordingStatus, STATUS_ROWS, ShownView};
use super::theme::Theme;
use crate::app::episode::EpisodeSnapshot;
use crate::app::focus::Focus;
use crate::app::practice::{PracticePlan, PracticeStage, PracticeState};
use crate::app::recording::{Finished, RecordingRun as _, RecordingSnapshot};

/// The smallest area the view is drawn in: a live session's.
pub const MIN_SIZE: (u16, u16) = super::record::MIN_SIZE;

/// Draws the Practice view.
///
/// ```text
/// ┌ Robotaxi · participant · practice-seedS ┐┌ Episode ┐
/// │ the field (the initial one until the    ││ figures │
/// │ first key)                              │├ Legend ─┤
/// └─────────────────────────────────────────┘└─────────┘
///  ● REC session folder · source (simulated sources marked), or what starts it
///  fps · last frame · tracked · bad lines · clock offset, or where it records
/// ```
///
/// A zoomed panel, or the legend where the figures leave it no room, takes all but the
/// status; before and after the drive a note stands for every panel.
pub struct PracticeView<'a> {
    pub shown: PracticeShown<'a>,
    pub focus: Focus,
    pub theme: &'a Theme,
}

/// What the view shows of the Practice view's state.
#[derive(Debug, Clone)]
#[expect(clippy::large_enum_variant, reason = "made once per frame and drawn, never stored")]
pub enum PracticeShown<'a> {
    /// Not started (or starting): the field it starts on, and where it will record.
    Ready(EpisodeSnapshot<'a>, &'a PracticePlan),
    /// Being driven and recorded into the folder.
    Running(RecordingSnapshot<'a>, String),
    /// Asked to finish: the runtime is saving it.
    Saving(&'a PracticePlan),
    /// Saved, and whether Enter drives again.
    Saved(&'a Finished, bool),
    Failed(&'a PracticePlan, &'a str),
}

impl<'a> PracticeShown<'a> {
    pub fn of(state: &'a PracticeState) -> Self {
        let plan = state.plan();
        match state.stage() {
            PracticeStage::Ready | PracticeStage::Starting => Self::Ready(state.preview(), plan),
            PracticeStage::Running(session) => {
                let folder = session.dir().display().to_string();
                Self::Running(session.snapshot(), folder)
            }
            PracticeStage::Finishing => Self::Saving(plan),
            PracticeStage::Saved(finished) => Self::Saved(finished, state.can_drive_again()),
            PracticeStage::Failed(problem) => Self::Failed(plan, problem),
        }
    }
}

impl Widget for PracticeView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let [episode, status] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(STATUS_ROWS)]).areas(area);
        let theme = self.theme;
        match self.shown {
            PracticeShown::Ready(snapshot, plan) => {
                let focus = Some(self.focus);
                EpisodeView { snapshot, focus, theme }.render(episode, buf);
                let what = "an arrow key or space starts the drive";
                self.plan_lines(plan, what, theme.dim, status.width).render(status, buf);
            }
            PracticeShown::Running(snapshot, folder) => {
                let focus = Some(self.focus);
                ShownView { shown: snapshot.episode, focus, theme }.render(episode, buf);
                let (source, recording) = (snapshot.source, snapshot.recording);
                RecordingStatus { session: &folder, source, recording, theme }.render(status, buf);
            }
            PracticeShown::Saving(plan) => {
                self.note(
                    note(" Practice ", "saving the session ...", theme.dim, theme),
                    episode,
                    buf,
                );
                self.plan_lines(plan, "saving", theme.dim, status.width).render(status, buf);
            }
            PracticeShown::Saved(finished, again) => {
                let text = saved_text(finished, again);
                self.note(note(" Practice · saved ", &text, theme.text, theme), episode, buf);
                let line = Line::from(vec![
                    Span::styled(" ■ saved ", theme.positive),
                    Span::styled(finished.dir.display().to_string(), theme.value),
                    Span::styled(format!(" · {}", finished.status.name()), theme.dim),
                ]);
                Paragraph::new(line).render(status, buf);
            }
            PracticeShown::Failed(plan, problem) => {
                self.note(note(" Practice ", problem, theme.warning, theme), episode, buf);
                self.plan_lines(plan, "not recorded", theme.warning, status.width)
                    .render(status, buf);
            }
        }
    }
}

impl PracticeView<'_> {
    /// A note in the place of every panel, focused.
    fn note(&self, note: Paragraph<'_>, area: Rect, buf: &mut Buffer) {
        note.render(area, buf);
        mark_focus(area, self.theme, buf);
    }

    /// Where the drive is recorded, with the reaction source, and `what` of it now, in
    /// `width` columns.
    fn plan_lines(
        &self,
        plan: &PracticePlan,
        what: &str,
        style: Style,
        width: u16,
    ) -> Paragraph<'static> {
        let (theme, width) = (self.theme, usize::from(width));
        let first = [
            Part::one(Rank::High, Span::styled(" ○ not recording yet", theme.dim)),
            Part::one(Rank::Middle, Span::styled(format!(" · {what}"), style)).cuttable(),
        ];
        let mut second = Vec::new();
        if plan.simulated {
            second.push(simulated_mark(theme));
        }
        let into = format!(" into {} as {}", plan.sessions_dir.display(), plan.participant);
        second.extend([
            Part::one(Rank::Middle, Span::styled(into, theme.text)).cuttable(),
            Part::one(Rank::Low, Span::styled(format!(" · {}", plan.source), theme.text))
                .cuttable(),
        ]);
        Paragraph::new(vec![fit(&first, width), fit(&second, width)])
    }
}

/// What the saved session holds, and what the person can do next.
fn saved_text(finished: &Finished, again: bool) -> String {
    let next = if again { "Enter drives again (a new session); q leaves" } else { "q leaves" };
    format!("{}. {next}.", finished.outline())
}
