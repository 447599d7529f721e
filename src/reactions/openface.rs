//! OpenFace 2.x FeatureExtraction CSV: the header's column map, one-line parsing, files
//! read a line at a time or whole, and the writer the simulated observer uses.
//!
//! Columns are found by name after trimming spaces, never by position, so full 714-column
//! files, `-aus -pose` runs and files rewritten by other tools (`","` instead of `", "`,
//! CRLF line endings, no `face_id`) all read the same. Only the columns the feature
//! pipeline needs are parsed; the others are counted, so a row with the wrong number of
//! fields is still caught.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::sync::Arc;

use super::error::{LineProblem, ReactionsError};
use crate::report::counted;

/// Presence (classifier) columns in feature order.
pub const AU_C: [&str; 18] = [
    "AU01_c", "AU02_c", "AU04_c", "AU05_c", "AU06_c", "AU07_c", "AU09_c", "AU10_c", "AU12_c",
    "AU14_c", "AU15_c", "AU17_c", "AU20_c", "AU23_c", "AU25_c", "AU26_c", "AU28_c", "AU45_c",
];

/// Intensity (regression) columns in feature order; OpenFace has no `AU28_r`.
pub const AU_R: [&str; 17] = [
    "AU01_r", "AU02_r", "AU04_r", "AU05_r", "AU06_r", "AU07_r", "AU09_r", "AU10_r", "AU12_r",
    "AU14_r", "AU15_r", "AU17_r", "AU20_r", "AU23_r", "AU25_r", "AU26_r", "AU45_r",
];

/// The place of action unit `name` (`"AU12"`) among the intensity columns [`AU_R`]. In
/// a constant, a unit OpenFace measures no intensity of fails to compile.
pub const fn au_r(name: &str) -> usize {
    position(&AU_R, name)
}

/// The place of action unit `name` (`"AU45"`) among the presence columns [`AU_C`].
pub const fn au_c(name: &str) -> usize {
    position(&AU_C, name)
}

/// The place of the column `<name>_r` or `<name>_c` in `columns`.
const fn position(columns: &[&str], name: &str) -> usize {
    let name = name.as_bytes();
    let mut i = 0;
    while i < columns.len() {
        let column = columns[i].as_bytes();
        if column.len() == name.len() + 2 && column[name.len()] == b'_' {
            let mut j = 0;
            while j < name.len() && column[j] == name[j] {
                j += 1;
            }
            if j == name.len() {
                return i;
            }
        }
        i += 1;
    }
    panic!("OpenFace has no such action unit column");
}

/// Head pose: translation in mm, then rotation in radians.
pub const POSE: [&str; 6] = ["pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz"];

const FRAME: usize = 0;
const TIMESTAMP: usize = 1;
const CONFIDENCE: usize = 2;
const SUCCESS: usize = 3;
const FIRST_AU_C: usize = 4;
const FIRST_AU_R: usize = FIRST_AU_C + AU_C.len();
const FIRST_POSE: usize = FIRST_AU_R + AU_R.len();
/// How many columns the pipeline reads.
const NEEDED: usize = FIRST_POSE + POSE.len();
/// What a field the pipeline reads holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wanted {
    /// The needed column of this slot (slots follow the order of [`Frame`]'s fields).
    Slot(usize),
    FaceId,
}

/// The name of needed column `slot` (slots follow the order of [`Frame`]'s fields).
fn needed_name(slot: usize) -> &'static str {
    match slot {
        FRAME => "frame",
        TIMESTAMP => "timestamp",
        CONFIDENCE => "confidence",
        SUCCESS => "success",
        s if s < FIRST_AU_R => AU_C[s - FIRST_AU_C],
        s if s < FIRST_POSE => AU_R[s - FIRST_AU_R],
        s => POSE[s - FIRST_POSE],
    }
}

/// One OpenFace row, reduced to the values the feature pipeline uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// OpenFace's frame number (1-based in its output).
    pub frame: u64,
    /// Which tracked face the row is of (`face_id`; 0 in files without the column).
    /// `FaceLandmarkVidMulti` writes a row per face per frame.
    pub face_id: u32,
    /// Seconds since capture start.
    pub timestamp: f64,
    pub confidence: f64,
    /// Whether the face was tracked; untracked rows carry garbage values.
    pub success: bool,
    pub au_c: [f64; AU_C.len()],
    pub au_r: [f64; AU_R.len()],
    pub pose: [f64; 6],
}

/// Where the needed columns sit in the rows of one CSV, found from its header.
#[derive(Debug, Clone)]
pub struct Columns {
    source: Arc<str>,
    /// The fields read, by their position in a row, in row order; the others are only
    /// counted.
    wanted: Vec<(usize, Wanted)>,
    /// How many fields every row has.
    fields: usize,
}

impl Columns {
    /// Reads a header line; `source` names the file in errors (a path, or `<stdin>`).
    pub fn from_header(line: &str, source: &str) -> Result<Self, ReactionsError> {
        let line = line.strip_prefix('\u{feff}').unwrap_or(line);
        let line = line.trim_end_matches(['\r', '\n']);
        let mut wanted = Vec::new();
        let mut found = [false; NEEDED];
        let mut fields = 0;
        for (position, name) in line.split(',').enumerate() {
            fields += 1;
            let name = name.trim_matches([' ', '\t']);
            if name == "face_id" {
                // The last `face_id` column counts, as a dictionary of the names would.
                wanted.retain(|&(_, w)| w != Wanted::FaceId);
                wanted.push((position, Wanted::FaceId));
            }
            let slot = (0..NEEDED).find(|&s| needed_name(s) == name);
            match slot {
                Some(s) if found[s] => {
                    return Err(ReactionsError::DuplicateColumn {
                        file: source.to_owned(),
                        column: needed_name(s),
                    });
                }
                Some(s) => {
                    found[s] = true;
                    wanted.push((position, Wanted::Slot(s)));
                }
                None => {}
            }
        }
        let missing: Vec<&'static str> =
            (0..NEEDED).filter(|&s| !found[s]).map(needed_name).collect();
        if !missing.is_empty() {
            return Err(ReactionsError::MissingColumns { file: source.to_owned(), missing });
        }
        Ok(Self { source: source.into(), wanted, fields })
    }

    /// The name of the file these columns came from, as used in errors.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// How many fields every row must have.
    pub fn field_count(&self) -> usize {
        self.fields
    }

    /// Parses one data line (with or without its line ending); `line_number` is 1-based
    /// in the file, the header being line 1.
    pub fn parse(&self, line: &str, line_number: usize) -> Result<Frame, ReactionsError> {
        self.parse_fields(line.trim_end_matches(['\r', '\n']))
            .map_err(|problem| self.malformed(line_number, problem))
    }

    /// Parses one data line given as bytes, which need not be UTF-8.
    pub fn parse_bytes(&self, line: &[u8], line_number: usize) -> Result<Frame, ReactionsError> {
        let text = std::str::from_utf8(line)
            .map_err(|_| self.malformed(line_number, LineProblem::NotUtf8))?;
        self.parse(text, line_number)
    }

    fn malformed(&self, line: usize, problem: LineProblem) -> ReactionsError {
        ReactionsError::Malformed { file: self.source.to_string(), line, problem }
    }

    /// Reads the wanted fields, skipping the others a block of bytes at a time (a full
    /// OpenFace row has 714 fields, the pipeline reads 46 of them).
    fn parse_fields(&self, line: &str) -> Result<Frame, LineProblem> {
        let bytes = line.as_bytes();
        let wrong_count =
            || LineProblem::FieldCount { expected: self.fields, found: count_commas(bytes) + 1 };
        let mut values = [0.0; NEEDED];
        let mut frame_text = "";
        let mut face_id = 0;
        // The field at `position` starts at byte `start`.
        let (mut position, mut start) = (0, 0);
        for &(field, wanted) in &self.wanted {
            start = skip_fields(bytes, start, field - position).ok_or_else(wrong_count)?;
            position = field;
            let end =
                bytes[start..].iter().position(|&b| b == b',').map_or(bytes.len(), |n| start + n);
            // Commas are ASCII, so `start` and `end` are character boundaries.
            let text = line[start..end].trim_matches([' ', '\t']);
            match wanted {
                Wanted::FaceId => {
                    face_id = text.parse().map_err(|_| LineProblem::NotANumber {
                        column: "face_id",
                        text: text.chars().take(40).collect(),
                    })?;
                }
                Wanted::Slot(slot) => {
                    if slot == FRAME {
                        frame_text = text;
                    }
                    values[slot] = parse_number(text, needed_name(slot))?;
                }
            }
        }
        if position + 1 + count_commas(&bytes[start..]) != self.fields {
            return Err(wrong_count());
        }
        let frame = frame_number(values[FRAME])
            .ok_or_else(|| LineProblem::BadFrameNumber { text: frame_text.to_owned() })?;
        let mut au_c = [0.0; AU_C.len()];
        au_c.copy_from_slice(&values[FIRST_AU_C..FIRST_AU_R]);
        let mut au_r = [0.0; AU_R.len()];
        au_r.copy_from_slice(&values[FIRST_AU_R..FIRST_POSE]);
        let mut pose = [0.0; 6];
        pose.copy_from_slice(&values[FIRST_POSE..NEEDED]);
        Ok(Frame {
            frame,
            face_id,
            timestamp: values[TIMESTAMP],
            confidence: values[CONFIDENCE],
            // OpenFace writes 0 or 1; the midpoint keeps `1.0`-style rewrites working.
            success: values[SUCCESS] >= 0.5,
            au_c,
            au_r,
            pose,
        })
    }
}

/// The start of the field `skip` fields after the one starting at byte `start`, `None`
/// when the line ends first. Whole blocks of bytes are passed over by their comma count,
/// which the compiler turns into vector instructions.
fn skip_fields(bytes: &[u8], mut start: usize, mut skip: usize) -> Option<usize> {
    const BLOCK: usize = 32;
    while skip > 0 {
        let rest = bytes.get(start..)?;
        if rest.len() >= BLOCK {
            let commas = count_commas(&rest[..BLOCK]);
            if commas < skip {
                skip -= commas;
                start += BLOCK;
                continue;
            }
        }
        let comma = rest.iter().position(|&b| b == b',')?;
        start += comma + 1;
        skip -= 1;
    }
    Some(start)
}

#[expect(clippy::naive_bytecount, reason = "the compiler vectorises it; no crate for one loop")]
fn count_commas(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&b| b == b',').count()
}

fn parse_number(text: &str, column: &'static str) -> Result<f64, LineProblem> {
    let value: f64 = text
        .parse()
        .map_err(|_| LineProblem::NotANumber { column, text: text.chars().take(40).collect() })?;
    if value.is_finite() { Ok(value) } else { Err(LineProblem::NotFinite { column, value }) }
}

/// A frame number written as an integer (or an integral float by rewriting tools).
fn frame_number(value: f64) -> Option<u64> {
    // Beyond 2^53 integers are not exact in f64; no video has that many frames.
    let exact_limit = 9_007_199_254_740_992.0;
    (value >= 0.0 && value.fract() == 0.0 && value < exact_limit).then_some(value as u64)
}

/// A whole CSV read into frames: the rows of one face.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub frames: Vec<Frame>,
    /// The face kept (`face_id`) and how many rows of other faces were left out.
    pub face: u32,
    pub other_faces: usize,
    /// Set when the last line was cut off mid-row (the writer was stopped); the rows
    /// before it are kept.
    pub torn_final_line: Option<TornLine>,
}

/// A final line that was cut off mid-row and dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct TornLine {
    pub file: String,
    /// 1-based line number of the dropped line.
    pub line: usize,
    /// How many data rows before it were kept.
    pub rows_kept: usize,
    pub problem: LineProblem,
}

impl std::fmt::Display for TornLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: final line cut off mid-row ({}); dropped it and kept the {} rows before it",
            self.file, self.line, self.problem, self.rows_kept
        )
    }
}

impl Recording {
    /// What was left out of a file of several faces, for the user; `None` for one face.
    pub fn other_faces_note(&self, source: &str) -> Option<String> {
        other_faces_note(source, self.face, self.frames.len(), self.other_faces)
    }
}

/// What reading `source` kept of several faces (`kept` rows of `face`) and left out
/// (`other` rows of other faces); `None` when it held one face.
pub fn other_faces_note(source: &str, face: u32, kept: usize, other: usize) -> Option<String> {
    (other > 0).then(|| {
        format!(
            "{source}: several faces (face_id): kept face {face} ({}), left out {} of other faces",
            counted(kept, "row", "rows"),
            counted(other, "row", "rows")
        )
    })
}

/// Reads the rows of face `face` (`face_id`; 0 is the first face) of an OpenFace CSV.
pub fn read_csv(path: &Path, face: u32) -> Result<Recording, ReactionsError> {
    FrameReader::open(path, face)?.into_recording()
}

/// Parses a whole OpenFace CSV held in memory; `source` names it in errors.
///
/// Blank lines are skipped. A malformed line is an error, except a malformed last line
/// without a line ending, which is what a stopped writer leaves: it is dropped and
/// reported in [`Recording::torn_final_line`].
pub fn parse_csv(bytes: &[u8], source: &str) -> Result<Recording, ReactionsError> {
    parse_face_csv(bytes, source, 0)
}

/// [`parse_csv`] keeping the rows of face `face`: one person's rows are the model's
/// input, never two faces' rows read as consecutive frames (FEATURES.md).
pub fn parse_face_csv(bytes: &[u8], source: &str, face: u32) -> Result<Recording, ReactionsError> {
    FrameReader::new(bytes, source, face)?.into_recording()
}

/// The frames of one face of an OpenFace CSV, read a line at a time: memory holds one
/// line, whatever the file's length.
///
/// It yields the rows of face `face` in order, then an error if there were rows of other
/// faces only; after an error it yields nothing. Blank lines are skipped, and a malformed
/// last line without a line ending (what a stopped writer leaves) ends the frames and is
/// kept in [`FrameReader::torn_final_line`].
#[derive(Debug)]
pub struct FrameReader<R> {
    input: R,
    columns: Columns,
    face: u32,
    /// The current line, its buffer reused.
    line: Vec<u8>,
    /// 1-based number of the last line read.
    line_number: usize,
    kept: usize,
    other_faces: usize,
    torn_final_line: Option<TornLine>,
    finished: bool,
}

impl FrameReader<BufReader<File>> {
    /// Opens an OpenFace CSV file and reads its header.
    pub fn open(path: &Path, face: u32) -> Result<Self, ReactionsError> {
        let file = File::open(path)
            .map_err(|source| ReactionsError::Read { path: path.to_owned(), source })?;
        Self::new(BufReader::with_capacity(READ_BUFFER, file), &path.display().to_string(), face)
    }
}

/// Bytes read from a file at a time: a few of OpenFace's 714-column lines.
const READ_BUFFER: usize = 64 * 1024;

impl<R: BufRead> FrameReader<R> {
    /// Reads the header (the first line that is not blank); `source` names the input in
    /// errors (a path, or `<stdin>`).
    pub fn new(mut input: R, source: &str, face: u32) -> Result<Self, ReactionsError> {
        let mut line = Vec::new();
        let mut line_number = 0;
        loop {
            line.clear();
            if read_line(&mut input, &mut line, source)? == 0 {
                return Err(ReactionsError::NoHeader { file: source.to_owned() });
            }
            line_number += 1;
            if !line.trim_ascii().is_empty() {
                break;
            }
        }
        let header =
            std::str::from_utf8(without_newline(&line)).map_err(|_| ReactionsError::Malformed {
                file: source.to_owned(),
                line: line_number,
                problem: LineProblem::NotUtf8,
            })?;
        let columns = Columns::from_header(header, source)?;
        Ok(Self {
            input,
            columns,
            face,
            line,
            line_number,
            kept: 0,
            other_faces: 0,
            torn_final_line: None,
            finished: false,
        })
    }

    /// Reads the rest into a [`Recording`].
    pub fn into_recording(mut self) -> Result<Recording, ReactionsError> {
        let frames = self.by_ref().collect::<Result<Vec<_>, _>>()?;
        Ok(Recording {
            frames,
            face: self.face,
            other_faces: self.other_faces,
            torn_final_line: self.torn_final_line,
        })
    }

    /// The next frame of any face, `None` at the end of the input.
    fn next_row(&mut self) -> Option<Result<Frame, ReactionsError>> {
        loop {
            self.line.clear();
            match read_line(&mut self.input, &mut self.line, self.columns.source()) {
                Ok(0) => return None,
                Ok(_) => {}
                Err(error) => return Some(Err(error)),
            }
            self.line_number += 1;
            if self.line.trim_ascii().is_empty() {
                continue;
            }
            let ends_line = self.line.last() == Some(&b'\n');
            let text = without_newline(&self.line);
            return match self.columns.parse_bytes(text, self.line_number) {
                Err(ReactionsError::Malformed { problem, .. }) if !ends_line => {
                    self.torn_final_line = Some(TornLine {
                        file: self.columns.source().to_owned(),
                        line: self.line_number,
                        rows_kept: self.kept,
                        problem,
                    });
                    None
                }
                parsed => Some(parsed),
            };
        }
    }
}

impl<R> FrameReader<R> {
    /// The face whose rows are read.
    pub fn face(&self) -> u32 {
        self.face
    }

    /// Rows of the face read so far.
    pub fn kept(&self) -> usize {
        self.kept
    }

    /// Rows of other faces left out so far.
    pub fn other_faces(&self) -> usize {
        self.other_faces
    }

    /// The final line dropped because it was cut off mid-row, once the end is reached.
    pub fn torn_final_line(&self) -> Option<&TornLine> {
        self.torn_final_line.as_ref()
    }

    /// What was left out of a file of several faces, for the user; `None` for one face.
    pub fn other_faces_note(&self) -> Option<String> {
        other_faces_note(self.columns.source(), self.face, self.kept, self.other_faces)
    }
}

impl<R: BufRead> Iterator for FrameReader<R> {
    type Item = Result<Frame, ReactionsError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.finished {
            match self.next_row() {
                Some(Ok(frame)) if frame.face_id != self.face => self.other_faces += 1,
                Some(Ok(frame)) => {
                    self.kept += 1;
                    return Some(Ok(frame));
                }
                Some(Err(error)) => {
                    self.finished = true;
                    return Some(Err(error));
                }
                None => {
                    self.finished = true;
                    let only_other_faces = self.kept == 0 && self.other_faces > 0;
                    if only_other_faces && self.torn_final_line.is_none() {
                        return Some(Err(ReactionsError::NoSuchFace {
                            file: self.columns.source().to_owned(),
                            face: self.face,
                            other_rows: self.other_faces,
                        }));
                    }
                }
            }
        }
        None
    }
}

/// Appends the next line, with its line ending if it has one; 0 at the end of the input.
fn read_line(
    input: &mut impl BufRead,
    line: &mut Vec<u8>,
    source: &str,
) -> Result<usize, ReactionsError> {
    input
        .read_until(b'\n', line)
        .map_err(|error| ReactionsError::Read { path: source.into(), source: error })
}

fn without_newline(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\n").unwrap_or(line)
}

/// Writes frames as OpenFace's FeatureExtraction does with `-aus -pose`: `", "` between
/// fields and OpenFace's own precision for each column.
#[derive(Debug, Clone, Copy, Default)]
pub struct CsvWriter;

impl CsvWriter {
    /// Appends the header line (with its line ending).
    pub fn write_header(self, out: &mut String) {
        let names = ["frame", "face_id", "timestamp", "confidence", "success"]
            .into_iter()
            .chain(POSE)
            .chain(AU_R)
            .chain(AU_C);
        for (i, name) in names.enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            out.push_str(name);
        }
        out.push('\n');
    }

    /// Appends one row (with its line ending).
    pub fn write_row(self, out: &mut String, frame: &Frame) {
        // Writing to a String cannot fail.
        let _ = write!(out, "{}, {}, ", frame.frame, frame.face_id);
        push_fixed(out, frame.timestamp, 3);
        out.push_str(", ");
        push_fixed(out, frame.confidence, 2);
        out.push_str(if frame.success { ", 1" } else { ", 0" });
        for (i, &value) in frame.pose.iter().enumerate() {
            out.push_str(", ");
            push_fixed(out, value, if i < 3 { 1 } else { 3 });
        }
        for &value in frame.au_r.iter().chain(&frame.au_c) {
            out.push_str(", ");
            push_fixed(out, value, 2);
        }
        out.push('\n');
    }
}

/// OpenFace rows that come as numbers, one channel per column (an XDF or LSL stream
/// whose channel labels are OpenFace's column names), written as the CSV lines they
/// stand for, `", "` between fields as OpenFace writes them.
#[derive(Debug, Clone, Copy)]
pub struct ChannelRows {
    /// The channels are float32: each value is written as the shortest text of that
    /// float32 (`0.3`, not the `0.30000001192092896` of its f64).
    pub float32: bool,
}

impl ChannelRows {
    /// The header line of channels labelled `labels` (without a line ending).
    pub fn header(labels: &[&str]) -> String {
        labels.join(", ")
    }

    /// Appends the line of one sample's `values` (without a line ending).
    pub fn write_row(self, out: &mut String, values: &[f64]) {
        for (i, value) in values.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            // Writing to a String cannot fail.
            if self.float32 {
                let _ = write!(out, "{}", *value as f32);
            } else {
                let _ = write!(out, "{value}");
            }
        }
    }
}

/// Appends `value` rounded to `decimals` places, as C's `%.Nf` prints it.
///
/// Integer arithmetic instead of `format!` because the observer writes millions of
/// numbers; values beyond what an i64 holds at that scale fall back to `format!`.
fn push_fixed(out: &mut String, value: f64, decimals: u32) {
    let scale = 10_i64.pow(decimals);
    let scaled = (value * scale as f64).round();
    if !scaled.is_finite() || scaled.abs() >= 9.0e15 {
        let _ = write!(out, "{value:.prec$}", prec = decimals as usize);
        return;
    }
    let scaled = scaled as i64;
    // C prints the sign of small negatives that round to zero ("-0.000").
    if value < 0.0 {
        out.push('-');
    }
    let magnitude = scaled.unsigned_abs();
    let scale = scale.unsigned_abs();
    let _ = write!(out, "{}", magnitude / scale);
    if decimals > 0 {
        let _ = write!(out, ".{:0width$}", magnitude % scale, width = decimals as usize);
    }
}

#[cfg(test)]
#[expect(clippy::float_cmp, reason = "parsed decimals compare exactly with the same literals")]
mod tests {
    use super::*;

    fn header(sep: &str, face_id: bool) -> String {
        let mut names = vec!["frame"];
        if face_id {
            names.push("face_id");
        }
        names.extend(["timestamp", "confidence", "success", "gaze_0_x"]);
        names.extend(POSE);
        names.extend(AU_R);
        names.extend(AU_C);
        names.join(sep)
    }

    fn row(sep: &str, face_id: bool, frame: u32, success: u8, rx: f64) -> String {
        let mut fields = vec![frame.to_string()];
        if face_id {
            fields.push("0".into());
        }
        fields.push(format!("{:.3}", f64::from(frame - 1) / 30.0));
        fields.push("0.98".into());
        fields.push(success.to_string());
        fields.push("0.1".into());
        fields.extend(["10.5", "-3.2", "600.0"].map(String::from));
        fields.extend([format!("{rx}"), "0.02".into(), "-0.01".into()]);
        fields.extend((0..17).map(|i| format!("{:.2}", f64::from(i) * 0.25)));
        fields.extend((0..18).map(|i| if i % 2 == 0 { "1.00" } else { "0.00" }.to_owned()));
        fields.join(sep)
    }

    #[test]
    fn reads_columns_by_name_in_any_separator_style() {
        for (header_sep, row_sep) in [(", ", ", "), (", ", ","), (", ", ",  "), (",", ",")] {
            for face_id in [true, false] {
                let text = format!(
                    "{}\n{}\n",
                    header(header_sep, face_id),
                    row(row_sep, face_id, 7, 1, 0.125)
                );
                let recording = parse_csv(text.as_bytes(), "t.csv").unwrap();
                let frame = recording.frames[0];
                assert_eq!(frame.frame, 7, "{header_sep:?} {row_sep:?} {face_id}");
                assert!((frame.timestamp - 0.2).abs() < 1e-12);
                assert!(frame.success);
                assert_eq!(frame.pose, [10.5, -3.2, 600.0, 0.125, 0.02, -0.01]);
                assert_eq!(frame.au_r[16], 4.0);
                assert_eq!(frame.au_c[0], 1.0);
                assert_eq!(frame.au_c[1], 0.0);
                assert_eq!(recording.torn_final_line, None);
            }
        }
    }

    #[test]
    fn reads_crlf_files_and_a_final_line_without_ending() {
        let text = format!(
            "{}\r\n{}\r\n{}",
            header(", ", true),
            row(",", true, 1, 1, 0.0),
            row(",", true, 2, 0, 0.0)
        );
        let recording = parse_csv(text.as_bytes(), "t.csv").unwrap();
        assert_eq!(recording.frames.len(), 2);
        assert!(!recording.frames[1].success);
        assert_eq!(recording.torn_final_line, None);
    }

    #[test]
    fn keeps_rows_before_a_torn_final_line() {
        let full = row(", ", true, 3, 1, 0.0);
        let text = format!(
            "{}\n{}\n{}\n{}",
            header(", ", true),
            row(", ", true, 1, 1, 0.0),
            row(", ", true, 2, 1, 0.0),
            &full[..full.len() / 2]
        );
        let recording = parse_csv(text.as_bytes(), "cam.csv").unwrap();
        assert_eq!(recording.frames.len(), 2);
        let torn = recording.torn_final_line.unwrap();
        assert_eq!((torn.line, torn.rows_kept), (4, 2));
        let message = torn.to_string();
        assert!(message.starts_with("cam.csv:4: final line cut off"), "{message}");
    }

    #[test]
    fn a_malformed_line_inside_the_file_is_an_error_naming_file_and_line() {
        let good = row(", ", true, 1, 1, 0.0);
        let bad = good.replacen("0.98", "high", 1);
        let text = format!("{}\n{good}\n{bad}\n{good}\n", header(", ", true));
        let error = parse_csv(text.as_bytes(), "s.csv").unwrap_err().to_string();
        assert_eq!(error, "s.csv:3: column `confidence`: `high` is not a number");

        let short = format!("{}\n{}\n", header(", ", true), &good[..20]);
        let error = parse_csv(short.as_bytes(), "s.csv").unwrap_err().to_string();
        assert!(error.starts_with("s.csv:2: expected 47 fields"), "{error}");
    }

    #[test]
    fn a_face_with_no_rows_is_an_error_saying_what_the_rows_are() {
        let text = format!("{}\n{}\n", header(", ", true), row(", ", true, 1, 1, 0.0));
        let error = parse_face_csv(text.as_bytes(), "w.csv", 2).unwrap_err().to_string();
        assert_eq!(
            error,
            "w.csv: no rows of face 2 (`face_id`), only 1 row of other faces (--face picks the \
             face; 0 is the first)"
        );
        let header_only = format!("{}\n", header(", ", true));
        assert!(parse_face_csv(header_only.as_bytes(), "w.csv", 2).unwrap().frames.is_empty());
    }

    #[test]
    fn the_reader_yields_rows_as_it_reads_them_and_names_the_file_when_reading_fails() {
        /// The first `good` bytes of `text`, then an I/O error.
        struct Failing {
            text: Vec<u8>,
            good: usize,
        }
        impl std::io::Read for Failing {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                if self.good == 0 {
                    return Err(std::io::Error::other("device gone"));
                }
                let n = buf.len().min(self.good);
                buf[..n].copy_from_slice(&self.text[..n]);
                self.text.drain(..n);
                self.good -= n;
                Ok(n)
            }
        }
        let first = row(", ", true, 1, 1, 0.0);
        let text = format!("{}\n{first}\n{}\n", header(", ", true), row(", ", true, 2, 1, 0.0));
        let good = text.find(&first).unwrap() + first.len() + 1;
        let input = std::io::BufReader::with_capacity(16, Failing { text: text.into(), good });
        let mut frames = FrameReader::new(input, "cam.csv", 0).unwrap();
        assert_eq!(frames.next().unwrap().unwrap().frame, 1);
        assert_eq!(frames.kept(), 1);
        let error = frames.next().unwrap().unwrap_err();
        assert_eq!(error.to_string(), "cannot read cam.csv");
        assert!(frames.next().is_none(), "nothing after an error");
    }

    #[test]
    fn nan_and_infinity_are_rejected() {
        for bad in ["nan", "NaN", "inf", "-infinity"] {
            let line = row(", ", true, 1, 1, 0.0).replacen("600.0", bad, 1);
            let text = format!("{}\n{line}\n", header(", ", true));
            let error = parse_csv(text.as_bytes(), "n.csv").unwrap_err().to_string();
            assert!(error.starts_with("n.csv:2: column `pose_Tz`"), "{error}");
        }
    }

    #[test]
    fn a_missing_column_is_named_with_the_file() {
        let text = header(", ", true).replace("AU12_r, ", "");
        let error = Columns::from_header(&text, "trimmed.csv").unwrap_err();
        assert_eq!(
            error.to_string(),
            "trimmed.csv: missing column `AU12_r` (OpenFace's FeatureExtraction writes the AU \
             columns with -aus)"
        );
        let pose_only: String = header(", ", true)
            .split(", ")
            .filter(|name| !name.starts_with("AU") && *name != "success")
            .collect::<Vec<_>>()
            .join(", ");
        let error = Columns::from_header(&pose_only, "p.csv").unwrap_err();
        assert_eq!(
            error.to_string(),
            "p.csv: missing column `success` and 35 AU columns (not an OpenFace \
             FeatureExtraction CSV of a video or camera, which always has frame, timestamp, \
             confidence and success; it writes the AU columns with -aus and the pose columns \
             with -pose)"
        );
        let aus_only: String = header(", ", true)
            .split(", ")
            .filter(|name| !name.starts_with("pose_") && !name.starts_with("AU0"))
            .collect::<Vec<_>>()
            .join(", ");
        let error = Columns::from_header(&aus_only, "a.csv").unwrap_err();
        assert_eq!(
            error.to_string(),
            "a.csv: missing column `AU01_c` and 13 more AU columns, 6 pose columns (OpenFace's \
             FeatureExtraction writes the AU columns with -aus and the pose columns with -pose)"
        );
        let error = parse_csv(b"", "empty.csv").unwrap_err();
        assert_eq!(error.to_string(), "empty.csv: no header line (the file is empty)");
    }

    #[test]
    fn frame_numbers_must_be_non_negative_integers() {
        for (text, ok) in [("12", true), ("12.0", true), ("12.5", false), ("-1", false)] {
            let line = row(", ", true, 12, 1, 0.0).replacen("12", text, 1);
            let columns = Columns::from_header(&header(", ", true), "f.csv").unwrap();
            assert_eq!(columns.parse(&line, 2).is_ok(), ok, "{text}");
        }
    }

    #[test]
    fn the_writer_round_trips_through_the_reader() {
        let frame = Frame {
            frame: 42,
            face_id: 0,
            timestamp: 1.366_666,
            confidence: 0.976,
            success: true,
            au_c: [1.0; AU_C.len()],
            au_r: [2.346; AU_R.len()],
            pose: [-12.34, 5.0, 612.06, -0.0004, 0.1236, -0.05],
        };
        let mut text = String::new();
        CsvWriter.write_header(&mut text);
        CsvWriter.write_row(&mut text, &frame);
        assert!(text.starts_with("frame, face_id, timestamp, confidence, success, pose_Tx"));
        assert!(
            text.contains(
                "\n42, 0, 1.367, 0.98, 1, -12.3, 5.0, 612.1, -0.000, 0.124, -0.050, 2.35"
            )
        );
        let back = parse_csv(text.as_bytes(), "w.csv").unwrap().frames[0];
        assert_eq!(back.frame, 42);
        assert_eq!(back.pose, [-12.3, 5.0, 612.1, -0.0, 0.124, -0.05]);
        assert_eq!(back.au_r[0], 2.35);
    }
}
