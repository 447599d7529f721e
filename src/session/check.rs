//! What a set of sessions holds, session by session, and whether each is usable.

use std::fmt;
use std::path::PathBuf;

use serde::Serialize;

use super::cohort::{Selection, SessionSet};
use super::error::SessionError;
use super::format::{ShownSample, Task, TimelineStep};
use super::open::Session;
use super::segment::Alignment;
use crate::report::counted;

/// What one readable session holds.
#[derive(Debug, Clone, Serialize)]
pub struct Found {
    pub dir: PathBuf,
    pub id: String,
    pub participant: String,
    pub task: Task,
    pub episode: String,
    pub status: &'static str,
    pub simulated: bool,
    pub reactions: String,
    pub steps: usize,
    pub step_limit: u32,
    /// Seconds from the first step shown to the last.
    pub duration_s: f64,
    #[serde(rename = "return")]
    pub total: i64,
    pub frames: usize,
    pub bad_lines: usize,
    pub segments: Vec<SegmentClock>,
    pub annotations: Option<usize>,
    pub proxy_answers: usize,
    pub recovered: Vec<String>,
    /// Why training does not use it, if it does not (see [`SessionSet::selection`]).
    pub untrainable: Option<String>,
}

/// How one reaction segment is placed in time.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentClock {
    pub frames: usize,
    /// The face read (`face_id`) and the rows of other faces left out.
    pub face: u32,
    pub other_faces: usize,
    pub method: &'static str,
    pub offset_s: Option<f64>,
    pub spread_s: Option<f64>,
    /// OpenFace's final file of the segment (`-aus` post-processing) and its frames of
    /// the session's face, when the recording kept one.
    pub final_file: Option<String>,
    pub final_frames: Option<usize>,
}

/// The outcome of checking sessions.
#[derive(Debug, Default, Serialize)]
pub struct CheckReport {
    pub found: Vec<Found>,
    pub unusable: Vec<Unreadable>,
    pub participants: usize,
}

/// A session folder that could not be read, and why.
#[derive(Debug, Clone, Serialize)]
pub struct Unreadable {
    pub dir: PathBuf,
    pub error: String,
}

impl CheckReport {
    /// Whether every session could be read and trained on (and there was at least one).
    pub fn all_usable(&self) -> bool {
        self.unusable.is_empty() && !self.found.is_empty() && self.trainable() == self.found.len()
    }

    /// Readable sessions training would use.
    pub fn trainable(&self) -> usize {
        self.found.iter().filter(|found| found.untrainable.is_none()).count()
    }
}

/// Opens every session under `paths` (session folders or sessions folders).
pub fn check(paths: &[PathBuf]) -> Result<CheckReport, SessionError> {
    let set = SessionSet::open(paths)?;
    let participants = set.by_participant().len();
    let selection = set.selection();
    Ok(CheckReport {
        found: set
            .sessions
            .iter()
            .zip(selection)
            .map(|(session, selection)| Found {
                untrainable: match selection {
                    Selection::Used { .. } => None,
                    Selection::LeftOut(reason) => Some(reason),
                },
                ..found(session)
            })
            .collect(),
        unusable: set
            .unusable
            .iter()
            .map(|u| Unreadable { dir: u.dir.clone(), error: crate::report::one_line(&u.error) })
            .collect(),
        participants,
    })
}

fn found(session: &Session) -> Found {
    let (first, last, total) = if let Some(sorting) = &session.sorting {
        let time = |s: Option<&ShownSample>| s.map_or(0.0, |s| s.t_s);
        (time(sorting.shown.first()), time(sorting.shown.last()), i64::from(sorting.total()))
    } else {
        let time = |s: Option<&TimelineStep>| s.map_or(0.0, |s| s.t_s);
        (time(session.steps.first()), time(session.steps.last()), session.summary().total)
    };
    Found {
        dir: session.dir.clone(),
        id: session.meta.id.clone(),
        participant: session.meta.participant.clone(),
        task: session.meta.task,
        episode: session.meta.episode.clone(),
        status: session.meta.status.name(),
        simulated: session.meta.simulated,
        reactions: session.meta.reactions.label(),
        steps: session.step_count(),
        step_limit: session.meta.step_limit,
        duration_s: last - first,
        total,
        frames: session.frame_count(),
        bad_lines: session.segments.iter().map(|s| s.bad_lines).sum(),
        segments: session
            .segments
            .iter()
            .map(|s| {
                let (method, spread_s) = match s.alignment {
                    Alignment::Given { .. } => ("given", None),
                    Alignment::Estimated(estimate) => ("estimated", Some(estimate.spread_s)),
                    Alignment::Unknown => ("unknown", None),
                };
                let final_file = s.final_rows.as_ref().map(|f| {
                    f.file.file_name().map_or_else(String::new, |n| n.to_string_lossy().into())
                });
                SegmentClock {
                    frames: s.rows.frames,
                    face: session.meta.face,
                    other_faces: s.other_faces,
                    method,
                    offset_s: s.alignment.offset_s(),
                    spread_s,
                    final_file,
                    final_frames: s.final_rows.as_ref().map(|f| f.rows.frames),
                }
            })
            .collect(),
        annotations: session.annotations.as_ref().map(|a| a.intervals.len()),
        proxy_answers: session.proxy_answers.len(),
        recovered: session.recovered.iter().map(ToString::to_string).collect(),
        untrainable: None,
    }
}

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: participant {}, episode {}, {}; reactions: {}",
            self.dir.display(),
            self.participant,
            self.episode,
            self.status,
            self.reactions
        )?;
        let (task, steps) = match self.task {
            Task::Robotaxi => ("", "steps"),
            Task::Sorting => ("robot sorting, ", "samples"),
        };
        writeln!(
            f,
            "  {task}{steps} {}/{} over {:.1} s, return {:+}; {} reaction frames, {} bad lines",
            self.steps, self.step_limit, self.duration_s, self.total, self.frames, self.bad_lines
        )?;
        for (i, segment) in self.segments.iter().enumerate() {
            let offset =
                segment.offset_s.map_or_else(|| "unknown".to_owned(), |o| format!("{o:+.3} s"));
            let spread = segment.spread_s.map_or_else(String::new, |s| format!(" ± {s:.3} s"));
            let faces = match segment.other_faces {
                0 => String::new(),
                n => format!(" of face {} ({n} rows of other faces left out)", segment.face),
            };
            let run = if i == 0 { "" } else { " (a new OpenFace run)" };
            let warning = segment
                .spread_s
                .filter(|&s| s > super::clock::SPREAD_WARNING_S)
                .map_or_else(String::new, |s| format!("; {}", super::clock::spread_warning(s)));
            let final_file = match (&segment.final_file, segment.final_frames) {
                (Some(file), Some(frames)) => {
                    format!("; OpenFace's final file {file}: {frames} frames (renormalised AUs)")
                }
                _ => String::new(),
            };
            writeln!(
                f,
                "  segment {}{run}: {} frames{faces}, clock offset {offset}{spread} ({}){warning}{final_file}",
                i + 1,
                segment.frames,
                segment.method
            )?;
        }
        let annotations =
            self.annotations.map_or_else(|| "none".to_owned(), |n| format!("{n} intervals"));
        writeln!(f, "  annotations: {annotations}; proxy answers: {}", self.proxy_answers)?;
        for note in &self.recovered {
            writeln!(f, "  recovered: {note}")?;
        }
        if let Some(reason) = &self.untrainable {
            writeln!(f, "  not usable for training: {reason}")?;
        }
        Ok(())
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for found in &self.found {
            write!(f, "{found}")?;
        }
        for unreadable in &self.unusable {
            writeln!(f, "{}: UNREADABLE: {}", unreadable.dir.display(), unreadable.error)?;
        }
        let total = self.found.len() + self.unusable.len();
        if total == 0 {
            return writeln!(f, "no sessions found (a session is a folder holding session.json)");
        }
        let trainable = self.trainable();
        writeln!(
            f,
            "{}: {} readable ({trainable} usable for training, {} not), {} unreadable",
            counted(total, "session", "sessions")
                + " of "
                + &counted(self.participants, "participant", "participants"),
            self.found.len(),
            self.found.len() - trainable,
            self.unusable.len()
        )
    }
}
