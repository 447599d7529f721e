//! A session as one XDF file, and a LabRecorder file as a session.
//!
//! ```text
//! stream 1 OpenFace          float32, one channel per OpenFace column read, at the
//!                            source's rate; stamped when captured, on the session clock
//! stream 2 empathic-events   Markers: one string channel of JSON markers (markers.rs);
//!                            desc/acquisition holds session.json, annotations, proxy answers
//! stream 3 empathic-trajectory  robot sorting: the samples shown (joints, gripper, reward)
//! stream 4 empathic-belief   the belief over the six rankings and its entropy after each
//!                            update (sessions that learned online)
//! stream 5 empathic-mapping  at each pickup taken into the belief, its step and the
//!                            mapping's class probabilities (updates.jsonl)
//! ```
//! Every stream of a file we write is on the session clock, so its ClockOffset chunks
//! (one per 5 s) say 0. Importing reads the OpenFace stream (found by its channel
//! labels) and the marker stream of a file LabRecorder recorded beside empathic's LSL
//! outlet, or of an exported session, applies the clock offsets as pyxdf does, and keeps
//! the file's other streams untouched in `extra.xdf` beside the session.

use std::path::{Path, PathBuf};

use super::clock;
use super::error::SessionError;
use super::format::{
    ARRIVALS_HEADER, Arrival, BeliefUpdateLine, ClockSetting, EndNote, LineKind, ProxyAnswer,
    ReactionOrigin, SessionMeta, Status, Task, TimelineStep, UPDATES_FILE, round_us,
};
use super::markers::{Marker, session_markers};
use super::name;
use super::open::Session;
use super::recorder::{
    Contents, ReactionFiles, SessionParts, SessionShown, append_proxy_answer, write_session,
};
use super::segment::Alignment;
use crate::reactions::annotations::Annotations;
use crate::reactions::openface::{AU_C, AU_R, ChannelRows, Frame, POSE, parse_face_csv};
use crate::report::counted;
use crate::robotaxi::planner::RewardMapping;
use crate::xdf::{
    self, ChannelFormat, Element, Sample, StreamInfo, Values, XdfFile, XdfStream, XdfWriter,
};

pub const OPENFACE_STREAM: &str = "OpenFace";
pub const EVENTS_STREAM: &str = "empathic-events";
pub const TRAJECTORY_STREAM: &str = "empathic-trajectory";
pub const BELIEF_STREAM: &str = "empathic-belief";
pub const MAPPING_STREAM: &str = "empathic-mapping";
/// The mapping's classes, in the order of its outputs.
const MAPPING_CLASSES: [&str; 3] = ["P(-5)", "P(-1)", "P(+6)"];
/// The file an import keeps the other streams of a LabRecorder file in.
pub const EXTRA_FILE: &str = "extra.xdf";
/// Seconds between the ClockOffset chunks of an exported stream.
const CLOCK_OFFSET_EVERY_S: f64 = 5.0;
/// Samples per Samples chunk of an exported stream.
const CHUNK_SAMPLES: usize = 512;

const OPENFACE_ID: u32 = 1;
const EVENTS_ID: u32 = 2;
const TRAJECTORY_ID: u32 = 3;
const BELIEF_ID: u32 = 4;
const MAPPING_ID: u32 = 5;

/// The OpenFace columns a session keeps, in OpenFace's own order, with their units.
pub fn openface_channels() -> Vec<(&'static str, &'static str)> {
    let mut channels = vec![
        ("frame", ""),
        ("face_id", ""),
        ("timestamp", "seconds"),
        ("confidence", ""),
        ("success", ""),
    ];
    channels.extend(
        POSE.iter()
            .enumerate()
            .map(|(i, &name)| (name, if i < 3 { "millimeters" } else { "radians" })),
    );
    channels.extend(AU_R.iter().map(|&name| (name, "")));
    channels.extend(AU_C.iter().map(|&name| (name, "")));
    channels
}

/// A frame's values in the order of [`openface_channels`].
fn frame_values(frame: &Frame) -> Vec<f64> {
    let mut values = vec![
        frame.frame as f64,
        f64::from(frame.face_id),
        frame.timestamp,
        frame.confidence,
        f64::from(u8::from(frame.success)),
    ];
    values.extend(frame.pose.iter().chain(&frame.au_r).chain(&frame.au_c));
    values
}

/// The label of the belief channel of ranking `ranking`.
fn ranking_label(ranking: RewardMapping) -> String {
    format!(
        "passenger {} roadblock {} parked car {}",
        ranking.passenger, ranking.roadblock, ranking.parked_car
    )
}

/// The whole session as an XDF file.
pub fn export(session: &Session) -> Result<Vec<u8>, SessionError> {
    let meta = &session.meta;
    let write_error =
        |source: std::io::Error| SessionError::Write { path: session.dir.clone(), source };
    let mut header = Element::new("info")
        .with("software", super::format::TOOL_VERSION)
        .with("session", &meta.id)
        .with("participant", &meta.participant);
    if let Some(started) = &meta.started_at {
        header = header.with("datetime", started);
    }
    let mut writer = XdfWriter::new(Vec::new(), &header).map_err(write_error)?;
    let mut streams: Vec<(u32, Vec<Sample>)> = Vec::new();

    if let Some((info, samples)) = openface_stream(session)? {
        writer.stream(OPENFACE_ID, &info).map_err(write_error)?;
        streams.push((OPENFACE_ID, samples));
    }
    let (info, samples) = events_stream(session)?;
    writer.stream(EVENTS_ID, &info).map_err(write_error)?;
    streams.push((EVENTS_ID, samples));
    if let Some((info, samples)) = trajectory_stream(session) {
        writer.stream(TRAJECTORY_ID, &info).map_err(write_error)?;
        streams.push((TRAJECTORY_ID, samples));
    }
    if let Some((info, samples)) = belief_stream(session) {
        writer.stream(BELIEF_ID, &info).map_err(write_error)?;
        streams.push((BELIEF_ID, samples));
    }
    if let Some((info, samples)) = mapping_stream(session) {
        writer.stream(MAPPING_ID, &info).map_err(write_error)?;
        streams.push((MAPPING_ID, samples));
    }
    for (id, samples) in &streams {
        writer.boundary().map_err(write_error)?;
        for chunk in samples.chunks(CHUNK_SAMPLES) {
            writer.samples(*id, chunk).map_err(write_error)?;
        }
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else { continue };
        let mut time = first.stamp;
        loop {
            writer.clock_offset(*id, time, 0.0).map_err(write_error)?;
            time += CLOCK_OFFSET_EVERY_S;
            if time > last.stamp {
                break;
            }
        }
    }
    writer.finish().map_err(write_error)
}

fn sample(stamp: f64, values: Values) -> Sample {
    Sample { stamp, values }
}

/// The OpenFace frames as received, stamped when captured (timestamp plus the
/// segment's clock offset); `None` without frames.
fn openface_stream(session: &Session) -> Result<Option<(StreamInfo, Vec<Sample>)>, SessionError> {
    if session.frame_count() == 0 {
        return Ok(None);
    }
    let mut samples = Vec::with_capacity(session.frame_count());
    let mut intervals = Vec::with_capacity(session.frame_count());
    let mut segments = Element::new("segments");
    for segment in &session.segments {
        let offset = segment.alignment.offset_s().ok_or_else(|| SessionError::Invalid {
            file: segment.file.clone(),
            problem: "its reactions cannot be placed in time (no arrival times and no given \
                      clock offset), so they cannot be stamped on the session clock"
                .to_owned(),
        })?;
        let method = match segment.alignment {
            Alignment::Given { .. } => "given",
            Alignment::Estimated(_) => "estimated",
            Alignment::Unknown => "unknown",
        };
        segments.children.push(
            Element::new("segment")
                .with(
                    "file",
                    segment
                        .file
                        .file_name()
                        .map_or(String::new(), |f| f.to_string_lossy().into_owned()),
                )
                .with("frames", segment.rows.frames)
                .with("bad_lines", segment.bad_lines)
                .with("other_faces", segment.other_faces)
                .with("clock_offset", offset)
                .with("clock_method", method),
        );
        let mut previous: Option<f64> = None;
        for frame in segment.frames()? {
            let frame = frame?;
            intervals.extend(previous.map(|p| frame.timestamp - p).filter(|dt| *dt > 0.0));
            previous = Some(frame.timestamp);
            samples.push(sample(frame.timestamp + offset, Values::Numeric(frame_values(&frame))));
        }
    }
    let mut info = openface_channels().into_iter().fold(
        StreamInfo::new(
            OPENFACE_STREAM,
            "OpenFace",
            ChannelFormat::Float32,
            source_rate(intervals),
        ),
        |info, (label, unit)| info.channel(label, unit),
    );
    info.source_id = format!("empathic:{}:openface", session.meta.id);
    info.desc.children.push(
        Element::new("acquisition")
            .with("manufacturer", "OpenFace")
            .with("source", session.meta.reactions.label())
            .with("face", session.meta.face)
            .with("simulated", session.meta.simulated)
            .with_child(segments),
    );
    Ok(Some((info, samples)))
}

/// The source's frame rate: one over the median of the positive `intervals` between
/// frames of a segment, to a thousandth of a hertz; 0 (irregular) without any.
fn source_rate(mut intervals: Vec<f64>) -> f64 {
    intervals.sort_by(f64::total_cmp);
    intervals.get(intervals.len() / 2).map_or(0.0, |dt| (1000.0 / dt).round() / 1000.0)
}

/// The marker stream, with everything of `session.json` and the answers and annotations
/// in its description.
fn events_stream(session: &Session) -> Result<(StreamInfo, Vec<Sample>), SessionError> {
    let json_error =
        |e: serde_json::Error| SessionError::Write { path: session.dir.clone(), source: e.into() };
    let mut info = events_info(&session.meta).map_err(json_error)?;
    let mut acquisition = info.desc.children.pop().unwrap_or_else(|| Element::new("acquisition"));
    if let Some(annotations) = &session.annotations {
        acquisition = acquisition.with("annotations_json", annotations.to_json());
    }
    if !session.proxy_answers.is_empty() {
        let mut lines = String::new();
        for answer in &session.proxy_answers {
            lines.push_str(&serde_json::to_string(answer).map_err(json_error)?);
            lines.push('\n');
        }
        acquisition = acquisition.with("proxy_jsonl", lines);
    }
    info.desc.children.push(acquisition);
    let samples = session_markers(session)
        .into_iter()
        .map(|(t, marker)| sample(t, Values::Strings(vec![marker.to_text()])))
        .collect();
    Ok((info, samples))
}

/// The marker stream of a session of `meta` as its XDF file describes it: one string
/// channel, `desc/acquisition` stating the session's facts.
pub fn events_info(meta: &SessionMeta) -> Result<StreamInfo, serde_json::Error> {
    let mut info = events_header(format!("empathic:{}:events", meta.id));
    info.desc.children.push(acquisition(meta)?);
    Ok(info)
}

/// The marker stream of the LSL outlet a command opens for all the sessions it records
/// (`--lsl`): named for `participant`, stating the software; each `episode_start`
/// marker holds its session's facts.
pub fn live_events_info(participant: &str) -> StreamInfo {
    let mut info = events_header(format!("empathic:{participant}:events"));
    info.desc.children.push(
        Element::new("acquisition")
            .with("software", super::format::TOOL_VERSION)
            .with("participant", participant),
    );
    info
}

fn events_header(source_id: String) -> StreamInfo {
    let mut info =
        StreamInfo::new(EVENTS_STREAM, "Markers", ChannelFormat::String, 0.0).channel("event", "");
    info.source_id = source_id;
    info
}

/// `desc/acquisition` of a marker stream: the session's facts readable one by one, and
/// `session.json` whole for importing.
fn acquisition(meta: &SessionMeta) -> Result<Element, serde_json::Error> {
    Ok(Element::new("acquisition")
        .with("software", super::format::TOOL_VERSION)
        .with("session", &meta.id)
        .with("participant", &meta.participant)
        .with("task", serde_json::to_value(meta.task)?.as_str().unwrap_or(""))
        .with("episode", &meta.episode)
        .with("condition", &meta.condition)
        .with("simulated", meta.simulated)
        .with("reactions", meta.reactions.label())
        .with("session_json", serde_json::to_string(meta)?))
}

/// A robot sorting session's samples as shown: joints, gripper and reward at each
/// sample's time, with the trajectory file and table in the description.
fn trajectory_stream(session: &Session) -> Option<(StreamInfo, Vec<Sample>)> {
    let sorting = session.sorting.as_ref()?;
    let joints = ["q1", "q2", "q3", "q4", "q5", "q6", "q7"];
    let mut info = joints.iter().fold(
        StreamInfo::new(
            TRAJECTORY_STREAM,
            "RobotTrajectory",
            ChannelFormat::Double64,
            crate::sorting::trajectory::SAMPLE_HZ,
        )
        .channel("sample", ""),
        |info, joint| info.channel(joint, "radians"),
    );
    info = info.channel("gripper_m", "meters").channel("reward", "");
    info.source_id = format!("empathic:{}:trajectory", session.meta.id);
    info.desc.children.push(
        Element::new("acquisition")
            .with("trajectory", &sorting.trajectory.id)
            .with("trajectory_csv", sorting.trajectory.to_csv())
            .with("table_json", sorting.table.to_json()),
    );
    let samples = sorting
        .shown
        .iter()
        .map(|shown| {
            let s = &sorting.trajectory.samples[shown.sample];
            let mut values = vec![shown.sample as f64];
            values.extend(s.joints.iter());
            values.extend([s.gripper_m, f64::from(s.reward)]);
            sample(shown.t_s, Values::Numeric(values))
        })
        .collect();
    Some((info, samples))
}

/// The belief after each update and its entropy, when the session has them.
fn belief_stream(session: &Session) -> Option<(StreamInfo, Vec<Sample>)> {
    let samples: Vec<Sample> = session
        .steps
        .iter()
        .filter_map(|step| Some(sample(step.t_s, Values::Numeric(belief_values(step)?))))
        .collect();
    if samples.is_empty() {
        return None;
    }
    Some((belief_info(format!("empathic:{}:belief", session.meta.id)), samples))
}

/// A step's values in the belief stream, when it was shown under a belief.
pub fn belief_values(step: &TimelineStep) -> Option<Vec<f64>> {
    let mut values = step.belief?.to_vec();
    values.push(step.entropy.unwrap_or(f64::NAN));
    Some(values)
}

/// The belief stream: the probability of each of the six rankings and the entropy.
pub fn belief_info(source_id: String) -> StreamInfo {
    let mut info = RewardMapping::RANKINGS.iter().fold(
        StreamInfo::new(BELIEF_STREAM, "Belief", ChannelFormat::Double64, 0.0),
        |info, &ranking| info.channel(&ranking_label(ranking), "probability"),
    );
    info = info.channel("entropy", "nats");
    info.source_id = source_id;
    info
}

/// What the mapping read at each pickup the belief took in, when the session has it.
fn mapping_stream(session: &Session) -> Option<(StreamInfo, Vec<Sample>)> {
    if session.updates.is_empty() {
        return None;
    }
    let samples = session
        .updates
        .iter()
        .map(|update| sample(update.t_s, Values::Numeric(mapping_values(update))))
        .collect();
    Some((mapping_info(format!("empathic:{}:mapping", session.meta.id)), samples))
}

/// An update's values in the mapping stream.
pub fn mapping_values(update: &BeliefUpdateLine) -> Vec<f64> {
    let mut values = vec![update.step as f64];
    values.extend(update.probabilities);
    values
}

/// The `updates.jsonl` of a mapping stream, its stamps put on the session clock; the
/// error names the sample that is not an update.
fn updates_file(stream: &XdfStream, session_time: impl Fn(f64) -> f64) -> Result<Vec<u8>, String> {
    let mut stamps: Vec<f64> = stream.samples.iter().map(|s| s.stamp).collect();
    xdf::clock::synchronize(&mut stamps, &stream.clock_offsets);
    let mut lines = Vec::new();
    for (index, (sample, stamp)) in stream.samples.iter().zip(stamps).enumerate() {
        let update = match &sample.values {
            Values::Numeric(v) if v.len() == 4 && v[0] >= 0.0 && v[0].fract() == 0.0 => {
                BeliefUpdateLine {
                    step: v[0] as usize,
                    t_s: session_time(stamp),
                    probabilities: [v[1], v[2], v[3]],
                }
            }
            _ => {
                return Err(format!(
                    "sample {} of stream {MAPPING_STREAM} is not a step and three class \
                     probabilities",
                    index + 1
                ));
            }
        };
        lines.extend(serde_json::to_vec(&update).map_err(|e| e.to_string())?);
        lines.push(b'\n');
    }
    Ok(lines)
}

/// The mapping's stream: at each pickup taken into the belief, its step and the
/// mapping's class probabilities on its reaction window.
pub fn mapping_info(source_id: String) -> StreamInfo {
    let mut info =
        StreamInfo::new(MAPPING_STREAM, "ClassProbabilities", ChannelFormat::Double64, 0.0)
            .channel("step", "");
    for class in MAPPING_CLASSES {
        info = info.channel(class, "probability");
    }
    info.source_id = source_id;
    info
}

/// What to import from an XDF file.
#[derive(Debug, Clone)]
pub struct XdfImportSpec {
    pub file: PathBuf,
    /// Streams chosen by name or type where the file has several candidates.
    pub streams: Vec<String>,
}

/// An imported session, what the import warns about, and the streams kept in
/// [`EXTRA_FILE`].
#[derive(Debug, Clone)]
pub struct XdfImported {
    pub dir: PathBuf,
    pub warnings: Vec<String>,
    pub extra: Vec<String>,
}

/// The streams of `file` a session does not take in: all but `kept`, and, in a file
/// empathic wrote, but the belief and trajectory streams that the session holds anyway
/// (the timeline's beliefs, the trajectory file): they go to extra.xdf.
fn extra_streams<'a>(file: &'a XdfFile, kept: &[u32]) -> Vec<&'a XdfStream> {
    let ours = file.header.child("software").is_some_and(|s| s.text.starts_with("empathic"));
    file.streams
        .iter()
        .filter(|s| !kept.contains(&s.id))
        .filter(|s| !(ours && [BELIEF_STREAM, TRAJECTORY_STREAM].contains(&s.info.name.as_str())))
        .collect()
}

/// Says in a session's `notes` which streams of its file `path` went to extra.xdf.
fn note_extra(notes: &mut String, path: &Path, extra: &[String]) {
    if extra.is_empty() {
        return;
    }
    let sentence = format!(
        "The other streams of {} are kept in {EXTRA_FILE}: {}.",
        path.display(),
        extra.join(", ")
    );
    *notes = if notes.is_empty() { sentence } else { format!("{notes} {sentence}") };
}

/// Imports the session in an XDF file into the sessions folder `out` (named after its
/// participant and episode, `-2`, ... when taken).
pub fn import(spec: &XdfImportSpec, out: &Path) -> Result<XdfImported, SessionError> {
    let path = &spec.file;
    let bytes =
        std::fs::read(path).map_err(|source| SessionError::Read { path: path.clone(), source })?;
    let file = xdf::read::read(&bytes)
        .map_err(|problem| SessionError::Xdf { file: path.clone(), problem })?;
    let invalid = |problem: String| SessionError::Invalid { file: path.clone(), problem };
    check_chosen(&file, &spec.streams).map_err(&invalid)?;
    let mut warnings: Vec<String> =
        file.truncated.iter().map(|note| format!("{}: {note}", path.display())).collect();
    let openface = pick(
        &file,
        spec,
        openface_missing,
        "OpenFace stream (channels labelled \
        with OpenFace's column names: frame, timestamp, confidence, success, AU01_r, ..., pose_Rz)",
    )
    .map_err(&invalid)?;
    let markers = pick(
        &file,
        spec,
        markers_missing,
        "marker stream of empathic's events \
        (empathic-events, as `session export --xdf` writes it)",
    )
    .map_err(&invalid)?;
    let marker_error = |index: usize, problem: String| {
        invalid(format!("sample {} of stream {}: {problem}", index + 1, markers.info.name))
    };
    let parsed = parsed_markers(markers).map_err(|(i, p)| marker_error(i, p))?;
    let mut meta = session_meta(markers, &parsed).map_err(&invalid)?;
    let zero = parsed
        .iter()
        .find_map(|(stamp, m)| match m {
            Marker::EpisodeStart { t_s, .. } => Some(stamp - t_s),
            _ => None,
        })
        .ok_or_else(|| {
            invalid(format!("stream {} has no episode_start marker", markers.info.name))
        })?;
    let session_time = |stamp: f64| round_us(stamp - zero);

    let (segments, estimates) = reaction_segments(openface, meta.face, session_time, path)?;
    meta.reactions = ReactionOrigin::Imported {
        file: format!("{} (stream {})", path.display(), openface.info.name),
    };
    meta.clock = ClockSetting::Estimated { segments: estimates };
    let steps = timeline(&parsed, session_time).map_err(|(i, p)| marker_error(i, p))?;
    warnings
        .extend(settle_end(&mut meta, &parsed, &steps).map(|w| format!("{}: {w}", path.display())));
    let (annotations, proxy_answers) = answers_and_annotations(markers, path)?;
    let trajectory = (meta.task == Task::Sorting)
        .then(|| sorting_parts(&file, session_time).map_err(&invalid))
        .transpose()?;
    let mapping = file.streams.iter().find(|s| s.info.name == MAPPING_STREAM);
    let updates = mapping.map(|s| updates_file(s, session_time)).transpose().map_err(&invalid)?;
    let kept = [openface.id, markers.id].into_iter().chain(trajectory.as_ref().map(|t| t.0));
    let extra_streams =
        extra_streams(&file, &kept.chain(mapping.map(|s| s.id)).collect::<Vec<_>>());
    let extra: Vec<String> = extra_streams.iter().map(|s| describe(s)).collect();
    let extra_bytes = (!extra_streams.is_empty())
        .then(|| file.subset(&bytes, &extra_streams.iter().map(|s| s.id).collect::<Vec<_>>()));
    note_extra(&mut meta.notes, path, &extra);

    let reactions: Vec<ReactionFiles<'_>> = segments
        .iter()
        .map(|(csv, arrivals)| ReactionFiles {
            csv: Contents::Bytes(csv),
            arrivals: Some(arrivals),
        })
        .collect();
    let extra_files: Vec<(&str, &[u8])> = [
        extra_bytes.as_deref().map(|b| (EXTRA_FILE, b)),
        updates.as_deref().map(|b| (UPDATES_FILE, b)),
    ]
    .into_iter()
    .flatten()
    .collect();
    let shown = match &trajectory {
        Some((_, trajectory, table, samples)) => {
            SessionShown::Trajectory { samples, trajectory, table }
        }
        None => SessionShown::Steps(&steps),
    };
    let parts = SessionParts {
        shown,
        reactions: &reactions,
        annotations: annotations.as_ref(),
        extra_files: &extra_files,
    };
    let base = name::derived(&[&meta.participant, &meta.episode]);
    let dir = write_session(out, &base, meta, parts)?;
    for answer in &proxy_answers {
        append_proxy_answer(&dir, answer)?;
    }
    Ok(XdfImported { dir, warnings, extra })
}

/// Refuses `--stream` names that name no stream, or only streams of no use.
fn check_chosen(file: &XdfFile, wanted: &[String]) -> Result<(), String> {
    for wanted in wanted {
        let named: Vec<&XdfStream> = file
            .streams
            .iter()
            .filter(|s| s.info.name == *wanted || s.info.kind == *wanted)
            .collect();
        if named.is_empty() {
            return Err(format!(
                "no stream is named or typed {wanted:?}; its streams: {}",
                stream_list(file.streams.iter())
            ));
        }
        let unusable: Vec<String> = named
            .iter()
            .filter_map(|s| {
                let as_face = openface_missing(s)?;
                let as_markers = markers_missing(s)?;
                Some(format!(
                    "stream {} is not one: as OpenFace, {as_face}; as markers, {as_markers}",
                    s.info.name
                ))
            })
            .collect();
        if unusable.len() == named.len() {
            return Err(format!(
                "--stream {wanted} chooses no usable stream: {}",
                unusable.join("; ")
            ));
        }
    }
    Ok(())
}

/// The markers of a marker stream, clock offsets applied to their stamps; the error
/// gives the index of a sample that is not one of ours.
fn parsed_markers(markers: &XdfStream) -> Result<Vec<(f64, Marker)>, (usize, String)> {
    let mut stamps: Vec<f64> = markers.samples.iter().map(|s| s.stamp).collect();
    xdf::clock::synchronize(&mut stamps, &markers.clock_offsets);
    let mut parsed = Vec::with_capacity(markers.samples.len());
    for (index, (sample, stamp)) in markers.samples.iter().zip(stamps).enumerate() {
        let Values::Strings(text) = &sample.values else { continue };
        let marker = Marker::parse(text.first().map_or("", String::as_str))
            .map_err(|e| (index, format!("not an empathic marker: {e}")))?;
        parsed.push((stamp, marker));
    }
    Ok(parsed)
}

/// Sets how the session ended from its `episode_end` marker; without one, a session
/// that was still recording becomes aborted, and the warning says so.
fn settle_end(
    meta: &mut SessionMeta,
    markers: &[(f64, Marker)],
    steps: &[TimelineStep],
) -> Option<String> {
    let end = markers.iter().find_map(|(_, m)| match m {
        Marker::EpisodeEnd { status, steps, total, reason } => {
            Some((*status, EndNote { reason: reason.clone(), steps: *steps, total: *total }))
        }
        _ => None,
    });
    if let Some((status, end)) = end {
        meta.status = status;
        meta.end = Some(end);
        return None;
    }
    if meta.status != Status::Recording && meta.end.is_some() {
        return None;
    }
    meta.status = Status::Aborted;
    meta.end = Some(EndNote {
        reason: "the XDF file ends before the episode_end marker (the recording stopped first)"
            .to_owned(),
        steps: steps.len().saturating_sub(1),
        total: steps.iter().map(|s| i64::from(s.reward)).sum(),
    });
    Some("no episode_end marker: the session is imported as aborted".to_owned())
}

/// The annotations and proxy answers kept in the marker stream's `desc/acquisition`.
fn answers_and_annotations(
    markers: &XdfStream,
    path: &Path,
) -> Result<(Option<Annotations>, Vec<ProxyAnswer>), SessionError> {
    let acquisition = markers.info.desc.child("acquisition");
    let source = format!("{} (stream {}, desc/acquisition)", path.display(), markers.info.name);
    let annotations = acquisition
        .and_then(|a| a.text_at("annotations_json"))
        .map(|text| Annotations::from_json(text, &source))
        .transpose()?;
    let mut answers = Vec::new();
    let lines = acquisition.and_then(|a| a.text_at("proxy_jsonl")).unwrap_or("");
    for (index, line) in lines.lines().filter(|l| !l.trim().is_empty()).enumerate() {
        let invalid = |problem: String| SessionError::Invalid {
            file: path.to_owned(),
            problem: format!("{source}: proxy answer {}: {problem}", index + 1),
        };
        let answer: ProxyAnswer = serde_json::from_str(line).map_err(|e| invalid(e.to_string()))?;
        if !answer.is_valid() {
            return Err(invalid("the ranking must name each object once".to_owned()));
        }
        answers.push(answer);
    }
    Ok((annotations, answers))
}

/// The one stream that `missing` finds nothing wrong with (among those `spec` chose by
/// name or type, when it chose any of them); the error names the candidates.
fn pick<'a>(
    file: &'a XdfFile,
    spec: &XdfImportSpec,
    missing: fn(&XdfStream) -> Option<String>,
    what: &str,
) -> Result<&'a XdfStream, String> {
    let mut candidates: Vec<&XdfStream> =
        file.streams.iter().filter(|s| missing(s).is_none()).collect();
    let chosen =
        |s: &&XdfStream| spec.streams.iter().any(|n| *n == s.info.name || *n == s.info.kind);
    if candidates.iter().any(chosen) {
        candidates.retain(chosen);
    }
    match candidates.as_slice() {
        [one] => Ok(one),
        [] => {
            let named: Vec<String> = file
                .streams
                .iter()
                .filter(chosen)
                .filter_map(|s| Some(format!("stream {} is not one: {}", s.info.name, missing(s)?)))
                .collect();
            let detail = if named.is_empty() {
                format!("its streams: {}", stream_list(file.streams.iter()))
            } else {
                named.join("; ")
            };
            Err(format!("no usable stream: it has no {what}; {detail}"))
        }
        several => Err(format!(
            "{} candidates for the {what}: {}; choose one with --stream NAME (a name or a type)",
            several.len(),
            stream_list(several.iter().copied())
        )),
    }
}

fn describe(stream: &XdfStream) -> String {
    let channels = stream.info.channel_count;
    format!(
        "{} (id {}, type {}, {channels} {} {}, {})",
        stream.info.name,
        stream.id,
        if stream.info.kind.is_empty() { "none" } else { &stream.info.kind },
        stream.info.format.name(),
        if channels == 1 { "channel" } else { "channels" },
        counted(stream.samples.len(), "sample", "samples")
    )
}

fn stream_list<'a>(streams: impl Iterator<Item = &'a XdfStream>) -> String {
    let list: Vec<String> = streams.map(describe).collect();
    if list.is_empty() { "none".to_owned() } else { list.join(", ") }
}

/// Why a stream is not OpenFace's (the columns its labels lack), `None` if it is.
fn openface_missing(stream: &XdfStream) -> Option<String> {
    if stream.info.format == ChannelFormat::String {
        return Some("its values are strings".to_owned());
    }
    let labels = stream.info.channel_labels();
    let needed = ["frame", "timestamp", "confidence", "success"]
        .into_iter()
        .chain(AU_C)
        .chain(AU_R)
        .chain(POSE);
    let lacking: Vec<&str> = needed.filter(|n| !labels.contains(n)).collect();
    match lacking.as_slice() {
        [] => None,
        few if few.len() <= 4 => Some(format!("its channel labels lack {}", few.join(", "))),
        many => Some(format!(
            "its channel labels lack {} of OpenFace's columns ({}, ...)",
            many.len(),
            many[..3].join(", ")
        )),
    }
}

/// Why a stream is not a marker stream of ours, `None` if it is.
fn markers_missing(stream: &XdfStream) -> Option<String> {
    if stream.info.format != ChannelFormat::String || stream.info.channel_count != 1 {
        return Some("it is not a stream of one string channel".to_owned());
    }
    let ours = stream.samples.iter().any(|s| match &s.values {
        Values::Strings(text) => text.first().is_some_and(|t| Marker::parse(t).is_ok()),
        Values::Numeric(_) => false,
    });
    (!ours).then(|| "none of its markers is one of empathic's events".to_owned())
}

/// The session's `session.json` from the marker stream's `desc/acquisition` (an
/// exported file), or else from its `episode_start` marker (a live outlet's).
fn session_meta(markers: &XdfStream, parsed: &[(f64, Marker)]) -> Result<SessionMeta, String> {
    let Some(text) = markers.info.desc.text_at("acquisition/session_json") else {
        let started = parsed.iter().find_map(|(_, m)| match m {
            Marker::EpisodeStart { session, .. } => Some(session.as_deref()),
            _ => None,
        });
        return started.flatten().cloned().ok_or_else(|| {
            format!(
                "stream {} has no desc/acquisition/session_json and its episode_start \
                 marker no session (the session's facts, which `session export --xdf` \
                 and empathic's LSL outlet write)",
                markers.info.name
            )
        });
    };
    serde_json::from_str(text)
        .map_err(|e| format!("stream {}: desc/acquisition/session_json: {e}", markers.info.name))
}

/// The steps of the step markers in order, timed by their stamps; the error gives the
/// marker's index.
fn timeline(
    markers: &[(f64, Marker)],
    session_time: impl Fn(f64) -> f64,
) -> Result<Vec<TimelineStep>, (usize, String)> {
    let mut steps: Vec<TimelineStep> = Vec::new();
    for (index, (stamp, marker)) in markers.iter().enumerate() {
        let Marker::Step(step) = marker else { continue };
        if step.step != steps.len() {
            return Err((index, format!("step {} where step {} was due", step.step, steps.len())));
        }
        step.to_block().map_err(|p| (index, p))?;
        steps.push(TimelineStep { t_s: session_time(*stamp), ..step.clone() });
    }
    Ok(steps)
}

/// One reaction segment per OpenFace run in the stream (a run starts where the
/// `timestamp` channel goes back), as the CSV and arrival rows a session keeps: the
/// channel labels as header, the values as written, each frame's stamp (clock offsets
/// applied, on the session clock) as its arrival; and each segment's clock estimate.
type Segments = (Vec<(Vec<u8>, Vec<u8>)>, Vec<clock::ClockEstimate>);

fn reaction_segments(
    stream: &XdfStream,
    face: u32,
    session_time: impl Fn(f64) -> f64,
    path: &Path,
) -> Result<Segments, SessionError> {
    let labels = stream.info.channel_labels();
    let timestamp = labels.iter().position(|l| *l == "timestamp").unwrap_or_default();
    let mut stamps: Vec<f64> = stream.samples.iter().map(|s| s.stamp).collect();
    xdf::clock::synchronize(&mut stamps, &stream.clock_offsets);
    let header = ChannelRows::header(&labels);
    let rows = ChannelRows { float32: stream.info.format == ChannelFormat::Float32 };
    // Each segment: its CSV text, its arrival rows, and how many lines it has.
    let mut segments: Vec<(String, String, usize)> = Vec::new();
    let mut previous = f64::NEG_INFINITY;
    for (sample, stamp) in stream.samples.iter().zip(&stamps) {
        let Values::Numeric(values) = &sample.values else { continue };
        let t = values.get(timestamp).copied().unwrap_or(f64::NAN);
        let arrival_s = session_time(*stamp);
        if segments.is_empty() || t < previous {
            let header_row = Arrival { line: 1, arrival_s, kind: LineKind::Header }.to_row();
            segments.push((format!("{header}\n"), format!("{ARRIVALS_HEADER}\n{header_row}"), 1));
        }
        previous = t;
        let Some((csv, arrivals, lines)) = segments.last_mut() else { continue };
        rows.write_row(csv, values);
        csv.push('\n');
        *lines += 1;
        arrivals.push_str(&Arrival { line: *lines, arrival_s, kind: LineKind::Frame }.to_row());
    }
    let source = format!("{} (stream {})", path.display(), stream.info.name);
    let mut estimates = Vec::new();
    for (csv, arrivals, _) in &segments {
        let parsed = parse_face_csv(csv.as_bytes(), &source, face)?;
        let arrival_times = arrivals.lines().skip(2).filter_map(|row| Arrival::parse(row).ok());
        let pairs = arrival_times.zip(&parsed.frames).map(|(a, f)| (a.arrival_s, f.timestamp));
        if let Some(estimate) = clock::estimate(pairs) {
            estimates.push(estimate);
        }
    }
    let files = segments.into_iter().map(|(c, a, _)| (c.into_bytes(), a.into_bytes())).collect();
    Ok((files, estimates))
}

/// A robot sorting session's trajectory stream: its id, the trajectory and table from
/// its description, and the samples shown at their stamps.
fn sorting_parts(
    file: &XdfFile,
    session_time: impl Fn(f64) -> f64,
) -> Result<
    (u32, crate::sorting::Trajectory, crate::sorting::Table, Vec<super::format::ShownSample>),
    String,
> {
    let stream =
        file.streams.iter().find(|s| s.info.name == TRAJECTORY_STREAM).ok_or_else(|| {
            format!("a robot sorting session needs its {TRAJECTORY_STREAM} stream")
        })?;
    let field = |name: &str| {
        stream
            .info
            .desc
            .text_at(&format!("acquisition/{name}"))
            .ok_or_else(|| format!("stream {TRAJECTORY_STREAM} has no desc/acquisition/{name}"))
    };
    let id = field("trajectory")?.to_owned();
    let trajectory = crate::sorting::Trajectory::parse(id, field("trajectory_csv")?)
        .map_err(|(line, p)| format!("desc/acquisition/trajectory_csv line {line}: {p}"))?;
    let table: crate::sorting::Table = serde_json::from_str(field("table_json")?)
        .map_err(|e| format!("desc/acquisition/table_json: {e}"))?;
    trajectory
        .check(&table)
        .map_err(|(line, p)| format!("desc/acquisition/trajectory_csv line {line}: {p}"))?;
    let mut stamps: Vec<f64> = stream.samples.iter().map(|s| s.stamp).collect();
    xdf::clock::synchronize(&mut stamps, &stream.clock_offsets);
    let mut shown = Vec::with_capacity(stamps.len());
    for (index, (sample, stamp)) in stream.samples.iter().zip(stamps).enumerate() {
        let number = match &sample.values {
            Values::Numeric(values) => values.first().copied().unwrap_or(f64::NAN),
            Values::Strings(_) => f64::NAN,
        };
        if !(number >= 0.0 && number.fract() == 0.0 && (number as usize) < trajectory.samples.len())
        {
            return Err(format!(
                "sample {} of stream {TRAJECTORY_STREAM}: {number} is not a sample of the trajectory",
                index + 1
            ));
        }
        shown.push(super::format::ShownSample {
            sample: number as usize,
            t_s: session_time(stamp),
            unix_ms: None,
        });
    }
    Ok((stream.id, trajectory, table, shown))
}
