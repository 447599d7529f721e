//! Samples for the mapping: windows of pooled frames around non-zero-reward events,
//! grouped by (subject, episode), built from what a recorded session provides.

use serde::{Deserialize, Serialize};

use super::MappingError;
use super::config::{ANNOTATION_CHANNELS, FRAME_FEATURES, Window};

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
    /// `frames x 89` values, frame-major.
    pub window: Vec<f32>,
    pub class: RewardClass,
    /// `frames x 10` annotation bits (0/1), frame-major; `None` for unannotated sessions.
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
}

/// Samples of a cohort for one window.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    pub window: Window,
    pub episodes: Vec<EpisodeSamples>,
}

/// A non-zero reward the observer saw, on the reaction stream's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardEvent {
    pub time_s: f64,
    pub class: RewardClass,
}

/// An annotated interval of one channel (0..7 gestures, 7..10 sentiments), inclusive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnnotationSpan {
    pub channel: usize,
    pub start_s: f64,
    pub end_s: f64,
}

/// What a session provides for training: pooled frames with their times, the reward
/// events, and the annotations if the session was annotated.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeFrames {
    pub key: EpisodeKey,
    /// Pooled frames (89 values each) in time order.
    pub frames: Vec<[f32; FRAME_FEATURES]>,
    /// Time of each pooled frame, seconds, ascending, on the events' clock.
    pub times_s: Vec<f64>,
    pub events: Vec<RewardEvent>,
    pub annotations: Option<Vec<AnnotationSpan>>,
}

impl EpisodeFrames {
    /// Checks that frames and times agree, times ascend and annotation channels exist.
    pub fn validate(&self) -> Result<(), MappingError> {
        let bad = |message: String| {
            Err(MappingError::Episode {
                subject: self.key.subject.clone(),
                episode: self.key.episode.clone(),
                message,
            })
        };
        if self.frames.len() != self.times_s.len() {
            return bad(format!(
                "{} pooled frames but {} frame times",
                self.frames.len(),
                self.times_s.len()
            ));
        }
        if self.frames.is_empty() {
            return bad("no pooled frames".to_owned());
        }
        if let Some(i) =
            self.times_s.windows(2).position(|pair| pair[0].total_cmp(&pair[1]).is_ge())
        {
            return bad(format!("frame times do not ascend at pooled frame {}", i + 1));
        }
        let spans = self.annotations.iter().flatten();
        if let Some(span) = spans.clone().find(|span| span.channel >= ANNOTATION_CHANNELS) {
            return bad(format!(
                "annotation channel {} (there are {ANNOTATION_CHANNELS})",
                span.channel
            ));
        }
        Ok(())
    }

    /// Index of the pooled frame containing time `t`: the last one at or before `t`
    /// (the first frame for events before it).
    fn frame_at(&self, t: f64) -> usize {
        self.times_s.partition_point(|&time| time <= t).saturating_sub(1)
    }

    /// The annotation bits of pooled frame `index` (a channel is on when its span covers
    /// the frame's time).
    fn annotation_bits(
        &self,
        spans: &[AnnotationSpan],
        index: usize,
    ) -> [f32; ANNOTATION_CHANNELS] {
        let mut bits = [0.0; ANNOTATION_CHANNELS];
        let t = self.times_s.get(index).copied().unwrap_or(f64::NAN);
        for span in spans {
            if let Some(bit) = bits.get_mut(span.channel)
                && span.start_s <= t
                && t <= span.end_s
            {
                *bit = 1.0;
            }
        }
        bits
    }

    /// One sample per event: the window around the pooled frame containing the event,
    /// repeating the first or last frame at the edges.
    pub fn samples(&self, window: Window) -> Result<EpisodeSamples, MappingError> {
        self.validate()?;
        let last = self.frames.len() - 1;
        let frame_indices = |anchor: usize| {
            (0..window.frames())
                .map(move |offset| (anchor + offset).saturating_sub(window.before).min(last))
        };
        let samples = self
            .events
            .iter()
            .map(|event| {
                let anchor = self.frame_at(event.time_s);
                let mut values = Vec::with_capacity(window.values());
                for index in frame_indices(anchor) {
                    values.extend_from_slice(&self.frames[index]);
                }
                let annotations = self.annotations.as_deref().map(|spans| {
                    frame_indices(anchor)
                        .flat_map(|index| self.annotation_bits(spans, index))
                        .collect()
                });
                Sample { window: values, class: event.class, annotations }
            })
            .collect();
        Ok(EpisodeSamples { key: self.key.clone(), samples })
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
    pub fn samples(&self, window: Window) -> Result<SampleSet, MappingError> {
        let episodes = self
            .episodes
            .iter()
            .map(|episode| episode.samples(window))
            .collect::<Result<_, _>>()?;
        Ok(SampleSet { window, episodes })
    }

    /// The (subject, episode) keys, in cohort order.
    pub fn keys(&self) -> Vec<EpisodeKey> {
        self.episodes.iter().map(|episode| episode.key.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode() -> EpisodeFrames {
        let frames = (0..6).map(|i| [i as f32; FRAME_FEATURES]).collect();
        EpisodeFrames {
            key: EpisodeKey { subject: "s1".into(), episode: "e1".into() },
            frames,
            times_s: (0..6).map(|i| f64::from(i) * 0.5).collect(),
            events: vec![
                RewardEvent { time_s: 0.7, class: RewardClass::Plus6 },
                RewardEvent { time_s: 2.9, class: RewardClass::Minus5 },
            ],
            annotations: Some(vec![AnnotationSpan { channel: 3, start_s: 0.4, end_s: 1.0 }]),
        }
    }

    #[test]
    fn windows_anchor_on_the_containing_frame_and_repeat_edges() {
        let set = episode().samples(Window { before: 1, after: 2 }).unwrap();
        let first_values: Vec<f32> =
            set.samples[0].window.chunks(FRAME_FEATURES).map(|f| f[0]).collect();
        // 0.7 s lies in frame 1 (0.5 s); window frames 0, 1, 2, 3.
        assert_eq!(first_values, [0.0, 1.0, 2.0, 3.0]);
        let last_values: Vec<f32> =
            set.samples[1].window.chunks(FRAME_FEATURES).map(|f| f[0]).collect();
        // 2.9 s lies in frame 5; frames 4, 5, 5, 5.
        assert_eq!(last_values, [4.0, 5.0, 5.0, 5.0]);
        let bits = set.samples[0].annotations.as_ref().unwrap();
        let channel3: Vec<f32> = bits.chunks(ANNOTATION_CHANNELS).map(|f| f[3]).collect();
        // The span 0.4..1.0 s covers frames 1 (0.5 s) and 2 (1.0 s).
        assert_eq!(channel3, [0.0, 1.0, 1.0, 0.0]);
        assert!((bits.iter().sum::<f32>() - 2.0).abs() < 1e-6);
    }

    #[test]
    fn inconsistent_episodes_are_rejected_with_their_key() {
        let mut bad = episode();
        bad.times_s[3] = 0.1;
        let err = bad.samples(Window::PAPER).unwrap_err().to_string();
        assert!(err.contains("s1") && err.contains("e1") && err.contains("frame 3"), "{err}");
        let mut bad = episode();
        bad.annotations = Some(vec![AnnotationSpan { channel: 10, start_s: 0.0, end_s: 1.0 }]);
        assert!(bad.samples(Window::PAPER).unwrap_err().to_string().contains("channel 10"));
    }

    #[test]
    fn reward_values_map_to_classes() {
        assert_eq!(RewardClass::from_reward(-1.0), Some(RewardClass::Minus1));
        assert_eq!(RewardClass::from_reward(0.0), None);
        assert!((RewardClass::Plus6.reward() - 6.0).abs() < 1e-12);
    }
}
