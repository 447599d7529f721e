//! What every playback shares: the index on screen, playing or paused, how fast, and
//! the step, seek and speed keys.

use std::time::Duration;

use super::action::Action;
use super::view::Outcome;

/// A position in something played back index by index (steps, samples).
#[derive(Debug, Clone)]
pub struct Cursor {
    index: usize,
    last: usize,
    playing: bool,
    /// The speeds on offer and the one chosen.
    speeds: &'static [f64],
    speed: usize,
    /// Indices per second at a speed of 1.
    rate: f64,
    /// Played since the index on screen was reached.
    since: Duration,
}

impl Cursor {
    /// Paused at index 0 of `0..=last`, at `speeds[speed]` x `rate` indices per second.
    pub fn new(last: usize, speeds: &'static [f64], speed: usize, rate: f64) -> Self {
        let speed = speed.min(speeds.len().saturating_sub(1));
        Self { index: 0, last, playing: false, speeds, speed, rate, since: Duration::ZERO }
    }

    /// Handles the playback keys (the step keys move `step` indices) and time passing;
    /// other actions are left to the caller.
    pub fn apply(&mut self, action: Action, step: usize) -> Outcome {
        match action {
            Action::TogglePlay => {
                if self.index == self.last {
                    self.index = 0;
                }
                self.playing = !self.playing;
                self.since = Duration::ZERO;
            }
            Action::StepForward => self.seek(self.index + step),
            Action::StepBack => self.seek(self.index.saturating_sub(step)),
            Action::First => self.seek(0),
            Action::Last => self.seek(self.last),
            Action::Faster => self.speed = (self.speed + 1).min(self.speeds.len() - 1),
            Action::Slower => self.speed = self.speed.saturating_sub(1),
            Action::Tick(elapsed) => self.advance(elapsed),
            _ => return Outcome::Ignored,
        }
        Outcome::Used
    }

    /// Whether a playback action would change anything now (disabled keys are dimmed).
    pub fn can(&self, action: Action) -> bool {
        match action {
            Action::StepForward | Action::Last => self.index < self.last,
            Action::StepBack | Action::First => self.index > 0,
            Action::Faster => self.speed + 1 < self.speeds.len(),
            Action::Slower => self.speed > 0,
            _ => true,
        }
    }

    fn advance(&mut self, elapsed: Duration) {
        if !self.playing {
            return;
        }
        let period = Duration::from_secs_f64(1.0 / (self.rate * self.speed()));
        self.since += elapsed;
        while self.since >= period && self.index < self.last {
            self.since -= period;
            self.index += 1;
        }
        if self.index == self.last {
            self.playing = false;
        }
    }

    /// Shows `index` (clamped), pausing.
    pub fn seek(&mut self, index: usize) {
        self.index = index.min(self.last);
        self.since = Duration::ZERO;
        self.playing = false;
    }

    pub fn index(&self) -> usize {
        self.index
    }

    pub fn last(&self) -> usize {
        self.last
    }

    pub fn is_playing(&self) -> bool {
        self.playing
    }

    /// The chosen speed.
    pub fn speed(&self) -> f64 {
        self.speeds[self.speed]
    }
}
