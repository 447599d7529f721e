//! A session from separately recorded parts: a `.record` episode, the OpenFace CSV of
//! the person who watched it, when each step was shown, and where the episode starts in
//! the OpenFace recording (how labs with existing recordings come in).

use std::path::{Path, PathBuf};

use super::data::Coverage;
use super::error::SessionError;
use super::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status};
use super::name;
use super::plan::ShownEpisode;
use super::recorder::{SessionParts, write_session};
use crate::reactions::annotations::Annotations;
use crate::reactions::openface::parse_csv;
use crate::robotaxi::episode::{Summary, steady_step_times};

/// When each step was shown.
#[derive(Debug, Clone, PartialEq)]
pub enum StepTimes {
    /// A steady pace, the initial field at 0.
    Steady { steps_per_second: f64 },
    /// One time per block (the initial field first), seconds from the episode start.
    Given(Vec<f64>),
}

/// What to import.
#[derive(Debug, Clone)]
pub struct ImportSpec {
    pub record: PathBuf,
    pub openface: PathBuf,
    /// OpenFace's `timestamp` when the episode's first step (the initial field) was
    /// shown (how far into the video the episode starts), in seconds.
    pub episode_start_s: f64,
    pub step_times: StepTimes,
    pub participant: String,
    pub annotations: Option<PathBuf>,
    pub condition: String,
    pub notes: String,
}

/// An imported session and what the import had to warn about.
#[derive(Debug, Clone)]
pub struct Imported {
    pub dir: PathBuf,
    pub warnings: Vec<String>,
}

/// Imports one session into the sessions folder `out` (named from participant and
/// episode, `-2`, ... when taken).
pub fn import(spec: &ImportSpec, out: &Path) -> Result<Imported, SessionError> {
    name::check("participant", &spec.participant)?;
    let episode = ShownEpisode::load(&spec.record)?;
    let blocks = episode.recording.steps.len();
    let (times, steps_per_second) = match &spec.step_times {
        StepTimes::Steady { steps_per_second } => {
            if !(steps_per_second.is_finite() && *steps_per_second > 0.0) {
                return Err(SessionError::BadPace(*steps_per_second));
            }
            (steady_step_times(blocks, *steps_per_second), Some(*steps_per_second))
        }
        StepTimes::Given(times) => (times.clone(), None),
    };
    if times.len() != blocks {
        return Err(SessionError::Invalid {
            file: spec.record.clone(),
            problem: format!(
                "{blocks} blocks (the initial field and each step) but {} step times",
                times.len()
            ),
        });
    }
    let csv = std::fs::read(&spec.openface)
        .map_err(|source| SessionError::Read { path: spec.openface.clone(), source })?;
    let parsed = parse_csv(&csv, &spec.openface.display().to_string())?;
    let mut warnings = Vec::new();
    if let Some(torn) = &parsed.torn_final_line {
        warnings.push(torn.to_string());
    }
    warnings.extend(parsed.other_faces_note(&spec.openface.display().to_string()));
    let first_shown = times.first().copied().unwrap_or(0.0);
    let on_reaction_clock = |t: f64| t - first_shown + spec.episode_start_s;
    let shown = times
        .iter()
        .zip(&episode.recording.steps)
        .skip(1)
        .map(|(&t, block)| (on_reaction_clock(t), block.reward));
    let span =
        parsed.frames.first().zip(parsed.frames.last()).map(|(a, b)| (a.timestamp, b.timestamp));
    let coverage = Coverage::of(shown, span.as_slice());
    if coverage.is_none() {
        let (start, end) = span.unwrap_or((0.0, 0.0));
        return Err(SessionError::Invalid {
            file: spec.openface.clone(),
            problem: format!(
                "its frames ({start:.1} s to {end:.1} s on OpenFace's clock) do not overlap the \
                 episode, shown from {:.1} s to {:.1} s with an offset of {:.0} ms: check \
                 --offset-ms (OpenFace's timestamp, in ms, when the first step was shown)",
                on_reaction_clock(first_shown),
                on_reaction_clock(times.last().copied().unwrap_or(first_shown)),
                spec.episode_start_s * 1000.0
            ),
        });
    }
    if coverage.is_partial() {
        warnings.push(format!(
            "{}: {coverage}; the rest was shown outside the reactions (check --offset-ms)",
            spec.openface.display()
        ));
    }
    let annotations = match &spec.annotations {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|source| SessionError::Read { path: path.clone(), source })?;
            Some(Annotations::from_json(&text, &path.display().to_string())?)
        }
        None => None,
    };
    let summary = Summary::of(&episode.recording, episode.recording.episode_config().rewards);
    let reactions = ReactionOrigin::Imported { file: spec.openface.display().to_string() };
    let clock = ClockSetting::Given { offset_s: first_shown - spec.episode_start_s };
    let meta = SessionMeta {
        condition: spec.condition.clone(),
        steps_per_second,
        notes: spec.notes.clone(),
        status: Status::Complete,
        end: Some(EndNote {
            reason: "imported".to_owned(),
            steps: summary.steps,
            total: summary.total,
        }),
        ..SessionMeta::new(&spec.participant, &episode, reactions, clock)
    };
    let steps = episode.timeline_steps(&times, None);
    let base = name::derived(&[&spec.participant, &episode.id]);
    let parts =
        SessionParts { steps: &steps, openface: Some(&csv), annotations: annotations.as_ref() };
    let dir = write_session(out, &base, meta, parts)?;
    Ok(Imported { dir, warnings })
}

/// Reads a step-times file: one time in seconds per line (blank lines and lines
/// starting with `#` skipped), non-decreasing.
pub fn read_step_times(path: &Path) -> Result<Vec<f64>, SessionError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| SessionError::Read { path: path.to_owned(), source })?;
    let mut times: Vec<f64> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let corrupt = |problem: String| SessionError::Corrupt {
            file: path.to_owned(),
            line: index + 1,
            problem,
        };
        let t: f64 = line
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| corrupt(format!("`{line}` is not a time in seconds")))?;
        if times.last().is_some_and(|&previous| t < previous) {
            return Err(corrupt(format!("{t} s is before the step before it")));
        }
        times.push(t);
    }
    Ok(times)
}
