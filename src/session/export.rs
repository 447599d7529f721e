//! A session's contents for other tools: the episode as a legacy `.record`, the pooled
//! feature frames and the model input windows around reward events as CSV.

use std::fmt::Write as _;

use super::error::SessionError;
use super::open::Session;
use crate::reactions::features::{FAU_LEN, HEAD_LEN, Stride, feature_names};
use crate::reactions::windows::{WindowSpec, event_frame, window};

/// The episode in the legacy format (it passes `robotaxi verify`).
pub fn record_text(session: &Session) -> String {
    session.recording().to_legacy_text()
}

/// One row per pooled frame: the raw frame number, its time on the reaction clock and
/// on the session clock, then the 89 values.
pub fn features_csv(session: &Session, stride: Stride) -> Result<String, SessionError> {
    let offset = session.offset_s().unwrap_or(0.0);
    let mut out = format!("frame,reaction_s,session_s,{}\n", feature_names().join(","));
    for frame in session.pooled_frames(stride)? {
        let _ = write!(out, "{},{},{}", frame.frame, frame.timestamp, frame.timestamp + offset);
        for value in frame.values {
            let _ = write!(out, ",{value}");
        }
        out.push('\n');
    }
    Ok(out)
}

/// One row per reward event inside the reactions: where it lies, its reward and object,
/// then the window's FAU part and head part, each flattened frame by frame.
pub fn windows_csv(
    session: &Session,
    stride: Stride,
    spec: WindowSpec,
) -> Result<String, SessionError> {
    let frames = session.pooled_frames(stride)?;
    let mut out = String::from("step,session_s,reaction_s,reward,object,anchor_frame");
    for i in 0..FAU_LEN * spec.frames() {
        let _ = write!(out, ",fau_{i}");
    }
    for i in 0..HEAD_LEN * spec.frames() {
        let _ = write!(out, ",head_{i}");
    }
    out.push('\n');
    for event in session.reward_events() {
        let Some(reaction_s) = event.reaction_s else {
            continue;
        };
        let Some((anchor, values)) = event_frame(&frames, reaction_s)
            .and_then(|a| Some((frames.get(a)?, window(&frames, a, spec)?)))
        else {
            continue;
        };
        let object = event.object.map_or("", |o| o.name());
        let _ = write!(
            out,
            "{},{},{reaction_s},{},{object},{}",
            event.step, event.session_s, event.value, anchor.frame
        );
        for value in values.fau.iter().chain(&values.head) {
            let _ = write!(out, ",{value}");
        }
        out.push('\n');
    }
    Ok(out)
}
