//! Model input windows around an anchor pooled frame, and which pooled frame an event
//! falls in.
//!
//! Pooled frame `i` stands for the time from the previous pooled frame (exclusive) to its
//! own timestamp (inclusive): its values pool the rows up to that moment. The first
//! frame covers one grid step before its timestamp. Events and annotation intervals are
//! placed on frames by these spans.

use serde::{Deserialize, Serialize};

use super::features::{FAU_LEN, HEAD_LEN, PooledFrame};

/// How many pooled frames a window takes before and after its anchor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct WindowSpec {
    /// `k`: frames before the anchor.
    pub before: usize,
    /// `l`: frames after the anchor.
    pub after: usize,
}

impl WindowSpec {
    /// The reference checkpoint's window: `k = 0`, `l = 12` (13 frames).
    pub const REFERENCE: Self = Self { before: 0, after: 12 };

    /// Frames in a window, `k + l + 1` (never zero).
    pub fn frames(self) -> usize {
        self.before + self.after + 1
    }

    /// The frame indices of the window around `anchor` in a sequence of `frame_count`
    /// frames, first to last; indices past either end repeat the first or last frame.
    ///
    /// Empty when there are no frames; an anchor past the end is treated as the last.
    pub fn indices(self, anchor: usize, frame_count: usize) -> impl Iterator<Item = usize> {
        let last = frame_count.checked_sub(1);
        let steps = if last.is_some() { self.frames() } else { 0 };
        (0..steps).filter_map(move |offset| {
            let last = last?;
            let index = (anchor + offset).saturating_sub(self.before);
            Some(index.min(last))
        })
    }
}

impl Default for WindowSpec {
    fn default() -> Self {
        Self::REFERENCE
    }
}

/// One model input: the window's FAU and head parts, each flattened in frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// `35 * (k + l + 1)` values.
    pub fau: Vec<f64>,
    /// `54 * (k + l + 1)` values.
    pub head: Vec<f64>,
}

/// The window around `anchor`, or `None` when there are no frames or the anchor is past
/// the end.
pub fn window(frames: &[PooledFrame], anchor: usize, spec: WindowSpec) -> Option<Window> {
    if anchor >= frames.len() {
        return None;
    }
    let mut fau = Vec::with_capacity(FAU_LEN * spec.frames());
    let mut head = Vec::with_capacity(HEAD_LEN * spec.frames());
    for index in spec.indices(anchor, frames.len()) {
        let frame = frames.get(index)?;
        fau.extend_from_slice(frame.fau());
        head.extend_from_slice(frame.head());
    }
    Some(Window { fau, head })
}

/// The time span `(start, end]` pooled frame `index` stands for, in seconds.
pub fn frame_span(frames: &[PooledFrame], index: usize) -> Option<(f64, f64)> {
    let end = frames.get(index)?.timestamp;
    let start = if let Some(previous) = index.checked_sub(1).and_then(|i| frames.get(i)) {
        previous.timestamp
    } else {
        let step = frames.get(1).map_or(0.0, |next| next.timestamp - end);
        // A lone frame stands for its instant only, yet the open start must exclude it.
        if step > 0.0 { end - step } else { end - f64::EPSILON.max(end.abs() * 1e-12) }
    };
    Some((start, end))
}

/// The pooled frame that contains time `t` (seconds on the OpenFace clock): the first
/// whose timestamp is at or after `t`, provided `t` is within the first frame's span;
/// `None` for times outside the recording.
pub fn event_frame(frames: &[PooledFrame], t: f64) -> Option<usize> {
    let index = frames.partition_point(|f| f.timestamp < t);
    let (start, end) = frame_span(frames, index)?;
    (t > start && t <= end).then_some(index)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::features::FRAME_LEN;

    fn frames(timestamps: &[f64]) -> Vec<PooledFrame> {
        timestamps
            .iter()
            .enumerate()
            .map(|(i, &timestamp)| {
                let mut values = [0.0; FRAME_LEN];
                values.fill(i as f64);
                PooledFrame { frame: i as u64 + 1, timestamp, values }
            })
            .collect()
    }

    #[test]
    fn edge_windows_repeat_the_first_and_last_frames() {
        let spec = WindowSpec { before: 2, after: 3 };
        assert_eq!(spec.indices(0, 10).collect::<Vec<_>>(), [0, 0, 0, 1, 2, 3]);
        assert_eq!(spec.indices(5, 10).collect::<Vec<_>>(), [3, 4, 5, 6, 7, 8]);
        assert_eq!(spec.indices(8, 10).collect::<Vec<_>>(), [6, 7, 8, 9, 9, 9]);
        assert_eq!(spec.indices(0, 0).count(), 0);
    }

    #[test]
    fn windows_flatten_each_part_in_frame_order() {
        let frames = frames(&[0.0, 0.2, 0.4]);
        let window = window(&frames, 1, WindowSpec { before: 1, after: 2 }).unwrap();
        assert_eq!(window.fau.len(), 4 * FAU_LEN);
        assert_eq!(window.head.len(), 4 * HEAD_LEN);
        let firsts: Vec<f64> = window.fau.chunks(FAU_LEN).map(|c| c[0]).collect();
        assert_eq!(firsts, [0.0, 1.0, 2.0, 2.0]);
        let firsts: Vec<f64> = window.head.chunks(HEAD_LEN).map(|c| c[0]).collect();
        assert_eq!(firsts, [0.0, 1.0, 2.0, 2.0]);
        assert_eq!(super::window(&frames, 3, WindowSpec::REFERENCE), None);
        assert_eq!(super::window(&[], 0, WindowSpec::REFERENCE), None);
    }

    #[test]
    fn events_fall_in_the_frame_whose_span_contains_them() {
        let frames = frames(&[1.0, 1.2, 1.4]);
        assert_eq!(event_frame(&frames, 0.79), None);
        assert_eq!(event_frame(&frames, 0.81), Some(0));
        assert_eq!(event_frame(&frames, 1.0), Some(0));
        assert_eq!(event_frame(&frames, 1.05), Some(1));
        assert_eq!(event_frame(&frames, 1.2), Some(1));
        assert_eq!(event_frame(&frames, 1.4), Some(2));
        assert_eq!(event_frame(&frames, 1.41), None);
        assert_eq!(event_frame(&frames[..1], 1.0), Some(0));
        assert_eq!(event_frame(&frames[..1], 0.99), None);
        assert_eq!(event_frame(&[], 1.0), None);
    }
}
