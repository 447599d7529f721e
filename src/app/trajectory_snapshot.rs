//! The snapshot the robot-trajectory views draw: a trajectory on its table at one moment
//! (the Robot sorting view, Observe, Replay and the recordings of a trajectory).

use crate::sorting::arm::{self, Pose, Vec3};
use crate::sorting::table::Table;
use crate::sorting::trajectory::{Placement, Sample, Trajectory};

/// What the trajectory view shows.
#[derive(Debug, Clone)]
pub struct TrajectorySnapshot<'a> {
    pub title: &'a str,
    pub table: &'a Table,
    pub sample: &'a Sample,
    pub pose: Pose,
    /// Every object's id, position and placement.
    pub scene: Vec<(String, Vec3, Placement)>,
    pub time_s: f64,
    pub duration_s: f64,
    pub total: i32,
    pub playing: bool,
    pub speed: f64,
}

/// A trajectory on its table, under a title: what the view draws a moment of.
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryOnTable<'a> {
    pub title: &'a str,
    pub trajectory: &'a Trajectory,
    pub table: &'a Table,
}

impl<'a> TrajectoryOnTable<'a> {
    /// The view of sample `index` (clamped), playing or not at `speed` x real time.
    pub fn at(self, index: usize, playing: bool, speed: f64) -> TrajectorySnapshot<'a> {
        let samples = &self.trajectory.samples;
        let sample = &samples[index.min(samples.len().saturating_sub(1))];
        TrajectorySnapshot {
            title: self.title,
            table: self.table,
            sample,
            pose: arm::pose(&sample.joints),
            scene: self.trajectory.scene_at(self.table, sample.time_s),
            time_s: sample.time_s,
            duration_s: self.trajectory.duration_s(),
            total: self.trajectory.return_at(sample.time_s),
            playing,
            speed,
        }
    }
}
