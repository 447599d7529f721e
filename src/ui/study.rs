//! The study's screens: instructions, vehicle lease, the episodes, settlements and the
//! participant's summary, with the running balance always in view.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Flex, Layout, Rect};
use ratatui::text::{Line, Span, Text};
use ratatui::widgets::{Block, Clear, Paragraph, Widget, Wrap};

use super::TooSmall;
use super::episode::MIN_SIZE as EPISODE_MIN_SIZE;
use super::record::{RecordingStatus, STATUS_ROWS, ShownView};
use super::theme::Theme;
use crate::app::jobs::study_episodes::StudyEpisode;
use crate::app::recording::RecordingSnapshot;
use crate::app::study::{Resume, Stage, StudyState};
use crate::study::ledger::{Entry, dollars, signed_dollars};

/// The smallest area the study is drawn in (with a row for a problem).
pub const MIN_SIZE: (u16, u16) = (EPISODE_MIN_SIZE.0, EPISODE_MIN_SIZE.1 + STATUS_ROWS + 1);

/// Draws a [`StudyState`].
///
/// ```text
/// ┌ Study name · participant ───────────── balance $12.00 ┐
/// │  the stage: text, a vehicle list, or the episode view  │
/// └────────────────────────────────────────────────────────┘
///  recording and reaction-source status (during episodes, 2 rows)
///  a problem, if any
/// ```
/// (the application draws the keys and the help; the abort question is the study's).
pub struct StudyView<'a> {
    pub state: &'a StudyState,
    pub theme: &'a Theme,
}

impl Widget for StudyView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            TooSmall { needed: MIN_SIZE, theme: self.theme }.render(area, buf);
            return;
        }
        let problem_rows = u16::from(self.state.problem().is_some());
        let [main, problem] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(problem_rows)]).areas(area);
        match self.state.stage() {
            Stage::Practice(run)
            | Stage::Watching { run, .. }
            | Stage::WatchingRobot { run, .. } => {
                self.episode(run.as_ref(), main, buf);
            }
            stage => self.text_screen(stage, main, buf),
        }
        if let Some(message) = self.state.problem() {
            Paragraph::new(Span::styled(format!(" {message}"), self.theme.warning))
                .render(problem, buf);
        }
        if self.state.confirming_abort() {
            self.confirm_abort(area, buf);
        }
    }
}

impl StudyView<'_> {
    fn episode(&self, run: &dyn StudyEpisode, area: Rect, buf: &mut Buffer) {
        let [view, status] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(STATUS_ROWS)]).areas(area);
        let RecordingSnapshot { episode, session, source, recording } = run.snapshot();
        ShownView { shown: episode, focus: None, theme: self.theme }.render(view, buf);
        RecordingStatus { session, source, recording, theme: self.theme }.render(status, buf);
    }

    fn text_screen(&self, stage: &Stage, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let protocol = self.state.protocol();
        let title = Line::from(vec![
            Span::styled(format!(" {} ", protocol.name), theme.title),
            Span::styled(
                format!("· participant {} ", self.state.progress().participant),
                theme.dim,
            ),
        ]);
        let balance = Line::from(Span::styled(
            format!(" balance {} ", dollars(self.state.balance())),
            theme.value,
        ));
        let block = Block::bordered()
            .border_style(theme.border)
            .title(title)
            .title_top(balance.right_aligned());
        let inner = block.inner(area);
        block.render(area, buf);
        // The last line says what to press: it keeps the bottom row, so that a text
        // longer than the screen loses its end, never the way on.
        let mut lines = self.stage_text(stage).lines;
        let prompt = lines.pop().unwrap_or_default();
        let [body, prompt_row] = Layout::vertical([Constraint::Min(0), Constraint::Length(1)])
            .areas(inner.inner(ratatui::layout::Margin::new(2, 1)));
        Paragraph::new(lines).wrap(Wrap { trim: false }).render(body, buf);
        Paragraph::new(prompt).render(prompt_row, buf);
    }

    fn stage_text(&self, stage: &Stage) -> Text<'static> {
        let theme = self.theme;
        let protocol = self.state.protocol();
        let episodes = protocol.episodes.len();
        let heading = |text: String| Line::from(Span::styled(text, theme.title));
        let plain = |text: String| Line::from(Span::styled(text, theme.text));
        let mut lines = Vec::new();
        match stage {
            Stage::Instructions => {
                lines.push(heading("Instructions".into()));
                lines.push(Line::default());
                lines.extend(protocol.instructions.lines().map(|l| plain(l.to_owned())));
                lines.push(Line::default());
                lines.push(plain("Press Enter to begin.".into()));
            }
            Stage::PracticeIntro => {
                lines.push(heading("Practice".into()));
                lines.push(Line::default());
                lines.push(plain(
                    "Drive the Robotaxi yourself with the arrow keys to get to know this world."
                        .into(),
                ));
                lines.push(plain(
                    "What it earns in this test session does not count towards your payout.".into(),
                ));
                lines.push(Line::default());
                lines.push(plain("Press Enter, then an arrow key to start driving.".into()));
            }
            Stage::PracticeDone { points } => {
                lines.push(heading("Practice over".into()));
                lines.push(Line::default());
                lines.push(plain(format!("Your drive earned {points:+} (it does not count).")));
                lines.push(plain(format!(
                    "Next: {episodes} sessions with a Robotaxi earning money for you."
                )));
                lines.push(Line::default());
                lines.push(plain("Press Enter to continue.".into()));
            }
            Stage::Lease { episode, selected } => self.lease_lines(*episode, *selected, &mut lines),
            Stage::Settled { entry } => self.settled_lines(entry, &mut lines),
            Stage::RobotIntro { trajectory } => {
                lines.push(heading(format!(
                    "Robot {} of {}",
                    trajectory + 1,
                    protocol.trajectories.len()
                )));
                lines.push(Line::default());
                lines.push(plain(
                    "Now watch a robot arm sort rubbish: a can in the bin earns +2, anything \
                     else in the bin -1."
                        .into(),
                ));
                lines.push(plain("These robot sessions do not change your payout.".into()));
                lines.push(Line::default());
                lines.push(plain("Press Enter to start.".into()));
            }
            Stage::Summary | Stage::Aborted => {
                self.summary_lines(matches!(stage, Stage::Aborted), &mut lines);
            }
            Stage::Starting(_) => lines.push(plain("Starting the session...".into())),
            Stage::Saving(_) => lines.push(plain("Saving the session...".into())),
            Stage::Practice(_) | Stage::Watching { .. } | Stage::WatchingRobot { .. } => {}
        }
        Text::from(lines)
    }

    fn lease_lines(&self, episode: usize, selected: usize, lines: &mut Vec<Line<'static>>) {
        let theme = self.theme;
        let protocol = self.state.protocol();
        lines.push(Line::from(Span::styled(
            format!(
                "Session {} of {}: choose the vehicle to lease",
                episode + 1,
                protocol.episodes.len()
            ),
            theme.title,
        )));
        lines.push(Line::default());
        for (i, vehicle) in protocol.vehicles.iter().enumerate() {
            let (marker, style) =
                if i == selected { ("▶ ", theme.highlight) } else { ("  ", theme.text) };
            lines.push(Line::from(Span::styled(format!("{marker}{vehicle}"), style)));
        }
        lines.push(Line::default());
        lines.push(Line::from(Span::styled(
            format!("Leasing costs ${:.2} for this session.", protocol.payout.lease_cost),
            theme.text,
        )));
    }

    fn settled_lines(&self, entry: &Entry, lines: &mut Vec<Line<'static>>) {
        let theme = self.theme;
        let payout = self.state.protocol().payout;
        let earned = entry.points as f64 * payout.dollars_per_point;
        let style = if entry.net < 0.0 { theme.negative } else { theme.positive };
        lines.push(Line::from(Span::styled(
            format!("Session {} is over", entry.episode),
            theme.title,
        )));
        lines.push(Line::default());
        lines.push(Line::from(Span::styled(
            format!("Your {} earned {}.", entry.vehicle, signed_dollars(earned)),
            theme.text,
        )));
        lines.push(Line::from(Span::styled(
            format!("Lease: -${:.2}", payout.lease_cost),
            theme.text,
        )));
        lines.push(Line::from(Span::styled(
            format!("This session: {}", signed_dollars(entry.net)),
            style,
        )));
        lines.push(Line::from(Span::styled(
            format!("Your balance: {}", dollars(entry.balance)),
            theme.value,
        )));
        lines.push(Line::default());
        lines.push(Line::from(Span::styled("Press Enter to continue.", theme.text)));
    }

    fn summary_lines(&self, aborted: bool, lines: &mut Vec<Line<'static>>) {
        let theme = self.theme;
        let progress = self.state.progress();
        let ledger = progress.ledger(self.state.protocol().payout);
        let (title, balance) = if aborted {
            ("The study was stopped", "Balance so far")
        } else {
            ("Thank you! The study is over", "Final payout")
        };
        lines.push(Line::from(Span::styled(title, theme.title)));
        lines.push(Line::default());
        lines.push(Line::from(Span::styled(
            format!("Starting stake: ${:.2}", ledger.payout.starting_stake),
            theme.text,
        )));
        for entry in &ledger.entries {
            let style = if entry.net < 0.0 { theme.negative } else { theme.positive };
            lines.push(Line::from(vec![
                Span::styled(
                    format!(
                        "Session {} ({}): {:+} points, ",
                        entry.episode, entry.vehicle, entry.points
                    ),
                    theme.text,
                ),
                Span::styled(signed_dollars(entry.net), style),
            ]));
        }
        lines.push(Line::from(Span::styled(
            format!("{balance}: {}", dollars(ledger.balance())),
            theme.value,
        )));
        lines.push(Line::default());
        if aborted {
            lines.push(Line::from(Span::styled(
                format!(
                    "Everything recorded is kept; running the study again {}.",
                    resume_text(self.state.resumes_at())
                ),
                theme.text,
            )));
        }
        lines.push(Line::from(Span::styled("Press Enter or q to leave.", theme.text)));
    }

    fn confirm_abort(&self, area: Rect, buf: &mut Buffer) {
        let lines = vec![
            Line::from(Span::styled("Abort the study?", self.theme.title)),
            Line::from(Span::styled("Everything recorded so far is kept.", self.theme.text)),
            Line::from(Span::styled(
                format!("Running it again {}.", resume_text(self.state.resumes_at())),
                self.theme.text,
            )),
            Line::from(Span::styled("y: abort    n: go on", self.theme.key)),
        ];
        let [row] = Layout::vertical([Constraint::Length(6)]).flex(Flex::Center).areas(area);
        let [popup] = Layout::horizontal([Constraint::Length(48.min(area.width))])
            .flex(Flex::Center)
            .areas(row);
        Clear.render(popup, buf);
        let block = Block::bordered().border_style(self.theme.warning);
        Paragraph::new(lines).block(block).render(popup, buf);
    }
}
/// What running the study again does, said to the experimenter.
fn resume_text(resume: Resume) -> String {
    match resume {
        Resume::Instructions => "starts again at the instructions".to_owned(),
        Resume::Episode(episode) => format!("resumes at session {}", episode + 1),
        Resume::Trajectory(trajectory) => {
            format!("resumes at robot trajectory {}", trajectory + 1)
        }
        Resume::Summary => "shows the summary: nothing is left to run".to_owned(),
    }
}
