//! The record view (`empathic record`): one session shown and recorded live, a Robotaxi
//! episode or a robot trajectory, on the wall clock since the session's start. The
//! application is locked on it and closes when the session is recorded to its end.

use std::time::Instant;

use super::action::Action;
use super::keymap::{Binding, RECORD};
use super::recording::{RecordingRun, RecordingSession};
use super::trajectory_recording::TrajectorySession;
use super::view::{Outcome, View};

/// A live session ticked by the wall clock since its own start, so its steps and the
/// reaction arrivals share one clock whenever in the event loop it began.
#[derive(Debug)]
pub struct WallClocked<L> {
    pub live: L,
    last_tick: Instant,
}

impl<L: RecordingRun> WallClocked<L> {
    /// `start` is the instant the session was started with.
    pub fn new(live: L, start: Instant) -> Self {
        Self { live, last_tick: start }
    }

    pub fn update(&mut self, action: Action) {
        if let Action::Tick(_) = action {
            let now = Instant::now();
            self.live.update(Action::Tick(now - self.last_tick));
            self.last_tick = now;
        } else {
            self.live.update(action);
        }
    }
}

/// What `empathic record` shows and records.
#[derive(Debug)]
pub enum RecordRun {
    Episode(WallClocked<RecordingSession>),
    Trajectory(WallClocked<TrajectorySession>),
}

impl RecordRun {
    /// The session being recorded.
    pub fn live(&self) -> &dyn RecordingRun {
        match self {
            Self::Episode(clocked) => &clocked.live,
            Self::Trajectory(clocked) => &clocked.live,
        }
    }

    /// The session being recorded, to drive it by other means than the view.
    pub fn live_mut(&mut self) -> &mut dyn RecordingRun {
        match self {
            Self::Episode(clocked) => &mut clocked.live,
            Self::Trajectory(clocked) => &mut clocked.live,
        }
    }

    fn update_clocked(&mut self, action: Action) {
        match self {
            Self::Episode(clocked) => clocked.update(action),
            Self::Trajectory(clocked) => clocked.update(action),
        }
    }
}

impl View for RecordRun {
    fn keys(&self) -> Vec<Binding> {
        RECORD.to_vec()
    }

    /// Pauses and ticks the session; quitting is the application's (the command
    /// finalises the session after it closes).
    fn update(&mut self, action: Action) -> Outcome {
        match action {
            Action::TogglePlay | Action::Tick(_) => {
                self.update_clocked(action);
                Outcome::Used
            }
            _ => Outcome::Ignored,
        }
    }

    fn animating(&self) -> bool {
        true
    }

    fn is_done(&self) -> bool {
        self.live().is_complete()
    }
}
