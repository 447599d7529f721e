//! Aligning OpenFace's clock with the session clock.
//!
//! OpenFace stamps each frame with seconds since its capture started; the session
//! notes when each line arrived. A line stamped `τ` that arrives at `a` was captured at
//! session time `τ + offset` and then delayed by some latency `≥ 0`, so
//! `a - τ = offset + latency`. As LSL does, the offset is estimated as the smallest
//! `a - τ` over a sliding window (the line that was delayed least); the spread, how much
//! later than that a typical line arrived, is the median minus the minimum.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::format::round_us;

/// A spread (median minus minimum of arrival minus timestamp) above this is a warning
/// in the views, the progress lines and `session check`: frames that arrive that late
/// and unevenly place reactions less precisely than a gesture lasts.
pub const SPREAD_WARNING_S: f64 = 0.5;

/// The sliding window of the live estimate, in seconds of arrival time.
pub const WINDOW_S: f64 = 10.0;

/// The warning for a clock-offset spread above [`SPREAD_WARNING_S`].
pub fn spread_warning(spread_s: f64) -> String {
    format!(
        "CLOCK SPREAD {spread_s:.2} s > {SPREAD_WARNING_S} s: frames arrive late and unevenly \
         (OpenFace's 8 KB output buffer filled by short rows, or a loaded machine), so \
         reactions reach the agent late; OpenFace started by empathic (--openface) writes \
         rows long enough to arrive within a few frames"
    )
}

/// An offset estimate: session time minus reaction time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClockEstimate {
    pub offset_s: f64,
    /// Median minus minimum of `arrival - timestamp`.
    pub spread_s: f64,
    /// How many lines the estimate rests on.
    pub samples: usize,
}

/// The running estimate over the last [`WINDOW_S`] seconds of arrivals.
#[derive(Debug, Clone)]
pub struct ClockEstimator {
    window_s: f64,
    /// Arrival time and `arrival - timestamp` of the lines in the window.
    recent: VecDeque<(f64, f64)>,
}

impl Default for ClockEstimator {
    fn default() -> Self {
        Self::new(WINDOW_S)
    }
}

impl ClockEstimator {
    pub fn new(window_s: f64) -> Self {
        Self { window_s, recent: VecDeque::new() }
    }

    /// Takes in one line's arrival time and OpenFace timestamp.
    pub fn push(&mut self, arrival_s: f64, timestamp_s: f64) {
        if !(arrival_s.is_finite() && timestamp_s.is_finite()) {
            return;
        }
        self.recent.push_back((arrival_s, arrival_s - timestamp_s));
        while self.recent.front().is_some_and(|&(a, _)| arrival_s - a > self.window_s) {
            self.recent.pop_front();
        }
    }

    /// Forgets everything: OpenFace restarted and its timestamps start over.
    pub fn reset(&mut self) {
        self.recent.clear();
    }

    /// The estimate over the window, `None` before the first line.
    pub fn estimate(&self) -> Option<ClockEstimate> {
        summarise(self.recent.iter().map(|&(_, d)| d).collect())
    }
}

/// The estimate over a whole set of `(arrival, timestamp)` pairs (one segment of a
/// recorded session).
pub fn estimate(pairs: impl IntoIterator<Item = (f64, f64)>) -> Option<ClockEstimate> {
    summarise(
        pairs
            .into_iter()
            .filter(|(a, t)| a.is_finite() && t.is_finite())
            .map(|(a, t)| a - t)
            .collect(),
    )
}

fn summarise(mut differences: Vec<f64>) -> Option<ClockEstimate> {
    differences.sort_by(f64::total_cmp);
    let min = *differences.first()?;
    let median = differences[differences.len() / 2];
    Some(ClockEstimate {
        offset_s: round_us(min),
        spread_s: round_us(median - min),
        samples: differences.len(),
    })
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn the_minimum_difference_recovers_an_injected_offset() {
        // Frames every 1/30 s, captured 12.5 s before the session clock's zero, arriving
        // after 5 to 60 ms of latency (a few lines arrive almost at once).
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let offset = -12.5;
        let pairs: Vec<(f64, f64)> = (0..900)
            .map(|i| {
                let stamp = 20.0 + f64::from(i) / 30.0;
                let latency = if i % 97 == 0 { 0.001 } else { rng.random_range(0.005..0.060) };
                (stamp + offset + latency, stamp)
            })
            .collect();
        let whole = estimate(pairs.iter().copied()).unwrap();
        assert!((whole.offset_s - offset).abs() < 0.002, "{whole:?}");
        assert!(whole.spread_s > 0.02 && whole.spread_s < 0.04, "{whole:?}");
        assert_eq!(whole.samples, 900);

        let mut live = ClockEstimator::default();
        for &(a, t) in &pairs {
            live.push(a, t);
        }
        let windowed = live.estimate().unwrap();
        assert!((windowed.offset_s - offset).abs() < 0.002, "{windowed:?}");
        assert!(windowed.samples <= 301, "only the last 10 s: {windowed:?}");
    }

    #[test]
    fn the_window_follows_a_changed_offset_and_reset_forgets() {
        let mut live = ClockEstimator::new(2.0);
        for i in 0..100 {
            let t = f64::from(i) * 0.1;
            live.push(t + 1.0, t);
        }
        assert!((live.estimate().unwrap().offset_s - 1.0).abs() < 1e-12);
        for i in 100..200 {
            let t = f64::from(i) * 0.1;
            live.push(t + 0.5, t);
        }
        assert!((live.estimate().unwrap().offset_s - 0.5).abs() < 1e-12);
        live.reset();
        assert_eq!(live.estimate(), None);
        live.push(f64::NAN, 1.0);
        assert_eq!(live.estimate(), None);
        assert_eq!(estimate([]), None);
    }
}
