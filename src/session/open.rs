//! Opening a session folder: every file checked, a line cut off by a crash recovered
//! with a note saying what was dropped, a corrupt line elsewhere reported with its line.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::error::{Recovery, SessionError};
use super::format::{
    ANNOTATIONS_FILE, BeliefUpdateLine, CLOCK_FILE, ClockSample, ClockSetting, FORMAT_VERSION,
    META_FILE, PROXY_FILE, ProxyAnswer, ReactionOrigin, ReactionRows, SessionMeta, ShownSample,
    Status, TABLE_FILE, TIMELINE_FILE, TRAJECTORY_FILE, Task, TimelineStep, UPDATES_FILE,
    arrivals_file, openface_file, openface_final_file,
};
use super::segment::{Placing, ReactionSegment};
use crate::reactions::annotations::Annotations;
use crate::sorting::table::TableError;
use crate::sorting::trajectory::TrajectoryError;
use crate::sorting::{Table, Trajectory};

/// A session read from its folder.
#[derive(Debug, Clone)]
pub struct Session {
    pub dir: PathBuf,
    pub meta: SessionMeta,
    /// The initial field first, then one per step shown.
    pub steps: Vec<TimelineStep>,
    /// The reaction stream, one segment per OpenFace run (usually one).
    pub segments: Vec<ReactionSegment>,
    pub clock_samples: Vec<ClockSample>,
    pub annotations: Option<Annotations>,
    pub proxy_answers: Vec<ProxyAnswer>,
    /// A session that learned online: each pickup taken into the belief, in order.
    pub updates: Vec<BeliefUpdateLine>,
    /// A robot sorting session's trajectory, table and samples shown (`steps` is then
    /// empty).
    pub sorting: Option<ShownTrajectory>,
    /// What had to be repaired or left out, for the user to see.
    pub recovered: Vec<Recovery>,
    /// Which rows `segments` hold: live (as opened) or OpenFace's final files
    /// ([`Session::use_final_rows`]).
    pub reaction_rows: ReactionRows,
    /// A reaction file the session should hold and does not (deleted or never copied):
    /// its arrival times are there without it, or reactions written whole (imported,
    /// simulated) have no file at all.
    pub missing_reactions: Option<PathBuf>,
}

/// What a robot sorting session showed.
#[derive(Debug, Clone)]
pub struct ShownTrajectory {
    pub trajectory: Trajectory,
    pub table: Table,
    /// One per sample shown, in order.
    pub shown: Vec<ShownSample>,
}

impl ShownTrajectory {
    /// The return of the samples shown.
    pub fn total(&self) -> i32 {
        self.shown.last().map_or(0, |last| {
            self.trajectory.samples[..=last.sample].iter().map(|s| s.reward).sum()
        })
    }
}

impl Session {
    /// Reads the session in `dir`.
    pub fn open(dir: &Path) -> Result<Self, SessionError> {
        let meta = read_meta(dir)?;
        let mut recovered = Vec::new();
        if meta.status == Status::Recording {
            recovered.push(Recovery {
                file: dir.join(META_FILE),
                line: 0,
                message: "the recording was not finalised (the process was killed, crashed, \
                          or is still running); everything written before that is kept"
                    .to_owned(),
            });
        }
        let (steps, sorting) = match meta.task {
            Task::Robotaxi => {
                if meta.rewards.is_none() {
                    return Err(SessionError::Invalid {
                        file: dir.join(META_FILE),
                        problem: "a Robotaxi session needs `rewards`".to_owned(),
                    });
                }
                (read_steps(&dir.join(TIMELINE_FILE), &mut recovered)?, None)
            }
            Task::Sorting => (Vec::new(), Some(read_trajectory(dir, &mut recovered)?)),
        };
        let mut segments = Vec::new();
        while let Some(segment) = read_segment(dir, segments.len() + 1, &meta, &mut recovered)? {
            segments.push(segment);
        }
        let missing_reactions = missing_reactions(dir, segments.len(), &meta);
        let clock_samples =
            read_optional_jsonl(&dir.join(CLOCK_FILE), "clock samples", &mut recovered)?;
        let annotations = read_annotations(&dir.join(ANNOTATIONS_FILE))?;
        let proxy_path = dir.join(PROXY_FILE);
        let proxy_answers: Vec<ProxyAnswer> =
            read_optional_jsonl(&proxy_path, "answers", &mut recovered)?;
        if let Some(index) = proxy_answers.iter().position(|a| !a.is_valid()) {
            return Err(SessionError::Corrupt {
                file: proxy_path,
                line: index + 1,
                problem: "the ranking must name each object once".to_owned(),
            });
        }
        let updates =
            read_optional_jsonl(&dir.join(UPDATES_FILE), "belief updates", &mut recovered)?;
        Ok(Self {
            dir: dir.to_owned(),
            meta,
            steps,
            segments,
            clock_samples,
            annotations,
            proxy_answers,
            updates,
            sorting,
            recovered,
            reaction_rows: ReactionRows::Live,
            missing_reactions,
        })
    }

    /// Puts OpenFace's final rows in place of the live rows of every segment that has a
    /// final file (the clock alignment stays the live rows': the timestamps are the
    /// same); segments without one keep theirs, and training then leaves the session
    /// out ([`Session::untrainable`]).
    pub fn use_final_rows(&mut self) {
        self.reaction_rows = ReactionRows::Final;
        for segment in &mut self.segments {
            segment.use_final_rows();
        }
    }

    /// The session's name (its folder name).
    pub fn id(&self) -> &str {
        &self.meta.id
    }

    /// Steps shown, the initial field not counted (robot sorting: samples shown).
    pub fn step_count(&self) -> usize {
        match &self.sorting {
            Some(sorting) => sorting.shown.len(),
            None => self.steps.len().saturating_sub(1),
        }
    }

    /// All frames received, over every segment.
    pub fn frame_count(&self) -> usize {
        self.segments.iter().map(|s| s.rows.frames).sum()
    }

    /// The offset of the first segment: session time minus reaction time, which is
    /// how events are placed on the reaction clock.
    pub fn offset_s(&self) -> Option<f64> {
        self.segments.first().and_then(|s| s.alignment.offset_s())
    }
}

fn read_meta(dir: &Path) -> Result<SessionMeta, SessionError> {
    let path = dir.join(META_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(SessionError::NotASession { dir: dir.to_owned() });
        }
        Err(source) => return Err(SessionError::Read { path, source }),
    };
    let version: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| json_error(&path, &e))?;
    let found = version.get("format_version").and_then(serde_json::Value::as_u64);
    if found != Some(u64::from(FORMAT_VERSION)) {
        return Err(match found.and_then(|v| u32::try_from(v).ok()) {
            Some(found) => SessionError::Version { file: path, found, supported: FORMAT_VERSION },
            None => SessionError::Invalid {
                file: path,
                problem: "no format_version field (is this a session?)".to_owned(),
            },
        });
    }
    serde_json::from_str(&text).map_err(|e| json_error(&path, &e))
}

fn json_error(path: &Path, error: &serde_json::Error) -> SessionError {
    SessionError::Corrupt { file: path.to_owned(), line: error.line(), problem: error.to_string() }
}

fn read_steps(
    path: &Path,
    recovered: &mut Vec<Recovery>,
) -> Result<Vec<TimelineStep>, SessionError> {
    let steps: Vec<(usize, TimelineStep)> = read_jsonl(path, "steps", recovered)?;
    let corrupt = |line: usize, problem: String| SessionError::Corrupt {
        file: path.to_owned(),
        line,
        problem,
    };
    if steps.is_empty() {
        return Err(corrupt(1, "no steps: not even the initial field was recorded".to_owned()));
    }
    let mut previous_t = f64::NEG_INFINITY;
    for (index, (line, step)) in steps.iter().enumerate() {
        if step.step != index {
            return Err(corrupt(*line, format!("step {} where step {index} was due", step.step)));
        }
        if !step.t_s.is_finite() || step.t_s < previous_t {
            return Err(corrupt(*line, format!("time {} s is before the step before", step.t_s)));
        }
        previous_t = step.t_s;
        step.to_block().map_err(|problem| corrupt(*line, problem))?;
    }
    Ok(steps.into_iter().map(|(_, step)| step).collect())
}

/// A robot sorting session's trajectory (checked against its table) and the samples
/// shown, in order and each within the trajectory.
fn read_trajectory(
    dir: &Path,
    recovered: &mut Vec<Recovery>,
) -> Result<ShownTrajectory, SessionError> {
    let table = Table::read(&dir.join(TABLE_FILE)).map_err(|error| match error {
        TableError::Io { path, source } => SessionError::Read { path, source },
        TableError::Invalid { path, message } => {
            SessionError::Invalid { file: path, problem: message }
        }
    })?;
    let path = dir.join(TRAJECTORY_FILE);
    let trajectory = Trajectory::read(&path).map_err(|error| match error {
        TrajectoryError::Io { path, source } => SessionError::Read { path, source },
        TrajectoryError::Line { path, line, message } => {
            SessionError::Corrupt { file: path, line, problem: message }
        }
        TrajectoryError::File { path, message } => {
            SessionError::Invalid { file: path, problem: message }
        }
    })?;
    trajectory.check(&table).map_err(|(line, problem)| SessionError::Corrupt {
        file: path.clone(),
        line,
        problem,
    })?;
    let timeline = dir.join(TIMELINE_FILE);
    let lines: Vec<(usize, ShownSample)> = read_jsonl(&timeline, "samples", recovered)?;
    let mut previous: Option<ShownSample> = None;
    for &(line, shown) in &lines {
        let corrupt =
            |problem: String| SessionError::Corrupt { file: timeline.clone(), line, problem };
        if shown.sample >= trajectory.samples.len() {
            return Err(corrupt(format!(
                "sample {} is past the trajectory's {}",
                shown.sample,
                trajectory.samples.len()
            )));
        }
        if !shown.t_s.is_finite()
            || previous.is_some_and(|p| shown.t_s < p.t_s || shown.sample <= p.sample)
        {
            return Err(corrupt(format!(
                "sample {} at {} s does not follow the line before",
                shown.sample, shown.t_s
            )));
        }
        previous = Some(shown);
    }
    Ok(ShownTrajectory { trajectory, table, shown: lines.into_iter().map(|(_, s)| s).collect() })
}

/// The lines of a JSON Lines file with their 1-based numbers. A last line without its
/// line ending that does not parse was cut off mid-write: it is dropped with a note.
fn read_jsonl<T: DeserializeOwned>(
    path: &Path,
    what: &str,
    recovered: &mut Vec<Recovery>,
) -> Result<Vec<(usize, T)>, SessionError> {
    let bytes = std::fs::read(path)
        .map_err(|source| SessionError::Read { path: path.to_owned(), source })?;
    let mut items = Vec::new();
    for (line, text, last_unterminated) in lines(&bytes) {
        if text.trim_ascii().is_empty() {
            continue;
        }
        match serde_json::from_slice(text) {
            Ok(item) => items.push((line, item)),
            Err(_) if last_unterminated => {
                recovered.push(Recovery::torn(path, line, items.len(), what));
            }
            Err(error) => {
                return Err(SessionError::Corrupt {
                    file: path.to_owned(),
                    line,
                    problem: format!("not a valid line of {what}: {error}"),
                });
            }
        }
    }
    Ok(items)
}

fn read_optional_jsonl<T: DeserializeOwned>(
    path: &Path,
    what: &str,
    recovered: &mut Vec<Recovery>,
) -> Result<Vec<T>, SessionError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    Ok(read_jsonl(path, what, recovered)?.into_iter().map(|(_, item)| item).collect())
}

/// `(1-based line number, text without its line ending, whether it is the last line and
/// has no line ending)` for every line of `bytes`.
fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8], bool)> {
    let ends_with_newline = bytes.last().is_none_or(|&b| b == b'\n');
    let count = bytes.split(|&b| b == b'\n').count();
    bytes.split(|&b| b == b'\n').enumerate().filter_map(move |(index, line)| {
        let last_unterminated = !ends_with_newline && index + 1 == count;
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        (index + 1 < count || last_unterminated).then_some((index + 1, line, last_unterminated))
    })
}

fn read_annotations(path: &Path) -> Result<Option<Annotations>, SessionError> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(Some(Annotations::from_json(&text, &path.display().to_string())?)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(SessionError::Read { path: path.to_owned(), source }),
    }
}

/// Reads segment `number` once through, `None` when it does not exist.
fn read_segment(
    dir: &Path,
    number: usize,
    meta: &SessionMeta,
    recovered: &mut Vec<Recovery>,
) -> Result<Option<ReactionSegment>, SessionError> {
    let placing = match &meta.clock {
        ClockSetting::Given { offset_s } if number == 1 => Placing::Given { offset_s: *offset_s },
        ClockSetting::Given { .. } => Placing::Unknown,
        ClockSetting::Estimated { .. } => Placing::Estimated,
    };
    ReactionSegment::open(
        &dir.join(openface_file(number)),
        &dir.join(arrivals_file(number)),
        &dir.join(openface_final_file(number)),
        meta.face,
        placing,
        recovered,
    )
}

/// The reaction file after the `read` segments read, if the session should hold it: its
/// arrival times are there, or it is the first and the reactions were written whole
/// (imported or simulated) rather than as they arrived.
fn missing_reactions(dir: &Path, read: usize, meta: &SessionMeta) -> Option<PathBuf> {
    let next = read + 1;
    let written_whole = matches!(
        meta.reactions,
        ReactionOrigin::Imported { .. } | ReactionOrigin::Simulated { live: false, .. }
    );
    (dir.join(arrivals_file(next)).exists() || (read == 0 && written_whole))
        .then(|| dir.join(openface_file(next)))
}
