//! What the reaction plots show: chosen channels of a reaction stream over a span of
//! time, read from the frames OpenFace wrote and the pooled frames computed from them.

use std::ops::Range;

use super::features::{PooledFrame, SPECTRUM};
use super::openface::{Frame, au_r};

/// The action units plotted, with their place in [`super::openface::AU_R`]: smiling,
/// frowning and the lip-corner pull-down that signal approval and disapproval.
pub const PLOTTED_AUS: [(&str, usize); 3] =
    [("AU12", au_r("AU12")), ("AU04", au_r("AU04")), ("AU15", au_r("AU15"))];

/// Seconds of reactions the plots show, up to the moment on screen.
pub const PLOT_SPAN_S: f64 = 8.0;

/// Points of one channel, `(seconds on the reaction clock, value)`.
pub type Points = Vec<(f64, f64)>;

/// The nod and shake spectra of one pooled frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    pub nod: Vec<f64>,
    pub shake: Vec<f64>,
}

/// A reaction stream ready to be plotted.
#[derive(Debug, Clone, Default)]
pub struct ReactionTrace {
    frames: Vec<Frame>,
    pooled: Vec<PooledFrame>,
}

impl ReactionTrace {
    /// The raw and pooled frames of one stream, each in time order.
    pub fn new(frames: Vec<Frame>, pooled: Vec<PooledFrame>) -> Self {
        Self { frames, pooled }
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Adds a frame that arrived (and the pooled frame it completed, if any), letting go
    /// of what is more than `keep_s` older: a live stream's plots. Frames come in time
    /// order; a stream that starts over starts a new trace.
    pub fn push(&mut self, frame: Frame, pooled: Option<PooledFrame>, keep_s: f64) {
        let start = frame.timestamp - keep_s;
        self.frames.push(frame);
        self.pooled.extend(pooled);
        let old = self.frames.partition_point(|f| f.timestamp < start);
        self.frames.drain(..old);
        let old = self.pooled.partition_point(|f| f.timestamp < start);
        self.pooled.drain(..old);
    }

    /// The first and last raw frame's reaction-clock seconds.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        Some((self.frames.first()?.timestamp, self.frames.last()?.timestamp))
    }

    fn raw_in(&self, span: Range<f64>) -> &[Frame] {
        let start = self.frames.partition_point(|f| f.timestamp < span.start);
        let end = self.frames.partition_point(|f| f.timestamp <= span.end);
        &self.frames[start..end.max(start)]
    }

    fn pooled_in(&self, span: Range<f64>) -> &[PooledFrame] {
        let start = self.pooled.partition_point(|f| f.timestamp < span.start);
        let end = self.pooled.partition_point(|f| f.timestamp <= span.end);
        &self.pooled[start..end.max(start)]
    }

    /// The intensity (0 to 5) of action unit `au` (an index into `AU_R`) in `span`,
    /// tracked frames only.
    pub fn au_intensity(&self, au: usize, span: Range<f64>) -> Points {
        self.raw_in(span)
            .iter()
            .filter(|f| f.success)
            .filter_map(|f| f.au_r.get(au).map(|&v| (f.timestamp, v)))
            .collect()
    }

    /// The intensities of [`PLOTTED_AUS`] in `span`, each with its name.
    pub fn plotted_aus(&self, span: &Range<f64>) -> Vec<(&'static str, Points)> {
        PLOTTED_AUS.iter().map(|&(name, au)| (name, self.au_intensity(au, span.clone()))).collect()
    }

    /// OpenFace's tracking confidence (0 to 1) in `span`.
    pub fn confidence(&self, span: Range<f64>) -> Points {
        self.raw_in(span).iter().map(|f| (f.timestamp, f.confidence)).collect()
    }

    /// Nod and shake energy (the first two head-motion features) in `span`.
    pub fn head_energy(&self, span: Range<f64>) -> [Points; 2] {
        let pooled = self.pooled_in(span);
        [0, 1].map(|k| pooled.iter().map(|p| (p.timestamp, p.head()[k])).collect())
    }

    /// The nod and shake spectra of the last pooled frame at or before `time_s`.
    pub fn spectrum_at(&self, time_s: f64) -> Option<Spectrum> {
        let end = self.pooled.partition_point(|f| f.timestamp <= time_s);
        let frame = self.pooled.get(end.checked_sub(1)?)?;
        let head = frame.head();
        Some(Spectrum {
            nod: head[2..2 + SPECTRUM].to_vec(),
            shake: head[2 + SPECTRUM..2 + 2 * SPECTRUM].to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::features::{Stride, extract};

    fn frame(n: u64) -> Frame {
        let t = n as f64 / 30.0;
        let mut au_r = [0.0; crate::reactions::openface::AU_R.len()];
        au_r[8] = t;
        let pose = [0.0, 0.0, 0.0, (t * 12.0).sin() * 0.2, 0.0, 0.0];
        Frame {
            frame: n + 1,
            face_id: 0,
            timestamp: t,
            confidence: 0.9,
            success: n % 10 != 0,
            au_c: [0.0; crate::reactions::openface::AU_C.len()],
            au_r,
            pose,
        }
    }

    fn trace() -> ReactionTrace {
        let frames: Vec<Frame> = (0..300).map(frame).collect();
        let pooled = extract(&frames, Stride::new(5).unwrap());
        ReactionTrace::new(frames, pooled)
    }

    #[test]
    fn a_live_trace_keeps_only_its_last_seconds() {
        let frames: Vec<Frame> = (0..300).map(frame).collect();
        let pooled = extract(&frames, Stride::new(5).unwrap());
        let mut live = ReactionTrace::default();
        let mut pooled = pooled.into_iter().peekable();
        for frame in frames {
            let completed = pooled.next_if(|p| p.timestamp <= frame.timestamp);
            live.push(frame, completed, 2.0);
        }
        let (first, last) = live.time_range().unwrap();
        assert!((last - 299.0 / 30.0).abs() < 1e-9 && (last - first - 2.0).abs() < 0.04);
        let before = live.plotted_aus(&(0.0..first - 0.01));
        assert_eq!(before.iter().map(|au| au.1.len()).sum::<usize>(), 0, "let go of");
        let energy = live.head_energy(first..last);
        assert!(!energy[0].is_empty() && energy[0].iter().all(|p| p.0 >= first));
    }

    #[test]
    fn a_span_holds_the_tracked_frames_inside_it() {
        let points = trace().au_intensity(8, 1.0..2.0);
        assert_eq!(points.len(), 27, "30 frames, every tenth untracked");
        assert!(points.iter().all(|&(t, v)| (1.0..=2.0).contains(&t) && (v - t).abs() < 1e-12));
        assert!(trace().au_intensity(8, 20.0..30.0).is_empty());
        assert!(trace().au_intensity(99, 1.0..2.0).is_empty());
    }

    #[test]
    fn nodding_shows_in_the_energy_and_the_spectrum() {
        let trace = trace();
        let [nod, shake] = trace.head_energy(5.0..9.0);
        assert!(!nod.is_empty() && nod.len() == shake.len());
        assert!(nod.iter().any(|&(_, e)| e > 0.0) && shake.iter().all(|&(_, e)| e.abs() < 1e-12));
        let spectrum = trace.spectrum_at(8.0).unwrap();
        assert_eq!(spectrum.nod.len(), SPECTRUM);
        assert!(trace.spectrum_at(-1.0).is_none());
    }
}
