//! The reference feature pipeline (FEATURES.md): per tracked frame an 89-value vector
//! (18 AU presences, 17 AU intensities, 54 head-motion values), max-pooled over the last
//! 5 frames and emitted every `stride` rows.
//!
//! One [`FeatureExtractor`] serves recorded files, live input and the simulated observer:
//! push frames in row order and collect what it emits, or [`pool`] them as they are read.

use std::convert::Infallible;
use std::fmt;
use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

use super::error::ReactionsError;
use super::openface::{AU_C, AU_R, Frame};

/// Values per pooled frame.
pub const FRAME_LEN: usize = FAU_LEN + HEAD_LEN;
/// Facial-action-unit values per frame (presences then intensities): `[0, 35)`.
pub const FAU_LEN: usize = AU_C.len() + AU_R.len();
/// Head-motion values per frame: `[35, 89)`.
pub const HEAD_LEN: usize = 54;
/// Where the binarised intensities sit in a frame vector (after the presences).
const AU_R_RANGE: std::ops::Range<usize> = AU_C.len()..FAU_LEN;
/// Frames pooled into one model frame.
const POOL: usize = 5;
/// Tracked frames averaged into the baseline head pose.
const BASELINE_FRAMES: usize = 25;
/// Length of the rotation windows and the nod/shake histories.
const HISTORY: usize = 50;
/// Real spectrum values kept per history (`HISTORY / 2 + 1`).
pub const SPECTRUM: usize = HISTORY / 2 + 1;

/// Emit a pooled frame every `stride` data rows (1 = the reference live detector,
/// 5 = one pooled frame per 1/6 s at 30 Hz, the default for training).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "usize", into = "usize")]
pub struct Stride(usize);

impl Stride {
    /// The reference live detector's stride.
    pub const LIVE: Self = Self(1);
    /// The default stride for training on recorded sessions at 30 Hz.
    pub const DEFAULT: Self = Self(5);

    pub fn new(rows: usize) -> Result<Self, ReactionsError> {
        if rows == 0 { Err(ReactionsError::ZeroStride(rows)) } else { Ok(Self(rows)) }
    }

    pub fn rows(self) -> usize {
        self.0
    }
}

impl Default for Stride {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl TryFrom<usize> for Stride {
    type Error = ReactionsError;
    fn try_from(rows: usize) -> Result<Self, Self::Error> {
        Self::new(rows)
    }
}

impl From<Stride> for usize {
    fn from(stride: Stride) -> Self {
        stride.0
    }
}

impl fmt::Display for Stride {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// One model frame: the pooled 89 values and the raw row it was emitted at.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledFrame {
    /// The emitting row's OpenFace `frame` number.
    pub frame: u64,
    /// The emitting row's `timestamp`, seconds since capture start.
    pub timestamp: f64,
    pub values: [f64; FRAME_LEN],
}

impl PooledFrame {
    /// The facial-action-unit part `[0, 35)`: presences then binarised intensities.
    pub fn fau(&self) -> &[f64] {
        &self.values[..FAU_LEN]
    }

    /// The head-motion part `[35, 89)`.
    pub fn head(&self) -> &[f64] {
        &self.values[FAU_LEN..]
    }
}

/// The names of the 89 values, in order (used as CSV column names).
pub fn feature_names() -> Vec<String> {
    let mut names: Vec<String> = AU_C.iter().chain(&AU_R).map(|&n| n.to_owned()).collect();
    names.push("nod_energy".into());
    names.push("shake_energy".into());
    names.extend((0..SPECTRUM).map(|k| format!("nod_fft_{k}")));
    names.extend((0..SPECTRUM).map(|k| format!("shake_fft_{k}")));
    names
}

/// Turns frames, in row order, into pooled frames.
pub struct FeatureExtractor {
    stride: usize,
    /// Data rows pushed so far (tracked or not).
    rows: usize,
    head: HeadMotion,
    /// The last [`POOL`] frame vectors, oldest overwritten first.
    pool: [[f64; FRAME_LEN]; POOL],
    /// How many of `pool` hold vectors (grows to [`POOL`]).
    pooled: usize,
    /// Where the next vector goes in `pool`.
    next: usize,
}

impl fmt::Debug for FeatureExtractor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FeatureExtractor")
            .field("stride", &self.stride)
            .field("rows", &self.rows)
            .field("tracked", &self.head.tracked)
            .finish_non_exhaustive()
    }
}

impl FeatureExtractor {
    /// A fresh extractor; FFT plans for every history length are made here, once.
    pub fn new(stride: Stride) -> Self {
        Self {
            stride: stride.rows(),
            rows: 0,
            head: HeadMotion::new(),
            pool: [[0.0; FRAME_LEN]; POOL],
            pooled: 0,
            next: 0,
        }
    }

    pub fn stride(&self) -> Stride {
        Stride(self.stride)
    }

    /// Processes the next data row; returns a pooled frame when this row emits one.
    pub fn push(&mut self, frame: &Frame) -> Option<PooledFrame> {
        let row = self.rows;
        self.rows += 1;
        if frame.success {
            let slot = &mut self.pool[self.next];
            slot[..AU_C.len()].copy_from_slice(&frame.au_c);
            slot[AU_R_RANGE].copy_from_slice(&frame.au_r);
            self.head.push(&frame.pose, &mut slot[FAU_LEN..]);
        } else if self.pooled > 0 {
            let newest = self.pool[(self.next + POOL - 1) % POOL];
            self.pool[self.next] = newest;
        } else {
            return None;
        }
        self.next = (self.next + 1) % POOL;
        self.pooled = (self.pooled + 1).min(POOL);
        (row % self.stride == 0).then(|| self.pooled_frame(frame))
    }

    fn pooled_frame(&self, frame: &Frame) -> PooledFrame {
        let mut values = self.pool[0];
        for vector in &self.pool[1..self.pooled] {
            for (max, &v) in values.iter_mut().zip(vector) {
                *max = max.max(v);
            }
        }
        for v in &mut values[AU_R_RANGE] {
            *v = if *v >= 1.0 { 1.0 } else { 0.0 };
        }
        PooledFrame { frame: frame.frame, timestamp: frame.timestamp, values }
    }
}

/// Runs a whole recording through a fresh extractor.
pub fn extract(frames: &[Frame], stride: Stride) -> Vec<PooledFrame> {
    let Ok(pooled) =
        pool(frames.iter().copied().map(Ok::<_, Infallible>), stride).collect::<Result<_, _>>();
    pooled
}

/// Pools frames as they are read (from a [`FrameReader`](super::openface::FrameReader)):
/// each pooled frame comes as soon as its row is in, so memory holds the pooling window,
/// not the recording. An error of the input ends the frames.
pub fn pool<E>(
    frames: impl IntoIterator<Item = Result<Frame, E>>,
    stride: Stride,
) -> impl Iterator<Item = Result<PooledFrame, E>> {
    let mut extractor = FeatureExtractor::new(stride);
    let mut frames = frames.into_iter();
    let mut failed = false;
    std::iter::from_fn(move || {
        while !failed {
            match frames.next()? {
                Ok(frame) => {
                    if let Some(pooled) = extractor.push(&frame) {
                        return Some(Ok(pooled));
                    }
                }
                Err(error) => {
                    failed = true;
                    return Some(Err(error));
                }
            }
        }
        None
    })
}

/// The head-motion state: baseline pose, rotation windows, nod/shake histories, spectra.
struct HeadMotion {
    /// Tracked frames seen.
    tracked: usize,
    baseline_sum: [f64; 6],
    baseline: [f64; 6],
    pitch: [f64; HISTORY],
    yaw: [f64; HISTORY],
    /// Nod and shake histories as one complex signal (nod + i shake), oldest first
    /// once `history_start` is applied.
    history: [Complex<f64>; HISTORY],
    history_len: usize,
    history_start: usize,
    /// One forward plan per history length 1..=50, made once.
    plans: Vec<Arc<dyn Fft<f64>>>,
    buffer: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl HeadMotion {
    fn new() -> Self {
        let mut planner = FftPlanner::new();
        let plans: Vec<Arc<dyn Fft<f64>>> =
            (1..=HISTORY).map(|n| planner.plan_fft_forward(n)).collect();
        let scratch_len = plans.iter().map(|p| p.get_inplace_scratch_len()).max().unwrap_or(0);
        Self {
            tracked: 0,
            baseline_sum: [0.0; 6],
            baseline: [0.0; 6],
            pitch: [0.0; HISTORY],
            yaw: [0.0; HISTORY],
            history: [Complex::new(0.0, 0.0); HISTORY],
            history_len: 0,
            history_start: 0,
            plans,
            buffer: vec![Complex::new(0.0, 0.0); HISTORY],
            scratch: vec![Complex::new(0.0, 0.0); scratch_len],
        }
    }

    /// Updates the state with one tracked frame's pose and writes its 54 values.
    fn push(&mut self, pose: &[f64; 6], out: &mut [f64]) {
        let n = self.tracked;
        self.tracked += 1;
        if n < BASELINE_FRAMES {
            let count = (n + 1) as f64;
            for ((sum, mean), &value) in
                self.baseline_sum.iter_mut().zip(&mut self.baseline).zip(pose)
            {
                *sum += value;
                *mean = *sum / count;
            }
        }
        let rx = pose[3] - self.baseline[3];
        let ry = pose[4] - self.baseline[4];
        if n == 0 {
            self.pitch = [rx; HISTORY];
            self.yaw = [ry; HISTORY];
        } else {
            self.pitch[n % HISTORY] = rx;
            self.yaw[n % HISTORY] = ry;
        }
        let nod = rx - mean(&self.pitch);
        let shake = ry - mean(&self.yaw);
        self.remember(Complex::new(nod, shake));
        out[0] = 10.0 * nod * nod;
        out[1] = 10.0 * shake * shake;
        let (nod_spectrum, shake_spectrum) = out[2..].split_at_mut(SPECTRUM);
        self.spectra(nod_spectrum, shake_spectrum);
    }

    fn remember(&mut self, value: Complex<f64>) {
        if self.history_len < HISTORY {
            self.history[self.history_len] = value;
            self.history_len += 1;
        } else {
            self.history[self.history_start] = value;
            self.history_start = (self.history_start + 1) % HISTORY;
        }
    }

    /// Real parts of the unnormalised DFTs of the nod and shake histories, zero-padded.
    ///
    /// Both real signals go through one complex FFT of `nod + i shake`: with
    /// `Z = FFT(z)`, `Re X_nod[k] = (Re Z[k] + Re Z[L-k]) / 2` and
    /// `Re X_shake[k] = (Im Z[k] + Im Z[L-k]) / 2`.
    fn spectra(&mut self, nod: &mut [f64], shake: &mut [f64]) {
        let len = self.history_len;
        let (newest, oldest) = self.history[..len].split_at(self.history_start);
        let buffer = &mut self.buffer[..len];
        buffer[..oldest.len()].copy_from_slice(oldest);
        buffer[oldest.len()..].copy_from_slice(newest);
        self.plans[len - 1].process_with_scratch(buffer, &mut self.scratch);
        nod.fill(0.0);
        shake.fill(0.0);
        for k in 0..=len / 2 {
            let a = buffer[k];
            let b = buffer[(len - k) % len];
            nod[k] = 0.5 * (a.re + b.re);
            shake[k] = 0.5 * (a.im + b.im);
        }
    }
}

fn mean(values: &[f64; HISTORY]) -> f64 {
    values.iter().sum::<f64>() / HISTORY as f64
}

#[cfg(test)]
#[expect(clippy::float_cmp, reason = "flags and baselines checked here are exact in binary")]
mod tests {
    use super::*;

    fn tracked(frame: u64, rx: f64, ry: f64) -> Frame {
        Frame {
            frame,
            face_id: 0,
            timestamp: frame as f64 / 30.0,
            confidence: 0.9,
            success: true,
            au_c: [0.0; crate::reactions::openface::AU_C.len()],
            au_r: [0.0; crate::reactions::openface::AU_R.len()],
            pose: [0.0, 0.0, 0.0, rx, ry, 0.0],
        }
    }

    /// The spectrum by the definition, `X_k = sum_j x_j exp(-2 pi i k j / L)`.
    fn naive_real_dft(x: &[f64]) -> Vec<f64> {
        let len = x.len() as f64;
        (0..=x.len() / 2)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(j, v)| v * (2.0 * std::f64::consts::PI * (k * j) as f64 / len).cos())
                    .sum()
            })
            .collect()
    }

    #[test]
    fn spectra_match_the_definition_for_every_history_length() {
        let mut head = HeadMotion::new();
        let mut out = [0.0; HEAD_LEN];
        for n in 0..120_u32 {
            let t = f64::from(n);
            head.push(
                &[0.0, 0.0, 0.0, (t * 0.7).sin() * 0.1, (t * 0.3).cos() * 0.05, 0.0],
                &mut out,
            );
            let len = head.history_len;
            let ordered: Vec<Complex<f64>> =
                (0..len).map(|i| head.history[(head.history_start + i) % len]).collect();
            let nod: Vec<f64> = ordered.iter().map(|c| c.re).collect();
            let shake: Vec<f64> = ordered.iter().map(|c| c.im).collect();
            let (want_nod, want_shake) = (naive_real_dft(&nod), naive_real_dft(&shake));
            for k in 0..SPECTRUM {
                let (a, b) = (want_nod.get(k).copied().unwrap_or(0.0), out[2 + k]);
                assert!((a - b).abs() < 1e-12, "n {n} k {k}: {a} vs {b}");
                let (a, b) = (want_shake.get(k).copied().unwrap_or(0.0), out[2 + SPECTRUM + k]);
                assert!((a - b).abs() < 1e-12, "n {n} k {k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn stride_counts_all_rows_and_untracked_rows_repeat_the_newest_vector() {
        let mut extractor = FeatureExtractor::new(Stride::new(2).unwrap());
        let mut untracked = tracked(1, 5.0, 5.0);
        untracked.success = false;
        // Rows before the first tracked one emit nothing, even on the stride grid.
        assert_eq!(extractor.push(&untracked), None);
        let mut first = tracked(2, 0.0, 0.0);
        first.au_r[3] = 1.5;
        first.au_c[3] = 1.0;
        assert_eq!(extractor.push(&first), None);
        let mut gap = untracked;
        gap.frame = 3;
        let emitted = extractor.push(&gap).unwrap();
        assert_eq!(emitted.frame, 3);
        assert_eq!(emitted.values[3], 1.0);
        assert_eq!(emitted.values[18 + 3], 1.0, "1.5 binarises to 1");
        assert_eq!(extractor.push(&tracked(4, 0.0, 0.0)), None);
        assert_eq!(extractor.push(&tracked(5, 0.0, 0.0)).unwrap().frame, 5);
    }

    #[test]
    fn intensities_binarise_at_one() {
        let mut frame = tracked(1, 0.0, 0.0);
        frame.au_r[0] = 0.999;
        frame.au_r[1] = 1.0;
        let pooled = extract(&[frame], Stride::LIVE);
        assert_eq!(pooled[0].values[18], 0.0);
        assert_eq!(pooled[0].values[19], 1.0);
    }

    #[test]
    fn pooling_takes_the_max_over_the_last_five_frames() {
        let frames: Vec<Frame> = (0..8)
            .map(|i| {
                let mut f = tracked(i + 1, 0.0, 0.0);
                f.au_c[0] = if i == 1 { 1.0 } else { 0.0 };
                f
            })
            .collect();
        let pooled = extract(&frames, Stride::LIVE);
        let presence: Vec<f64> = pooled.iter().map(|p| p.values[0]).collect();
        assert_eq!(presence, [0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn baseline_freezes_after_25_tracked_frames() {
        let mut head = HeadMotion::new();
        let mut out = [0.0; HEAD_LEN];
        for n in 0..40 {
            head.push(&[f64::from(n), 0.0, 0.0, 0.0, 0.0, 0.0], &mut out);
        }
        assert_eq!(head.baseline[0], 12.0, "mean of 0..=24");
    }

    #[test]
    fn feature_names_cover_the_vector() {
        let names = feature_names();
        assert_eq!(names.len(), FRAME_LEN);
        assert_eq!(names[18], "AU01_r");
        assert_eq!(names[35], "nod_energy");
        assert_eq!(names[88], "shake_fft_25");
    }

    #[test]
    fn zero_stride_is_refused() {
        assert!(Stride::new(0).is_err());
        assert!(serde_json::from_str::<Stride>("0").is_err());
        assert_eq!(serde_json::from_str::<Stride>("5").unwrap(), Stride::DEFAULT);
    }
}
