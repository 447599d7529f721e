//! Opening a session folder: every file checked, a line cut off by a crash recovered
//! with a note saying what was dropped, a corrupt line elsewhere reported with its line.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::clock::{self, ClockEstimate};
use super::error::{Recovery, SessionError};
use super::format::{
    ANNOTATIONS_FILE, ARRIVALS_HEADER, Arrival, BeliefUpdateLine, CLOCK_FILE, ClockSample,
    ClockSetting, FORMAT_VERSION, LineKind, META_FILE, PROXY_FILE, ProxyAnswer, ReactionOrigin,
    ReactionRows, SessionMeta, ShownSample, Status, TABLE_FILE, TIMELINE_FILE, TRAJECTORY_FILE,
    Task, TimelineStep, UPDATES_FILE, arrivals_file, openface_file, openface_final_file,
};
use crate::reactions::ReactionsError;
use crate::reactions::annotations::Annotations;
use crate::reactions::openface::{Columns, Frame, parse_face_csv};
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

/// The reaction lines of one OpenFace run.
#[derive(Debug, Clone)]
pub struct ReactionSegment {
    pub file: PathBuf,
    pub frames: Vec<Frame>,
    /// When each frame arrived (session clock), for live recordings.
    pub arrivals: Vec<Option<f64>>,
    /// Lines marked unusable when they arrived.
    pub bad_lines: usize,
    /// Rows of faces other than the session's (`face_id`), kept in the file, left out here.
    pub other_faces: usize,
    pub alignment: Alignment,
    /// OpenFace's final (post-processed) version of the segment's rows, when it wrote
    /// one (`-aus`) and the recording kept it: the file and the session face's frames.
    pub final_rows: Option<FinalRows>,
}

/// OpenFace's final file of a segment.
#[derive(Debug, Clone)]
pub struct FinalRows {
    pub file: PathBuf,
    pub frames: Vec<Frame>,
}

/// How a segment's timestamps map onto the session clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Alignment {
    /// A known offset (import, generated session).
    Given { offset_s: f64 },
    /// Estimated from the arrival times.
    Estimated(ClockEstimate),
    /// No way to place the reactions (no arrival times and no given offset).
    Unknown,
}

impl Alignment {
    /// Session time minus reaction time, when known.
    pub fn offset_s(self) -> Option<f64> {
        match self {
            Self::Given { offset_s } => Some(offset_s),
            Self::Estimated(estimate) => Some(estimate.offset_s),
            Self::Unknown => None,
        }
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
            let Some(final_rows) = &segment.final_rows else { continue };
            let arrived: std::collections::HashMap<u64, Option<f64>> = segment
                .frames
                .iter()
                .zip(&segment.arrivals)
                .map(|(frame, arrival)| (frame.frame, *arrival))
                .collect();
            segment.arrivals = final_rows
                .frames
                .iter()
                .map(|f| arrived.get(&f.frame).copied().flatten())
                .collect();
            segment.frames = final_rows.frames.clone();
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
        self.segments.iter().map(|s| s.frames.len()).sum()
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
                recovered.push(torn(path, line, items.len(), what));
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

/// The note for a dropped, cut-off last line.
fn torn(path: &Path, line: usize, kept: usize, what: &str) -> Recovery {
    Recovery {
        file: path.to_owned(),
        line,
        message: format!(
            "the last line was cut off mid-write (the recording stopped); dropped it and kept \
             the {kept} {what} before it"
        ),
    }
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

/// Reads segment `number`, `None` when it does not exist.
fn read_segment(
    dir: &Path,
    number: usize,
    meta: &SessionMeta,
    recovered: &mut Vec<Recovery>,
) -> Result<Option<ReactionSegment>, SessionError> {
    let path = dir.join(openface_file(number));
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SessionError::Read { path, source }),
    };
    let arrivals_path = dir.join(arrivals_file(number));
    let arrivals = read_arrivals(&arrivals_path, recovered)?;
    let source = path.display().to_string();
    let mut columns: Option<Columns> = None;
    let mut segment = ReactionSegment {
        file: path.clone(),
        frames: Vec::new(),
        arrivals: Vec::new(),
        bad_lines: 0,
        other_faces: 0,
        alignment: Alignment::Unknown,
        final_rows: read_final(dir, number, meta)?,
    };
    let mut last_line = 0;
    for (line, text, last_unterminated) in lines(&bytes) {
        last_line = line;
        if text.trim_ascii().is_empty() {
            continue;
        }
        let arrival = arrivals.as_ref().and_then(|a| a.get(line - 1).copied().flatten());
        match arrival.map(|a| a.kind) {
            Some(LineKind::Bad) => {
                segment.bad_lines += 1;
                continue;
            }
            Some(LineKind::Header) if columns.is_some() => continue,
            _ => {}
        }
        let Some(columns) = &columns else {
            if last_unterminated {
                recovered.push(torn(&path, line, 0, "frames"));
                break;
            }
            let header = std::str::from_utf8(text).map_err(|_| SessionError::Corrupt {
                file: path.clone(),
                line,
                problem: "the header line is not UTF-8 text".to_owned(),
            })?;
            columns = Some(Columns::from_header(header, &source)?);
            continue;
        };
        match columns.parse_bytes(text, line) {
            Ok(frame) if frame.face_id != meta.face => segment.other_faces += 1,
            Ok(frame) => {
                segment.frames.push(frame);
                segment.arrivals.push(arrival.map(|a| a.arrival_s));
            }
            Err(ReactionsError::Malformed { .. }) if last_unterminated => {
                recovered.push(torn(&path, line, segment.frames.len(), "frames"));
            }
            Err(error) => return Err(error.into()),
        }
    }
    if let Some(arrivals) = &arrivals {
        let missing = segment.arrivals.iter().filter(|a| a.is_none()).count();
        if missing > 0 {
            recovered.push(Recovery {
                file: arrivals_path.clone(),
                line: 0,
                message: format!(
                    "{missing} frames at the end have no arrival time (the recording stopped \
                     between writing a line and its time); they are kept"
                ),
            });
        }
        if arrivals.len() > last_line {
            recovered.push(Recovery {
                file: arrivals_path,
                line: last_line + 2,
                message: "arrival times past the end of the reaction lines are ignored".to_owned(),
            });
        }
    }
    segment.alignment = alignment(meta, number, &segment);
    Ok(Some(segment))
}

/// Segment `number`'s final file, `None` when there is none.
fn read_final(
    dir: &Path,
    number: usize,
    meta: &SessionMeta,
) -> Result<Option<FinalRows>, SessionError> {
    let file = dir.join(openface_final_file(number));
    let bytes = match std::fs::read(&file) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SessionError::Read { path: file, source }),
    };
    let recording = parse_face_csv(&bytes, &file.display().to_string(), meta.face)?;
    Ok(Some(FinalRows { file, frames: recording.frames }))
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

fn alignment(meta: &SessionMeta, number: usize, segment: &ReactionSegment) -> Alignment {
    match &meta.clock {
        ClockSetting::Given { offset_s } if number == 1 => Alignment::Given { offset_s: *offset_s },
        ClockSetting::Given { .. } => Alignment::Unknown,
        ClockSetting::Estimated { .. } => {
            let pairs = segment
                .frames
                .iter()
                .zip(&segment.arrivals)
                .filter_map(|(frame, arrival)| arrival.map(|a| (a, frame.timestamp)));
            clock::estimate(pairs).map_or(Alignment::Unknown, Alignment::Estimated)
        }
    }
}

/// The rows of `arrivals.csv` indexed by CSV line (line 1 at index 0), `None` when the
/// session has no such file.
fn read_arrivals(
    path: &Path,
    recovered: &mut Vec<Recovery>,
) -> Result<Option<Vec<Option<Arrival>>>, SessionError> {
    let bytes = match std::fs::read(path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SessionError::Read { path: path.to_owned(), source }),
    };
    let mut rows: Vec<Option<Arrival>> = Vec::new();
    let mut kept = 0;
    for (line, text, last_unterminated) in lines(&bytes) {
        let corrupt =
            |problem: String| SessionError::Corrupt { file: path.to_owned(), line, problem };
        let text = std::str::from_utf8(text).map_err(|_| corrupt("not UTF-8 text".to_owned()))?;
        if line == 1 {
            if text != ARRIVALS_HEADER && !last_unterminated {
                return Err(corrupt(format!("expected the header `{ARRIVALS_HEADER}`")));
            }
            continue;
        }
        if text.trim().is_empty() {
            continue;
        }
        match Arrival::parse(text) {
            Ok(arrival) if arrival.line > 0 && arrival.line <= 100_000_000 => {
                if rows.len() < arrival.line {
                    rows.resize(arrival.line, None);
                }
                rows[arrival.line - 1] = Some(arrival);
                kept += 1;
            }
            Ok(arrival) => {
                return Err(corrupt(format!("line number {} is out of range", arrival.line)));
            }
            Err(_) if last_unterminated => recovered.push(torn(path, line, kept, "arrival times")),
            Err(problem) => return Err(corrupt(problem)),
        }
    }
    Ok(Some(rows))
}
