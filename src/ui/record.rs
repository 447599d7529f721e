//! The Record view (a session being recorded): the episode view with a status panel of the
//! reaction source and the recording below it.

use std::time::Duration;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::Span;
use ratatui::widgets::{Paragraph, Widget};

use super::TooSmall;
use super::episode::{self, EpisodeView};
use super::fit::{Part, Rank, fit};
use super::panels::simulated_mark;
use super::theme::Theme;
use super::trajectory::TrajectoryView;
use crate::app::capture::SourceStatus;
use crate::app::focus::Focus;
use crate::app::recording::{RecordingSnapshot, RecordingState, ShownSnapshot};

/// The smallest terminal the view works in (a robot trajectory needs
/// [`super::trajectory::MIN_SIZE`] above the status, and says so when it has less).
pub const MIN_SIZE: (u16, u16) = (episode::MIN_SIZE.0, episode::MIN_SIZE.1 + STATUS_ROWS);
/// Rows the status takes.
pub const STATUS_ROWS: u16 = 2;
/// A source silent for this long is flagged.
const STALL: Duration = Duration::from_secs(1);

/// Draws a live session.
///
/// ```text
/// ┌ Robotaxi · participant · episode ┐┌ Episode ──┐
/// │            the field             ││ figures   │
/// └──────────────────────────────────┘└───────────┘
///  ● REC session · source (in the simulated style when simulated)
///  fps · last frame · tracked · bad lines · clock offset ± spread (or the error)
/// ```
pub struct RecordView<'a> {
    pub snapshot: RecordingSnapshot<'a>,
    pub theme: &'a Theme,
}

impl Widget for RecordView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            TooSmall { needed: MIN_SIZE, theme: self.theme }.render(area, buf);
            return;
        }
        let [episode_area, status_area] =
            Layout::vertical([Constraint::Min(0), Constraint::Length(STATUS_ROWS)]).areas(area);
        let RecordingSnapshot { episode, session, source, recording } = self.snapshot;
        ShownView { shown: episode, focus: None, theme: self.theme }.render(episode_area, buf);
        RecordingStatus { session, source, recording, theme: self.theme }.render(status_area, buf);
    }
}

/// A Robotaxi episode or a robot trajectory, drawn by its own view.
pub struct ShownView<'a> {
    pub shown: ShownSnapshot<'a>,
    /// The focus over the view's panels, in a view that has one.
    pub focus: Option<Focus>,
    pub theme: &'a Theme,
}

impl Widget for ShownView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let Self { shown, focus, theme } = self;
        match shown {
            ShownSnapshot::Robotaxi(snapshot) => {
                EpisodeView { snapshot, focus, theme }.render(area, buf);
            }
            ShownSnapshot::Sorting(snapshot) => {
                TrajectoryView { snapshot, focus, theme }.render(area, buf);
            }
        }
    }
}

/// The two status lines of a live session: recording state and session, then how the
/// reaction source is doing (or why recording failed).
pub struct RecordingStatus<'a> {
    pub session: &'a str,
    pub source: SourceStatus<'a>,
    pub recording: RecordingState<'a>,
    pub theme: &'a Theme,
}

impl Widget for RecordingStatus<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let width = usize::from(area.width);
        let second = match self.recording {
            RecordingState::Failed(error) => {
                vec![
                    Part::one(Rank::High, Span::styled(format!(" {error}"), self.theme.warning))
                        .cuttable(),
                ]
            }
            _ => self.source_parts(),
        };
        let lines = vec![fit(&self.recording_parts(), width), fit(&second, width)];
        Paragraph::new(lines).render(area, buf);
    }
}

impl RecordingStatus<'_> {
    /// Whether it records, into which folder, from which source: the mark and a
    /// simulated source's label are kept at any width, the source's label is cut first.
    fn recording_parts(&self) -> Vec<Part<'static>> {
        let theme = self.theme;
        let (mark, style) = match self.recording {
            RecordingState::Recording => ("● REC".to_owned(), theme.negative),
            RecordingState::Tail { remaining } => {
                (format!("● REC +{:.0} s", remaining.as_secs_f64().ceil()), theme.negative)
            }
            RecordingState::OpenFaceFinishing { remaining } => (
                format!(
                    "● REC OpenFace finishing its video (≤{:.0} s)",
                    remaining.as_secs_f64().ceil()
                ),
                theme.negative,
            ),
            RecordingState::Done => ("■ saved".to_owned(), theme.positive),
            RecordingState::Failed(_) => ("✖ NOT RECORDING".to_owned(), theme.warning),
        };
        let source = self.source;
        let label_style = if source.simulated { theme.simulated } else { theme.text };
        let mut parts = vec![
            Part::new(Rank::High, vec![Span::raw(" "), Span::styled(mark, style)]),
            Part::one(Rank::Middle, Span::styled(format!(" {}", self.session), theme.value))
                .cuttable(),
            Part::new(
                Rank::Low,
                vec![
                    Span::styled(" · ", theme.dim),
                    Span::styled(source.label.to_owned(), label_style),
                ],
            )
            .cuttable(),
        ];
        if source.simulated {
            parts.push(simulated_mark(theme));
        }
        parts
    }

    /// How the reaction source is doing: a stall, bad lines and the notes come before
    /// the rates.
    fn source_parts(&self) -> Vec<Part<'static>> {
        let theme = self.theme;
        let source = self.source;
        let stalled = match (source.missing_file, source.since_last_frame) {
            (Some(path), _) => Some(format!("FILE MISSING: {path} (waiting for OpenFace)")),
            (None, None) => Some("waiting for the first frame".to_owned()),
            (None, Some(since)) if since >= STALL => {
                Some(format!("no frames for {:.1} s", since.as_secs_f64()))
            }
            (None, Some(_)) => None,
        };
        let text = |rank, text: String| Part::one(rank, Span::styled(text, theme.text));
        let mut parts = match (stalled, source.since_last_frame) {
            (Some(stalled), _) => {
                vec![
                    Part::one(Rank::High, Span::styled(format!(" {stalled}"), theme.warning))
                        .cuttable(),
                ]
            }
            (None, since) => {
                let since = since.unwrap_or_default().as_secs_f64();
                vec![
                    Part::one(
                        Rank::High,
                        Span::styled(format!(" {:.1} fps", source.fps), theme.value),
                    ),
                    text(Rank::Low, format!(" · last {since:.2} s")),
                ]
            }
        };
        let tracked =
            source.tracking.map_or_else(|| "-".to_owned(), |r| format!("{:.0}%", r * 100.0));
        parts.push(text(Rank::Middle, format!(" · tracked {tracked}")));
        let (bad_rank, bad_style) = if source.bad_lines > 0 {
            (Rank::High, theme.warning)
        } else {
            (Rank::Low, theme.text)
        };
        parts.push(Part::new(
            bad_rank,
            vec![
                Span::styled(" · ", theme.text),
                Span::styled(format!("bad lines {}", source.bad_lines), bad_style),
            ],
        ));
        let clock = source.clock.map_or_else(
            || "clock -".to_owned(),
            |c| format!("clock {:+.3} ± {:.3} s", c.offset_s, c.spread_s),
        );
        parts.push(text(Rank::Middle, format!(" · {clock}")));
        let warning =
            |text: String| Part::one(Rank::High, Span::styled(text, theme.warning)).cuttable();
        if source.other_faces > 0 {
            parts.push(warning(format!(
                " · face {} ({} rows of other faces left out)",
                source.face, source.other_faces
            )));
        }
        parts.extend(source.notes().into_iter().map(|note| warning(format!(" · {note}"))));
        parts
    }
}
