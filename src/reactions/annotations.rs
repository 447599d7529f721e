//! Annotations: gesture and sentiment intervals, their JSON file format, and the 10
//! binary channels per pooled frame that the mapping's auxiliary task predicts.
//!
//! Intervals are seconds on the OpenFace clock, like the reactions they describe. A
//! channel is on for a pooled frame when an interval of that channel overlaps the frame's
//! span (see [`super::windows::frame_span`]), which is what max-pooling per-frame marks
//! gives.

use serde::{Deserialize, Serialize};

use super::error::ReactionsError;
use super::features::PooledFrame;
use super::windows::{WindowSpec, frame_span};

/// The annotation file format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Number of annotation channels per pooled frame.
pub const CHANNELS: usize = 10;

/// The 7 gestures then the 3 sentiments, in channel order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    Smile,
    Pout,
    EyebrowRaise,
    EyebrowFrown,
    HeadNod,
    HeadShake,
    EyeRoll,
    Positive,
    Negative,
    Neutral,
}

impl Channel {
    pub const ALL: [Self; CHANNELS] = [
        Self::Smile,
        Self::Pout,
        Self::EyebrowRaise,
        Self::EyebrowFrown,
        Self::HeadNod,
        Self::HeadShake,
        Self::EyeRoll,
        Self::Positive,
        Self::Negative,
        Self::Neutral,
    ];

    /// Position in a frame's channel vector.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used in files and column headers.
    pub fn name(self) -> &'static str {
        match self {
            Self::Smile => "smile",
            Self::Pout => "pout",
            Self::EyebrowRaise => "eyebrow_raise",
            Self::EyebrowFrown => "eyebrow_frown",
            Self::HeadNod => "head_nod",
            Self::HeadShake => "head_shake",
            Self::EyeRoll => "eye_roll",
            Self::Positive => "positive",
            Self::Negative => "negative",
            Self::Neutral => "neutral",
        }
    }
}

/// One marked stretch of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    pub channel: Channel,
    /// Seconds on the OpenFace clock.
    pub onset_s: f64,
    pub offset_s: f64,
}

/// A session's annotations, as stored in `annotations.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Annotations {
    pub format_version: u32,
    /// In onset order.
    pub intervals: Vec<Interval>,
}

impl Default for Annotations {
    fn default() -> Self {
        Self::new(Vec::new())
    }
}

/// The channels of one pooled frame, indexed by [`Channel::index`].
pub type Channels = [bool; CHANNELS];

impl Annotations {
    /// Annotations from intervals, sorted by onset (stable).
    pub fn new(mut intervals: Vec<Interval>) -> Self {
        intervals.sort_by(|a, b| a.onset_s.total_cmp(&b.onset_s));
        Self { format_version: FORMAT_VERSION, intervals }
    }

    /// Reads the JSON format, checking version and intervals; `source` names the file.
    pub fn from_json(text: &str, source: &str) -> Result<Self, ReactionsError> {
        let annotations: Self = serde_json::from_str(text)
            .map_err(|e| ReactionsError::AnnotationsJson { file: source.to_owned(), source: e })?;
        if annotations.format_version != FORMAT_VERSION {
            return Err(ReactionsError::AnnotationsVersion {
                file: source.to_owned(),
                found: annotations.format_version,
                supported: FORMAT_VERSION,
            });
        }
        for (index, interval) in annotations.intervals.iter().enumerate() {
            let problem = if !interval.onset_s.is_finite() || !interval.offset_s.is_finite() {
                Some("onset and offset must be finite numbers")
            } else if interval.offset_s < interval.onset_s {
                Some("offset is before onset")
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(ReactionsError::BadInterval {
                    file: source.to_owned(),
                    index,
                    channel: interval.channel.name(),
                    problem,
                });
            }
        }
        Ok(Self::new(annotations.intervals))
    }

    /// The JSON text of these annotations (pretty, one interval per line block).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("annotations are plain data with finite numbers")
    }

    /// The channels of every pooled frame.
    pub fn channels(&self, frames: &[PooledFrame]) -> Vec<Channels> {
        let mut channels = vec![[false; CHANNELS]; frames.len()];
        for interval in &self.intervals {
            let first = frames.partition_point(|f| f.timestamp < interval.onset_s);
            for (index, slot) in channels.iter_mut().enumerate().skip(first) {
                let Some((start, _)) = frame_span(frames, index) else {
                    break;
                };
                if start >= interval.offset_s {
                    break;
                }
                slot[interval.channel.index()] = true;
            }
        }
        channels
    }
}

/// The annotation target of the window around `anchor`: `10 * (k + l + 1)` values of 0
/// or 1, frame by frame; `None` when the anchor is past the end.
pub fn window_channels(channels: &[Channels], anchor: usize, spec: WindowSpec) -> Option<Vec<f64>> {
    if anchor >= channels.len() {
        return None;
    }
    let mut out = Vec::with_capacity(CHANNELS * spec.frames());
    for index in spec.indices(anchor, channels.len()) {
        out.extend(channels.get(index)?.iter().map(|&on| f64::from(u8::from(on))));
    }
    Some(out)
}

#[cfg(test)]
#[expect(clippy::float_cmp, reason = "annotation targets are exact 0/1 values")]
mod tests {
    use super::*;
    use crate::reactions::features::FRAME_LEN;

    fn frames(n: usize, step: f64) -> Vec<PooledFrame> {
        (0..n)
            .map(|i| PooledFrame {
                frame: i as u64 + 1,
                timestamp: i as f64 * step,
                values: [0.0; FRAME_LEN],
            })
            .collect()
    }

    fn on(channels: &[Channels], channel: Channel) -> Vec<usize> {
        channels.iter().enumerate().filter(|(_, c)| c[channel.index()]).map(|(i, _)| i).collect()
    }

    #[test]
    fn intervals_light_the_frames_they_overlap() {
        let annotations = Annotations::new(vec![
            Interval { channel: Channel::HeadNod, onset_s: 0.25, offset_s: 0.65 },
            Interval { channel: Channel::Positive, onset_s: 0.4, offset_s: 0.4 },
            Interval { channel: Channel::Smile, onset_s: 5.0, offset_s: 6.0 },
        ]);
        // Frames at 0.0, 0.2, ..., 1.0: frame i spans (0.2 (i-1), 0.2 i].
        let channels = annotations.channels(&frames(6, 0.2));
        assert_eq!(on(&channels, Channel::HeadNod), [2, 3, 4]);
        assert_eq!(on(&channels, Channel::Positive), [2]);
        assert_eq!(on(&channels, Channel::Smile), Vec::<usize>::new());
        let target = window_channels(&channels, 2, WindowSpec { before: 1, after: 1 }).unwrap();
        assert_eq!(target.len(), 30);
        assert_eq!(target[Channel::HeadNod.index()], 0.0);
        assert_eq!(target[10 + Channel::HeadNod.index()], 1.0);
        assert_eq!(target[10 + Channel::Positive.index()], 1.0);
        assert_eq!(target[20 + Channel::Positive.index()], 0.0);
    }

    #[test]
    fn json_round_trips_and_bad_files_name_the_problem() {
        let annotations = Annotations::new(vec![Interval {
            channel: Channel::EyebrowFrown,
            onset_s: 1.5,
            offset_s: 2.25,
        }]);
        let json = annotations.to_json();
        assert!(json.contains("\"channel\": \"eyebrow_frown\""), "{json}");
        assert_eq!(Annotations::from_json(&json, "a.json").unwrap(), annotations);

        let backwards = json.replace("2.25", "1.0");
        let error = Annotations::from_json(&backwards, "a.json").unwrap_err();
        assert_eq!(
            error.to_string(),
            "a.json: annotation 0 (eyebrow_frown): offset is before onset"
        );
        let unknown = json.replace("eyebrow_frown", "grimace");
        let error = Annotations::from_json(&unknown, "a.json").unwrap_err();
        assert_eq!(error.to_string(), "a.json: not a valid annotations file");
        let future = json.replace("\"format_version\": 1", "\"format_version\": 2");
        assert!(Annotations::from_json(&future, "a.json").is_err());
    }

    #[test]
    fn channel_order_matches_the_spec() {
        let names: Vec<&str> = Channel::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [
                "smile",
                "pout",
                "eyebrow_raise",
                "eyebrow_frown",
                "head_nod",
                "head_shake",
                "eye_roll",
                "positive",
                "negative",
                "neutral"
            ]
        );
        assert!(Channel::ALL.iter().enumerate().all(|(i, c)| c.index() == i));
    }
}
