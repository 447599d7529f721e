//! One reaction segment of a session (one OpenFace run): its CSV read a line at a time
//! beside its arrival times, summarised when the session is opened, and read again
//! frame by frame by whoever needs the frames (training, replay, export).
//!
//! Opening holds one line of each file, never the frames, whatever the recording's
//! length; only a live recording's `(arrival, timestamp)` pairs, 16 bytes a frame, are
//! kept until the segment's clock offset (a median) and its live span are worked out.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

use super::clock::{self, ClockEstimate};
use super::error::{Recovery, SessionError};
use super::format::{ARRIVALS_HEADER, Arrival, LineKind};
use crate::reactions::ReactionsError;
use crate::reactions::openface::{Columns, Frame, FrameReader};

/// How much later than the least delayed line of its segment a reaction line may arrive
/// and still count as arrived live (OpenFace writes each frame as it is captured).
pub const LIVE_DELAY_S: f64 = 1.0;

/// Bytes read from a reaction file at a time: a few of OpenFace's 714-column lines.
const READ_BUFFER: usize = 64 * 1024;

/// The reaction lines of one OpenFace run, summarised; [`ReactionSegment::frames`]
/// reads the frames themselves.
#[derive(Debug, Clone)]
pub struct ReactionSegment {
    pub file: PathBuf,
    /// The rows in use: as received (live, as opened) or OpenFace's final file's
    /// ([`Session::use_final_rows`](super::Session::use_final_rows)).
    pub rows: Rows,
    /// Lines marked unusable when they arrived.
    pub bad_lines: usize,
    /// Rows of faces other than the session's (`face_id`), kept in the file, left out here.
    pub other_faces: usize,
    pub alignment: Alignment,
    /// OpenFace's final (post-processed) version of the segment's rows, when it wrote
    /// one (`-aus`) and the recording kept it.
    pub final_rows: Option<FinalRows>,
    /// How the live rows arrived, when their arrival times are known.
    pub arrived: Option<Arrived>,
    arrivals_file: PathBuf,
    face: u32,
    reads_final: bool,
}

/// How many frames of the session's face a reaction file gives, and where they start
/// and end.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rows {
    pub frames: usize,
    /// The first frame's number and timestamp.
    pub first: Option<(u64, f64)>,
    /// The last frame's timestamp.
    pub last_timestamp: Option<f64>,
}

impl Rows {
    fn push(&mut self, frame: &Frame) {
        self.frames += 1;
        self.first.get_or_insert((frame.frame, frame.timestamp));
        self.last_timestamp = Some(frame.timestamp);
    }

    /// The first and the last frame's timestamps.
    pub fn span(&self) -> Option<(f64, f64)> {
        Some((self.first?.1, self.last_timestamp?))
    }

    /// Whether both start with the same frame, number and timestamp bit for bit.
    pub fn same_first(&self, other: &Self) -> bool {
        let key = |rows: &Self| rows.first.map(|(frame, t)| (frame, t.to_bits()));
        key(self).is_some() && key(self) == key(other)
    }
}

/// OpenFace's final file of a segment.
#[derive(Debug, Clone)]
pub struct FinalRows {
    pub file: PathBuf,
    pub rows: Rows,
}

/// How a segment's live rows arrived: from their `(arrival, timestamp)` pairs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrived {
    /// Frames with an arrival time.
    pub frames: usize,
    /// OpenFace time spanned by the frames that arrived within [`LIVE_DELAY_S`] of the
    /// least delayed one, and by all of them.
    pub live_s: f64,
    pub stamped_s: f64,
    pub first_arrival_s: f64,
    pub last_arrival_s: f64,
}

impl Arrived {
    /// `None` without pairs.
    fn of(pairs: &[(f64, f64)]) -> Option<Self> {
        let offset = pairs.iter().map(|(a, t)| a - t).min_by(f64::total_cmp)?;
        let span = |times: &mut dyn Iterator<Item = f64>| {
            let (low, high) =
                times.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), t| (l.min(t), h.max(t)));
            (high - low).max(0.0)
        };
        let live_s =
            span(&mut pairs.iter().filter(|(a, t)| a - t - offset <= LIVE_DELAY_S).map(|p| p.1));
        let stamped_s = span(&mut pairs.iter().map(|p| p.1));
        let (first_arrival_s, last_arrival_s) = pairs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &(a, _)| (l.min(a), h.max(a)));
        Some(Self { frames: pairs.len(), live_s, stamped_s, first_arrival_s, last_arrival_s })
    }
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

/// How a segment is placed in time when it is opened.
#[derive(Debug, Clone, Copy)]
pub enum Placing {
    Given { offset_s: f64 },
    Estimated,
    Unknown,
}

impl ReactionSegment {
    /// Reads the segment whose CSV is `file` (its arrival times in `arrivals_file`, its
    /// final rows in `final_file`, either possibly absent) once through, keeping the
    /// rows of face `face`; `None` when there is no `file`. What had to be left out is
    /// added to `recovered`.
    pub fn open(
        file: &Path,
        arrivals_file: &Path,
        final_file: &Path,
        face: u32,
        placing: Placing,
        recovered: &mut Vec<Recovery>,
    ) -> Result<Option<Self>, SessionError> {
        let Some(mut reader) = SegmentReader::open(file, arrivals_file, face)? else {
            return Ok(None);
        };
        let final_rows = read_final(final_file, face)?;
        let mut rows = Rows::default();
        let mut pairs = Vec::new();
        while let Some((frame, arrival)) = reader.next_frame()? {
            rows.push(&frame);
            if let Some(arrival) = arrival {
                pairs.push((arrival, frame.timestamp));
            }
        }
        let (bad_lines, other_faces) = (reader.bad_lines, reader.other_faces);
        recovered.extend(reader.finish()?);
        let alignment = match placing {
            Placing::Given { offset_s } => Alignment::Given { offset_s },
            Placing::Estimated => clock::estimate(pairs.iter().copied())
                .map_or(Alignment::Unknown, Alignment::Estimated),
            Placing::Unknown => Alignment::Unknown,
        };
        Ok(Some(Self {
            file: file.to_owned(),
            rows,
            bad_lines,
            other_faces,
            alignment,
            final_rows,
            arrived: Arrived::of(&pairs),
            arrivals_file: arrivals_file.to_owned(),
            face,
            reads_final: false,
        }))
    }

    /// Puts the final file's rows in place of the live rows, when there is one.
    pub fn use_final_rows(&mut self) {
        if let Some(final_rows) = &self.final_rows {
            self.rows = final_rows.rows;
            self.reads_final = true;
        }
    }

    /// The frames of [`ReactionSegment::rows`], read again from their file a line at a
    /// time.
    pub fn frames(&self) -> Result<SegmentFrames, SessionError> {
        match (&self.final_rows, self.reads_final) {
            (Some(final_rows), true) => {
                let file = open_file(&final_rows.file)?;
                let source = final_rows.file.display().to_string();
                Ok(SegmentFrames::Final(Box::new(FrameReader::new(file, &source, self.face)?)))
            }
            _ => SegmentReader::open(&self.file, &self.arrivals_file, self.face)?
                .map(|reader| SegmentFrames::Live(Box::new(reader)))
                .ok_or_else(|| SessionError::Read {
                    path: self.file.clone(),
                    source: std::io::ErrorKind::NotFound.into(),
                }),
        }
    }
}

/// The frames of one segment, read a line at a time.
#[derive(Debug)]
pub enum SegmentFrames {
    Live(Box<SegmentReader>),
    Final(Box<FrameReader<BufReader<File>>>),
}

impl Iterator for SegmentFrames {
    type Item = Result<Frame, SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Self::Live(reader) => reader.next_frame().transpose().map(|row| row.map(|(f, _)| f)),
            Self::Final(reader) => reader.next().map(|row| row.map_err(SessionError::from)),
        }
    }
}

/// `None` when `path` does not exist.
fn open_optional(path: &Path) -> Result<Option<BufReader<File>>, SessionError> {
    match File::open(path) {
        Ok(file) => Ok(Some(BufReader::with_capacity(READ_BUFFER, file))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(SessionError::Read { path: path.to_owned(), source }),
    }
}

fn open_file(path: &Path) -> Result<BufReader<File>, SessionError> {
    File::open(path)
        .map(|file| BufReader::with_capacity(READ_BUFFER, file))
        .map_err(|source| SessionError::Read { path: path.to_owned(), source })
}

/// The rows of a segment's final file, `None` when there is none.
fn read_final(path: &Path, face: u32) -> Result<Option<FinalRows>, SessionError> {
    let Some(input) = open_optional(path)? else { return Ok(None) };
    let mut rows = Rows::default();
    for frame in FrameReader::new(input, &path.display().to_string(), face)? {
        rows.push(&frame?);
    }
    Ok(Some(FinalRows { file: path.to_owned(), rows }))
}

/// The next line of `input` into `line` (cleared first): `None` at the end, else
/// whether it ended with a line ending.
fn next_line(
    input: &mut impl BufRead,
    line: &mut Vec<u8>,
    path: &Path,
) -> Result<Option<bool>, SessionError> {
    line.clear();
    match input.read_until(b'\n', line) {
        Ok(0) => Ok(None),
        Ok(_) => Ok(Some(line.last() == Some(&b'\n'))),
        Err(source) => Err(SessionError::Read { path: path.to_owned(), source }),
    }
}

/// A line without its line ending (`\n` or `\r\n`).
fn without_line_ending(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// The frames of one face in a segment's CSV, each with its arrival time; lines marked
/// bad when they arrived and headers written again are skipped. A malformed last line
/// without a line ending (what a stopped writer leaves) ends the frames with a note.
#[derive(Debug)]
pub struct SegmentReader {
    path: PathBuf,
    source: String,
    input: BufReader<File>,
    line: Vec<u8>,
    line_number: usize,
    columns: Option<Columns>,
    arrivals: Option<ArrivalReader>,
    face: u32,
    bad_lines: usize,
    other_faces: usize,
    kept: usize,
    without_arrival: usize,
    torn: Option<Recovery>,
    done: bool,
}

impl SegmentReader {
    /// `None` when there is no CSV at `path`.
    fn open(path: &Path, arrivals: &Path, face: u32) -> Result<Option<Self>, SessionError> {
        let Some(input) = open_optional(path)? else { return Ok(None) };
        Ok(Some(Self {
            path: path.to_owned(),
            source: path.display().to_string(),
            input,
            line: Vec::new(),
            line_number: 0,
            columns: None,
            arrivals: ArrivalReader::open(arrivals)?,
            face,
            bad_lines: 0,
            other_faces: 0,
            kept: 0,
            without_arrival: 0,
            torn: None,
            done: false,
        }))
    }

    /// The next frame of the face and when it arrived; after an error, nothing.
    fn next_frame(&mut self) -> Result<Option<(Frame, Option<f64>)>, SessionError> {
        let next = self.read_frame();
        if next.is_err() {
            self.done = true;
        }
        next
    }

    fn read_frame(&mut self) -> Result<Option<(Frame, Option<f64>)>, SessionError> {
        while !self.done {
            let Some(terminated) = next_line(&mut self.input, &mut self.line, &self.path)? else {
                self.done = true;
                break;
            };
            self.line_number += 1;
            let line = self.line_number;
            let text = without_line_ending(&self.line);
            if text.trim_ascii().is_empty() {
                continue;
            }
            let arrival = match &mut self.arrivals {
                Some(arrivals) => arrivals.of_line(line)?,
                None => None,
            };
            match arrival.map(|a| a.kind) {
                Some(LineKind::Bad) => {
                    self.bad_lines += 1;
                    continue;
                }
                Some(LineKind::Header) if self.columns.is_some() => continue,
                _ => {}
            }
            let Some(columns) = &self.columns else {
                if !terminated {
                    self.torn = Some(Recovery::torn(&self.path, line, 0, "frames"));
                    self.done = true;
                    break;
                }
                let header = std::str::from_utf8(text).map_err(|_| SessionError::Corrupt {
                    file: self.path.clone(),
                    line,
                    problem: "the header line is not UTF-8 text".to_owned(),
                })?;
                self.columns = Some(Columns::from_header(header, &self.source)?);
                continue;
            };
            match columns.parse_bytes(text, line) {
                Ok(frame) if frame.face_id != self.face => self.other_faces += 1,
                Ok(frame) => {
                    self.kept += 1;
                    if arrival.is_none() && self.arrivals.is_some() {
                        self.without_arrival += 1;
                    }
                    return Ok(Some((frame, arrival.map(|a| a.arrival_s))));
                }
                Err(ReactionsError::Malformed { .. }) if !terminated => {
                    self.torn = Some(Recovery::torn(&self.path, line, self.kept, "frames"));
                }
                Err(error) => return Err(error.into()),
            }
        }
        Ok(None)
    }

    /// Reads the rest of the arrival times; the notes of what was left out: the
    /// arrival times' torn last line, the CSV's, frames without an arrival time, and
    /// arrival times past the CSV's end.
    fn finish(mut self) -> Result<Vec<Recovery>, SessionError> {
        let Some(mut arrivals) = self.arrivals.take() else {
            return Ok(self.torn.into_iter().collect());
        };
        let last_line = self.line_number;
        let last_named = arrivals.rest()?;
        let mut notes: Vec<Recovery> = arrivals.torn.take().into_iter().chain(self.torn).collect();
        if self.without_arrival > 0 {
            notes.push(Recovery {
                file: arrivals.path.clone(),
                line: 0,
                message: format!(
                    "{} frames at the end have no arrival time (the recording stopped between \
                     writing a line and its time); they are kept",
                    self.without_arrival
                ),
            });
        }
        if last_named > last_line {
            notes.push(Recovery {
                file: arrivals.path,
                line: last_line + 2,
                message: "arrival times past the end of the reaction lines are ignored".to_owned(),
            });
        }
        Ok(notes)
    }
}

/// The rows of a segment's `arrivals.csv`, read a line at a time as the CSV's lines
/// ask for them: they are written in line order.
#[derive(Debug)]
struct ArrivalReader {
    path: PathBuf,
    input: BufReader<File>,
    line: Vec<u8>,
    line_number: usize,
    /// The next row, not yet asked for.
    pending: Option<Arrival>,
    /// The greatest CSV line a row named so far.
    last_named: usize,
    kept: usize,
    torn: Option<Recovery>,
    done: bool,
}

impl ArrivalReader {
    /// `None` when the segment has no such file.
    fn open(path: &Path) -> Result<Option<Self>, SessionError> {
        Ok(open_optional(path)?.map(|input| Self {
            path: path.to_owned(),
            input,
            line: Vec::new(),
            line_number: 0,
            pending: None,
            last_named: 0,
            kept: 0,
            torn: None,
            done: false,
        }))
    }

    /// The arrival of CSV line `line`, if it has one; rows of lines before it that were
    /// never asked for (blank lines) are passed over.
    fn of_line(&mut self, line: usize) -> Result<Option<Arrival>, SessionError> {
        loop {
            if self.pending.is_none() {
                self.pending = self.next_row()?;
            }
            match self.pending {
                Some(arrival) if arrival.line < line => self.pending = None,
                Some(arrival) if arrival.line == line => return Ok(self.pending.take()),
                _ => return Ok(None),
            }
        }
    }

    /// Reads every row left; the greatest CSV line named.
    fn rest(&mut self) -> Result<usize, SessionError> {
        self.pending = None;
        while self.next_row()?.is_some() {}
        Ok(self.last_named)
    }

    fn next_row(&mut self) -> Result<Option<Arrival>, SessionError> {
        while !self.done {
            let Some(terminated) = next_line(&mut self.input, &mut self.line, &self.path)? else {
                self.done = true;
                break;
            };
            self.line_number += 1;
            let line = self.line_number;
            let corrupt =
                |problem: String| SessionError::Corrupt { file: self.path.clone(), line, problem };
            let text = std::str::from_utf8(without_line_ending(&self.line))
                .map_err(|_| corrupt("not UTF-8 text".to_owned()))?;
            if line == 1 {
                if text != ARRIVALS_HEADER && terminated {
                    return Err(corrupt(format!("expected the header `{ARRIVALS_HEADER}`")));
                }
                continue;
            }
            if text.trim().is_empty() {
                continue;
            }
            match Arrival::parse(text) {
                Ok(arrival) if arrival.line > 0 && arrival.line <= 100_000_000 => {
                    if arrival.line <= self.last_named {
                        return Err(corrupt(format!(
                            "line number {} after line {} (arrival times are written in line \
                             order)",
                            arrival.line, self.last_named
                        )));
                    }
                    self.last_named = arrival.line;
                    self.kept += 1;
                    return Ok(Some(arrival));
                }
                Ok(arrival) => {
                    return Err(corrupt(format!("line number {} is out of range", arrival.line)));
                }
                Err(_) if !terminated => {
                    self.torn = Some(Recovery::torn(&self.path, line, self.kept, "arrival times"));
                    self.done = true;
                }
                Err(problem) => return Err(corrupt(problem)),
            }
        }
        Ok(None)
    }
}
