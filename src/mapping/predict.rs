//! The mapping run over a recording's pooled frames: class probabilities for every full
//! window (the anchor, `k` frames before it and `l` after it all inside the recording).

use candle_core::{Device, Tensor};

use super::MappingError;
use super::config::CLASSES;
use super::model::{Mode, NetInput, ReactionNet, probabilities};
use crate::reactions::features::PooledFrame;

/// Windows per forward pass.
const CHUNK: usize = 1024;

/// The mapping's output for one anchor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// The anchor's raw OpenFace `frame` number.
    pub frame: u64,
    /// Probabilities of the classes -5, -1, +6.
    pub probabilities: [f32; CLASSES],
}

/// Predictions for every anchor whose whole window lies inside `frames`, in order.
pub fn predict(net: &ReactionNet, frames: &[PooledFrame]) -> Result<Vec<Prediction>, MappingError> {
    let window = net.window();
    let Some(last_anchor) = frames.len().checked_sub(window.after + 1) else {
        return Ok(Vec::new());
    };
    let anchors: Vec<usize> = (window.before..=last_anchor).collect();
    let mut predictions = Vec::with_capacity(anchors.len());
    for chunk in anchors.chunks(CHUNK) {
        let mut fau = Vec::with_capacity(chunk.len() * window.fau_inputs());
        let mut head = Vec::with_capacity(chunk.len() * window.head_inputs());
        for &anchor in chunk {
            for frame in &frames[anchor - window.before..=anchor + window.after] {
                fau.extend(frame.fau().iter().map(|&v| v as f32));
                head.extend(frame.head().iter().map(|&v| v as f32));
            }
        }
        let input = NetInput {
            fau: Tensor::from_vec(fau, (chunk.len(), window.fau_inputs()), &Device::Cpu)?,
            head: Tensor::from_vec(head, (chunk.len(), window.head_inputs()), &Device::Cpu)?,
        };
        let output = net.forward_t(&input, Mode::Eval)?;
        for (&anchor, probabilities) in chunk.iter().zip(probabilities(&output.logits)?) {
            predictions.push(Prediction { frame: frames[anchor].frame, probabilities });
        }
    }
    Ok(predictions)
}
