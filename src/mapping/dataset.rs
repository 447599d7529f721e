//! Samples for the mapping: windows of pooled frames around non-zero-reward events,
//! grouped by (subject, episode), built from what a recorded session provides.

use serde::{Deserialize, Serialize};

use super::config::Window;
use crate::reactions::annotations::{Annotations, window_channels};
use crate::reactions::features::PooledFrame;
use crate::reactions::windows::{self, event_frame};

/// The reward classes, in the network's output order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum RewardClass {
    Minus5,
    Minus1,
    Plus6,
}

impl RewardClass {
    pub const ALL: [Self; 3] = [Self::Minus5, Self::Minus1, Self::Plus6];

    /// The class of a reward value, `None` for zero or any other value.
    pub fn from_reward(value: f64) -> Option<Self> {
        Self::ALL.into_iter().find(|class| class.reward().total_cmp(&value).is_eq())
    }

    /// Index of the class in the network's output.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The reward value the class stands for.
    pub fn reward(self) -> f64 {
        [-5.0, -1.0, 6.0][self.index()]
    }
}

/// One training sample: a window and its targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// `frames x 35` FAU values, frame by frame.
    pub fau: Vec<f32>,
    /// `frames x 54` head-motion values, frame by frame.
    pub head: Vec<f32>,
    pub class: RewardClass,
    /// `frames x 10` annotation bits (0/1), frame by frame; `None` for unannotated sessions.
    pub annotations: Option<Vec<f32>>,
}

/// Which observed episode samples come from.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EpisodeKey {
    pub subject: String,
    pub episode: String,
}

/// The samples of one observed episode, in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSamples {
    pub key: EpisodeKey,
    pub samples: Vec<Sample>,
    /// Events outside the recorded reactions (no pooled frame contains them).
    pub dropped_events: usize,
}

/// Samples of a cohort for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    pub window: Window,
    pub episodes: Vec<EpisodeSamples>,
}

/// A non-zero reward the observer saw, on the reaction stream's (OpenFace) clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardEvent {
    pub time_s: f64,
    pub class: RewardClass,
}

/// What a session provides for training: the pooled frames of its reaction stream, the
/// reward events placed on the same clock, and its annotations if it was annotated.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeFrames {
    pub key: EpisodeKey,
    pub frames: Vec<PooledFrame>,
    pub events: Vec<RewardEvent>,
    pub annotations: Option<Annotations>,
}

fn to_f32(values: &[f64]) -> Vec<f32> {
    values.iter().map(|&v| v as f32).collect()
}

impl EpisodeFrames {
    /// One sample per event: the window around the pooled frame containing the event
    /// (FEATURES.md; edge windows repeat the first or last frame).
    pub fn samples(&self, window: Window) -> EpisodeSamples {
        let channels = self.annotations.as_ref().map(|a| a.channels(&self.frames));
        let mut samples = Vec::with_capacity(self.events.len());
        for event in &self.events {
            let Some(anchor) = event_frame(&self.frames, event.time_s) else { continue };
            let Some(cut) = windows::window(&self.frames, anchor, window) else { continue };
            let annotations = channels
                .as_deref()
                .and_then(|channels| window_channels(channels, anchor, window))
                .map(|bits| to_f32(&bits));
            samples.push(Sample {
                fau: to_f32(&cut.fau),
                head: to_f32(&cut.head),
                class: event.class,
                annotations,
            });
        }
        let dropped_events = self.events.len() - samples.len();
        EpisodeSamples { key: self.key.clone(), samples, dropped_events }
    }
}

/// The episodes of a cohort, before windows are cut (a search tries several windows).
#[derive(Debug, Clone, PartialEq)]
pub struct Cohort {
    /// Raw OpenFace rows per pooled frame of every episode's features.
    pub stride: usize,
    pub episodes: Vec<EpisodeFrames>,
}

impl Cohort {
    /// Cuts every episode's samples for `window`.
    pub fn samples(&self, window: Window) -> SampleSet {
        SampleSet {
            window,
            episodes: self.episodes.iter().map(|episode| episode.samples(window)).collect(),
        }
    }

    /// The (subject, episode) keys, in cohort order.
    pub fn keys(&self) -> Vec<EpisodeKey> {
        self.episodes.iter().map(|episode| episode.key.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::annotations::{Channel, Interval};
    use crate::reactions::features::FRAME_LEN;

    fn episode() -> EpisodeFrames {
        let frames = (0..6)
            .map(|i| PooledFrame {
                frame: i + 1,
                timestamp: i as f64 * 0.5,
                values: [i as f64; FRAME_LEN],
            })
            .collect();
        EpisodeFrames {
            key: EpisodeKey { subject: "s1".into(), episode: "e1".into() },
            frames,
            events: vec![
                RewardEvent { time_s: 0.7, class: RewardClass::Plus6 },
                RewardEvent { time_s: 2.4, class: RewardClass::Minus5 },
                RewardEvent { time_s: 9.0, class: RewardClass::Minus1 },
            ],
            annotations: Some(Annotations::new(vec![Interval {
                channel: Channel::EyebrowFrown,
                onset_s: 0.6,
                offset_s: 1.4,
            }])),
        }
    }

    #[test]
    fn samples_follow_the_reactions_windows_and_drop_events_outside_the_recording() {
        let set = episode().samples(Window { before: 1, after: 2 });
        assert_eq!(set.dropped_events, 1);
        let first: Vec<f32> = set.samples[0].fau.chunks(35).map(|f| f[0]).collect();
        // 0.7 s falls in frame 2's span (0.5, 1.0]: window frames 1, 2, 3, 4.
        assert_eq!(first, [1.0, 2.0, 3.0, 4.0]);
        let last: Vec<f32> = set.samples[1].head.chunks(54).map(|f| f[0]).collect();
        // 2.4 s falls in frame 5 (2.0, 2.5]: frames 4, 5, 5, 5 (the edge repeats).
        assert_eq!(last, [4.0, 5.0, 5.0, 5.0]);
        let bits = set.samples[0].annotations.as_ref().unwrap();
        let frown: Vec<f32> = bits.chunks(10).map(|f| f[Channel::EyebrowFrown.index()]).collect();
        assert_eq!(frown, [0.0, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn reward_values_map_to_classes() {
        assert_eq!(RewardClass::from_reward(-1.0), Some(RewardClass::Minus1));
        assert_eq!(RewardClass::from_reward(0.0), None);
        assert!((RewardClass::Plus6.reward() - 6.0).abs() < 1e-12);
    }
}
