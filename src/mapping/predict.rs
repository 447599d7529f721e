//! The mapping run over a recording's pooled frames: its output for every full window
//! (the anchor, `k` frames before it and `l` after it all inside the recording).

use super::MappingError;
use super::config::{CLASSES, Target};
use super::model::{NetInput, ReactionNet};
use crate::reactions::features::PooledFrame;
use crate::reactions::windows::event_frame;
use crate::robotaxi::statistics::TaskStatistic;

/// Windows per forward pass.
const CHUNK: usize = 1024;

/// The reward mapping's output for one anchor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The anchor's raw OpenFace `frame` number.
    pub frame: u64,
    /// Probabilities of the classes -5, -1, +6.
    pub probabilities: [f32; CLASSES],
}

/// Any mapping's output for one anchor frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// The anchor's raw OpenFace `frame` number.
    pub frame: u64,
    /// Class probabilities of a class target, or the one predicted value.
    pub values: Vec<f32>,
}

/// The names of an output's values, as CSV columns.
pub fn output_columns(target: Target) -> Vec<String> {
    match target {
        Target::Reward => ["p_minus5", "p_minus1", "p_plus6"].map(str::to_owned).to_vec(),
        Target::Statistic(TaskStatistic::Optimality) => {
            ["p_not_optimal", "p_optimal"].map(str::to_owned).to_vec()
        }
        other @ Target::Statistic(_) => vec![other.name().to_owned()],
    }
}

/// Reward-class probabilities for every anchor whose whole window lies inside `frames`,
/// in order; an error for a network trained on another target.
pub fn predict(net: &ReactionNet, frames: &[PooledFrame]) -> Result<Vec<Prediction>, MappingError> {
    if net.target() != Target::Reward {
        return Err(MappingError::Protocol(format!(
            "the network predicts `{}`, not reward classes",
            net.target().name()
        )));
    }
    Ok(predict_outputs(net, frames)?
        .into_iter()
        .map(|output| {
            let mut probabilities = [0.0; CLASSES];
            for (slot, value) in probabilities.iter_mut().zip(output.values) {
                *slot = value;
            }
            Prediction { frame: output.frame, probabilities }
        })
        .collect())
}

/// The mapping's reading of one event: its reward-class probabilities, and when the
/// whole window after it has been seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventPrediction {
    /// The event, seconds on the reaction clock.
    pub time_s: f64,
    /// Probabilities of the classes -5, -1, +6.
    pub probabilities: [f32; CLASSES],
    /// The timestamp of the window's last frame: before it, a live mapping could not know.
    pub ready_s: f64,
}

/// Reward-class probabilities of the window anchored at each event (seconds on the
/// reaction clock); events without a whole window inside `frames` are left out.
pub fn predict_events(
    net: &ReactionNet,
    frames: &[PooledFrame],
    event_times: &[f64],
) -> Result<Vec<EventPrediction>, MappingError> {
    let after = net.window().after;
    let by_frame: std::collections::HashMap<u64, [f32; CLASSES]> =
        predict(net, frames)?.into_iter().map(|p| (p.frame, p.probabilities)).collect();
    Ok(event_times
        .iter()
        .filter_map(|&time_s| {
            let anchor = event_frame(frames, time_s)?;
            let probabilities = *by_frame.get(&frames[anchor].frame)?;
            let ready_s = frames.get(anchor + after)?.timestamp;
            Some(EventPrediction { time_s, probabilities, ready_s })
        })
        .collect())
}

/// The network's output (softmax for class targets) for every anchor whose whole window
/// lies inside `frames`, in order.
pub fn predict_outputs(
    net: &ReactionNet,
    frames: &[PooledFrame],
) -> Result<Vec<Output>, MappingError> {
    let window = net.window();
    let Some(last_anchor) = frames.len().checked_sub(window.after + 1) else {
        return Ok(Vec::new());
    };
    let anchors: Vec<usize> = (window.before..=last_anchor).collect();
    let mut outputs = Vec::with_capacity(anchors.len());
    for chunk in anchors.chunks(CHUNK) {
        let mut fau = Vec::with_capacity(chunk.len() * window.fau_inputs());
        let mut head = Vec::with_capacity(chunk.len() * window.head_inputs());
        for &anchor in chunk {
            for frame in &frames[anchor - window.before..=anchor + window.after] {
                fau.extend(frame.fau().iter().map(|&v| v as f32));
                head.extend(frame.head().iter().map(|&v| v as f32));
            }
        }
        let output = net.classify(&NetInput::new(fau, head, window)?)?;
        let rows = if net.target().classes().is_some() {
            output.softmax_rows()
        } else {
            output.logit_rows().map(<[f32]>::to_vec).collect()
        };
        for (&anchor, values) in chunk.iter().zip(rows) {
            outputs.push(Output { frame: frames[anchor].frame, values });
        }
    }
    Ok(outputs)
}
