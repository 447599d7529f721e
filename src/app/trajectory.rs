//! The state of a robot-trajectory playback: the time shown, playing or paused, how fast.

use super::action::Action;
use super::cursor::Cursor;
use super::keymap::{Binding, TRAJECTORY};
use super::trajectory_snapshot::{TrajectoryOnTable, TrajectorySnapshot};
use super::view::{Outcome, View};
use crate::sorting::table::Table;
use crate::sorting::trajectory::{SAMPLE_HZ, Trajectory};

/// Playback speeds as multiples of real time.
pub const SPEEDS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
const REAL_TIME: usize = 2;
/// How far one step key moves (seconds).
const STEP_S: f64 = 0.5;

/// A trajectory being played back on its table.
#[derive(Debug, Clone)]
pub struct TrajectoryPlayback {
    title: String,
    trajectory: Trajectory,
    table: Table,
    cursor: Cursor,
}

impl TrajectoryPlayback {
    /// Starts paused at time 0, at real time.
    pub fn new(title: impl Into<String>, trajectory: Trajectory, table: Table) -> Self {
        let last = trajectory.samples.len().saturating_sub(1);
        Self {
            title: title.into(),
            trajectory,
            table,
            cursor: Cursor::new(last, &SPEEDS, REAL_TIME, SAMPLE_HZ),
        }
    }

    /// Shows the sample at `time_s`, pausing (clamped to the trajectory).
    pub fn seek_time(&mut self, time_s: f64) {
        self.cursor.seek((time_s.max(0.0) * SAMPLE_HZ).round() as usize);
    }

    /// Shows sample `index` (clamped), pausing.
    pub fn seek(&mut self, index: usize) {
        self.cursor.seek(index);
    }

    /// The sample on screen.
    pub fn index(&self) -> usize {
        self.cursor.index()
    }

    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    pub fn table(&self) -> &Table {
        &self.table
    }

    pub fn duration_s(&self) -> f64 {
        self.trajectory.duration_s()
    }

    pub fn snapshot(&self) -> TrajectorySnapshot<'_> {
        let shown = TrajectoryOnTable {
            title: &self.title,
            trajectory: &self.trajectory,
            table: &self.table,
        };
        shown.at(self.cursor.index(), self.cursor.is_playing(), self.cursor.speed())
    }

    pub fn is_playing(&self) -> bool {
        self.cursor.is_playing()
    }
}

impl View for TrajectoryPlayback {
    fn keys(&self) -> Vec<Binding> {
        TRAJECTORY.iter().map(|&binding| binding.when(self.cursor.can(binding.action))).collect()
    }

    fn update(&mut self, action: Action) -> Outcome {
        self.cursor.apply(action, (STEP_S * SAMPLE_HZ) as usize)
    }

    fn animating(&self) -> bool {
        self.is_playing()
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::sorting::builtin::builtin;

    fn playback() -> TrajectoryPlayback {
        let trajectory = builtin().unwrap().remove(0);
        TrajectoryPlayback::new("test", trajectory, Table::standard())
    }

    #[test]
    fn plays_in_real_time_and_stops_at_the_end() {
        let mut playback = playback();
        playback.update(Action::TogglePlay);
        playback.update(Action::Tick(Duration::from_secs(1)));
        assert!((playback.snapshot().time_s - 1.0).abs() < 1e-9);
        playback.update(Action::Faster);
        playback.update(Action::Tick(Duration::from_secs(60)));
        assert!(!playback.is_playing());
        assert!((playback.snapshot().time_s - playback.duration_s()).abs() < 1e-9);
        assert_eq!(playback.snapshot().total, 2);
    }

    #[test]
    fn steps_by_half_seconds_and_seeks_within_the_trajectory() {
        let mut playback = playback();
        playback.update(Action::StepForward);
        assert!((playback.snapshot().time_s - 0.5).abs() < 1e-9);
        playback.update(Action::StepBack);
        playback.update(Action::StepBack);
        assert!(playback.snapshot().time_s.abs() < 1e-9);
        playback.seek_time(1e6);
        assert!((playback.snapshot().time_s - playback.duration_s()).abs() < 1e-9);
    }
}
