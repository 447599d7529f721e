//! A session from separately recorded parts: a `.record` episode (or a robot
//! trajectory), the OpenFace CSV of the person who watched it, when each step was shown,
//! and where the episode starts in the OpenFace recording (how labs with existing
//! recordings come in).

use std::path::{Path, PathBuf};

use super::data::Coverage;
use super::error::SessionError;
use super::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, ShownSample, Status};
use super::name;
use super::plan::ShownEpisode;
use super::recorder::{ReactionFiles, SessionParts, SessionShown, write_session};
use crate::reactions::annotations::Annotations;
use crate::reactions::openface::FrameReader;
use crate::robotaxi::episode::{Summary, steady_step_times};
use crate::sorting::{Table, Trajectory};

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
    /// The face (`face_id`) of the person watching, in a file of several faces.
    pub face: u32,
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
    let (frames, mut warnings) = read_reactions(&spec.openface, spec.face)?;
    let first_shown = times.first().copied().unwrap_or(0.0);
    let on_reaction_clock = |t: f64| t - first_shown + spec.episode_start_s;
    let shown = times
        .iter()
        .zip(&episode.recording.steps)
        .skip(1)
        .map(|(&t, block)| (on_reaction_clock(t), block.reward));
    let last_shown = on_reaction_clock(times.last().copied().unwrap_or(first_shown));
    let span = (on_reaction_clock(first_shown), last_shown);
    warnings.extend(check_coverage(&spec.openface, frames, shown, span, "first step")?);
    let annotations = read_annotations(spec.annotations.as_deref())?;
    warnings.extend(annotations_misfit(spec.annotations.as_deref(), annotations.as_ref(), frames));
    warnings.extend(spec.annotations.as_deref().and_then(|annotations| {
        annotations_of_another_session(annotations, &spec.openface, &spec.participant)
    }));
    warnings.extend(watched_before(out, &spec.participant, &episode.id));
    let summary = Summary::of(&episode.recording, episode.recording.episode_config().rewards);
    let reactions = ReactionOrigin::Imported { file: spec.openface.display().to_string() };
    let clock = ClockSetting::Given { offset_s: first_shown - spec.episode_start_s };
    let meta = SessionMeta {
        condition: spec.condition.clone(),
        face: spec.face,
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
    let parts = SessionParts {
        shown: SessionShown::Steps(&steps),
        reactions: &[ReactionFiles::copy_of(&spec.openface)],
        annotations: annotations.as_ref(),
        extra_files: &[],
    };
    let dir = write_session(out, &base, meta, parts)?;
    Ok(Imported { dir, warnings })
}

/// A robot sorting trajectory and the reactions of a person who watched it, to import.
#[derive(Debug, Clone)]
pub struct TrajectoryImportSpec {
    /// The trajectory, checked against `table`, and the file it was read from.
    pub trajectory: Trajectory,
    pub table: Table,
    pub file: PathBuf,
    pub openface: PathBuf,
    /// The face (`face_id`) of the person watching, in a file of several faces.
    pub face: u32,
    /// OpenFace's `timestamp` when the trajectory's first sample was shown, in seconds.
    pub trajectory_start_s: f64,
    pub participant: String,
    pub annotations: Option<PathBuf>,
    pub condition: String,
    pub notes: String,
}

/// Imports a robot sorting session into the sessions folder `out`: the trajectory shown
/// at its 40 Hz from its first sample, the reactions placed by the given start (named
/// `<participant>-<trajectory>`, `-2`, ... when taken).
pub fn import_trajectory(
    spec: &TrajectoryImportSpec,
    out: &Path,
) -> Result<Imported, SessionError> {
    name::check("participant", &spec.participant)?;
    let (frames, mut warnings) = read_reactions(&spec.openface, spec.face)?;
    let trajectory = &spec.trajectory;
    let start = spec.trajectory_start_s;
    let shown = trajectory.samples.iter().skip(1).map(|s| (s.time_s + start, s.reward));
    let span = (start, start + trajectory.duration_s());
    warnings.extend(check_coverage(&spec.openface, frames, shown, span, "first sample")?);
    let annotations = read_annotations(spec.annotations.as_deref())?;
    warnings.extend(annotations_misfit(spec.annotations.as_deref(), annotations.as_ref(), frames));
    warnings.extend(spec.annotations.as_deref().and_then(|annotations| {
        annotations_of_another_session(annotations, &spec.openface, &spec.participant)
    }));
    warnings.extend(watched_before(out, &spec.participant, &trajectory.id));
    let reactions = ReactionOrigin::Imported { file: spec.openface.display().to_string() };
    let clock = ClockSetting::Given { offset_s: -spec.trajectory_start_s };
    let meta = SessionMeta {
        condition: spec.condition.clone(),
        face: spec.face,
        notes: spec.notes.clone(),
        status: Status::Complete,
        end: Some(EndNote {
            reason: "imported".to_owned(),
            steps: trajectory.samples.len(),
            total: i64::from(trajectory.total_return()),
        }),
        ..SessionMeta::for_trajectory(
            &spec.participant,
            trajectory,
            &spec.file.display().to_string(),
            reactions,
            clock,
        )
    };
    let samples = ShownSample::steady(trajectory);
    let shown = SessionShown::Trajectory { samples: &samples, trajectory, table: &spec.table };
    let parts = SessionParts {
        shown,
        reactions: &[ReactionFiles::copy_of(&spec.openface)],
        annotations: annotations.as_ref(),
        extra_files: &[],
    };
    let base = name::derived(&[&spec.participant, &trajectory.id]);
    let dir = write_session(out, &base, meta, parts)?;
    Ok(Imported { dir, warnings })
}

/// The first and last timestamp of the rows read, `None` without rows.
type FrameSpan = Option<(f64, f64)>;

/// The span of the face's rows of an OpenFace CSV (read a line at a time: the file is
/// copied into the session as it is, never held), and the warnings for a torn last line
/// and for rows of other faces left out.
fn read_reactions(path: &Path, face: u32) -> Result<(FrameSpan, Vec<String>), SessionError> {
    let mut reader = FrameReader::open(path, face)?;
    let mut span: FrameSpan = None;
    for frame in reader.by_ref() {
        let timestamp = frame?.timestamp;
        span = Some((span.map_or(timestamp, |(first, _)| first), timestamp));
    }
    let mut warnings: Vec<String> =
        reader.torn_final_line().iter().map(ToString::to_string).collect();
    warnings.extend(reader.other_faces_note());
    Ok((span, warnings))
}

/// Refuses reactions that overlap none of what was `shown` (each step or sample on the
/// reaction clock, with its reward; `span` from the first to the last), and warns when
/// only part of it is covered. `first` names what `--offset-ms` places.
fn check_coverage(
    openface: &Path,
    frames: FrameSpan,
    shown: impl IntoIterator<Item = (f64, i32)>,
    span: (f64, f64),
    first: &str,
) -> Result<Option<String>, SessionError> {
    let coverage = Coverage::of(shown, frames.as_slice());
    if coverage.is_none() {
        let (start, end) = frames.unwrap_or((0.0, 0.0));
        return Err(SessionError::Invalid {
            file: openface.to_owned(),
            problem: format!(
                "its frames ({start:.1} s to {end:.1} s on OpenFace's clock) do not overlap the \
                 episode, shown from {:.1} s to {:.1} s with an offset of {:.0} ms: check \
                 --offset-ms (OpenFace's timestamp, in ms, when the {first} was shown)",
                span.0,
                span.1,
                span.0 * 1000.0
            ),
        });
    }
    Ok(coverage.is_partial().then(|| {
        format!(
            "{}: {coverage}; the rest was shown outside the reactions (check --offset-ms)",
            openface.display()
        )
    }))
}

/// Warns when annotations do not belong to these reactions: intervals (on OpenFace's
/// clock) outside the frames' time span (`frames`, first and last), as another
/// session's annotations would be.
fn annotations_misfit(
    path: Option<&Path>,
    annotations: Option<&Annotations>,
    frames: FrameSpan,
) -> Option<String> {
    let (path, annotations, (first, last)) = (path?, annotations?, frames?);
    let outside = annotations
        .intervals
        .iter()
        .filter(|interval| interval.offset_s < first || interval.onset_s > last)
        .count();
    (outside > 0).then(|| {
        format!(
            "{}: {outside} of its {} intervals lie outside these reactions ({first:.1} s to \
             {last:.1} s on OpenFace's clock): are they another session's annotations?",
            path.display(),
            annotations.intervals.len()
        )
    })
}

/// Warns when the annotations file lies in a session's folder (beside its
/// `session.json`) but the reactions are another's: the session whose folder holds the
/// OpenFace CSV, or, for a CSV outside any session, another participant. Annotations
/// name no session themselves; where they lie does.
fn annotations_of_another_session(
    annotations: &Path,
    openface: &Path,
    participant: &str,
) -> Option<String> {
    let theirs = session_beside(annotations)?;
    let reactions = session_beside(openface);
    let mismatch = match &reactions {
        Some(reactions) if reactions.id != theirs.id => {
            format!("the reactions {} are session {}'s", openface.display(), reactions.id)
        }
        None if theirs.participant != participant => {
            format!("they are imported for participant {participant}")
        }
        _ => return None,
    };
    Some(format!(
        "{}: these are the annotations of session {} (participant {}, episode {}: its \
         folder's {}) but {mismatch}: are they another session's annotations?",
        annotations.display(),
        theirs.id,
        theirs.participant,
        theirs.episode,
        super::format::META_FILE
    ))
}

/// The session whose folder holds `file`, if it lies in one.
fn session_beside(file: &Path) -> Option<SessionMeta> {
    read_meta(&file.parent()?.join(super::format::META_FILE))
}

/// A `session.json`, if it is one.
fn read_meta(path: &Path) -> Option<SessionMeta> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// Warns when the sessions folder `out` already holds a session of `participant`
/// watching `episode`: training uses only one of the two.
fn watched_before(out: &Path, participant: &str, episode: &str) -> Option<String> {
    let entries = std::fs::read_dir(out).ok()?;
    let earlier = entries.flatten().find(|entry| {
        read_meta(&entry.path().join(super::format::META_FILE))
            .is_some_and(|meta| meta.participant == participant && meta.episode == episode)
    })?;
    Some(format!(
        "participant {participant} already has a session of episode {episode} in {} ({}): \
         training uses only one of them (the same person and episode never go to two roles of \
         a split)",
        out.display(),
        earlier.file_name().to_string_lossy()
    ))
}

fn read_annotations(path: Option<&Path>) -> Result<Option<Annotations>, SessionError> {
    let Some(path) = path else { return Ok(None) };
    let text = std::fs::read_to_string(path)
        .map_err(|source| SessionError::Read { path: path.to_owned(), source })?;
    Ok(Some(Annotations::from_json(&text, &path.display().to_string())?))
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
