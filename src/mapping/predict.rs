//! The mapping run over a recording's pooled frames: its output for every full window
//! (the anchor, `k` frames before it and `l` after it all inside the recording).

use std::collections::VecDeque;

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
    OutputStream::new(net, frames.iter().cloned().map(Ok::<_, MappingError>)).collect()
}

/// The network's outputs as pooled frames arrive (from [`pool`](crate::reactions::features::pool)):
/// memory holds one window of frames and one forward pass of windows, whatever the
/// recording's length. It yields what [`predict_outputs`] returns, one output at a time;
/// an error of the input or the network ends the outputs.
pub struct OutputStream<'a, I> {
    net: &'a ReactionNet,
    frames: I,
    /// The last frames read, up to one window of them.
    recent: VecDeque<PooledFrame>,
    /// Pooled frames read so far.
    read: usize,
    /// The windows waiting for the next forward pass: their anchors' frame numbers and
    /// their inputs.
    anchors: Vec<u64>,
    fau: Vec<f32>,
    head: Vec<f32>,
    /// Outputs of the last forward pass not yet yielded.
    ready: std::vec::IntoIter<Output>,
    finished: bool,
}

impl<'a, I> OutputStream<'a, I> {
    pub fn new(net: &'a ReactionNet, frames: I) -> Self {
        let window = net.window();
        Self {
            net,
            frames,
            recent: VecDeque::with_capacity(window.frames()),
            read: 0,
            anchors: Vec::with_capacity(CHUNK),
            fau: Vec::with_capacity(CHUNK * window.fau_inputs()),
            head: Vec::with_capacity(CHUNK * window.head_inputs()),
            ready: Vec::new().into_iter(),
            finished: false,
        }
    }

    /// Pooled frames read so far.
    pub fn frames_read(&self) -> usize {
        self.read
    }

    /// Takes the next frame; once a window is full, queues it for the forward pass.
    fn take(&mut self, frame: PooledFrame) {
        let window = self.net.window();
        if self.recent.len() == window.frames() {
            self.recent.pop_front();
        }
        self.recent.push_back(frame);
        self.read += 1;
        if self.recent.len() == window.frames() {
            self.anchors.push(self.recent[window.before].frame);
            for frame in &self.recent {
                self.fau.extend(frame.fau().iter().map(|&v| v as f32));
                self.head.extend(frame.head().iter().map(|&v| v as f32));
            }
        }
    }

    /// One forward pass over the queued windows.
    fn run(&mut self) -> Result<Vec<Output>, MappingError> {
        let window = self.net.window();
        let input = NetInput::new(
            std::mem::replace(&mut self.fau, Vec::with_capacity(CHUNK * window.fau_inputs())),
            std::mem::replace(&mut self.head, Vec::with_capacity(CHUNK * window.head_inputs())),
            window,
        )?;
        let output = self.net.classify(&input)?;
        let rows = if self.net.target().classes().is_some() {
            output.softmax_rows()
        } else {
            output.logit_rows().map(<[f32]>::to_vec).collect()
        };
        Ok(self
            .anchors
            .drain(..)
            .zip(rows)
            .map(|(frame, values)| Output { frame, values })
            .collect())
    }
}

impl<I, E> Iterator for OutputStream<'_, I>
where
    I: Iterator<Item = Result<PooledFrame, E>>,
    E: From<MappingError>,
{
    type Item = Result<Output, E>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(output) = self.ready.next() {
                return Some(Ok(output));
            }
            if self.finished {
                return None;
            }
            match self.frames.next() {
                Some(Ok(frame)) => self.take(frame),
                Some(Err(error)) => {
                    self.finished = true;
                    return Some(Err(error));
                }
                None => self.finished = true,
            }
            let pass_due = self.anchors.len() == CHUNK || self.finished;
            if pass_due && !self.anchors.is_empty() {
                match self.run() {
                    Ok(outputs) => self.ready = outputs.into_iter(),
                    Err(error) => {
                        self.finished = true;
                        return Some(Err(error.into()));
                    }
                }
            }
        }
    }
}
