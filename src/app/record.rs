//! The record view (`empathic record`): one session shown and recorded live, a Robotaxi
//! episode or a robot trajectory, ticked by the runtime from the session's start. The
//! application is locked on it and closes when the session is recorded to its end.

use super::action::Action;
use super::keymap::{Binding, RECORD};
use super::recording::{RecordingRun, RecordingSession};
use super::trajectory_recording::TrajectorySession;
use super::view::{Outcome, View};

/// What `empathic record` shows and records.
#[derive(Debug)]
pub enum RecordRun {
    Episode(RecordingSession),
    Trajectory(TrajectorySession),
}

impl RecordRun {
    /// The session being recorded.
    pub fn live(&self) -> &dyn RecordingRun {
        match self {
            Self::Episode(live) => live,
            Self::Trajectory(live) => live,
        }
    }

    /// The session being recorded, to drive it by other means than the view.
    pub fn live_mut(&mut self) -> &mut dyn RecordingRun {
        match self {
            Self::Episode(live) => live,
            Self::Trajectory(live) => live,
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
                self.live_mut().update(action);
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
