//! What the Robotaxi views show of an episode at one moment, copied out of whichever
//! state holds the episode (a replay, a live or a driven episode).

use crate::robotaxi::{Field, ObjectKind, RewardConfig};

/// Whether the episode is moving and at what pace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Playback {
    Playing {
        steps_per_second: f64,
    },
    Paused {
        steps_per_second: f64,
    },
    /// Someone steers with the arrow keys while the episode runs.
    Driving {
        steps_per_second: f64,
    },
    Finished,
}

/// The figures of an episode at the step on screen.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeSnapshot<'a> {
    pub title: &'a str,
    pub field: &'a Field,
    /// Step on screen (0: the initial field) and the episode's length.
    pub step: usize,
    pub last: usize,
    pub reward: i32,
    pub total: i64,
    pub taken: Option<ObjectKind>,
    /// The favourite object of the active policy, when known.
    pub policy_target: Option<ObjectKind>,
    /// The ranking a belief-driven agent follows (an index into the six rankings).
    pub ranking: Option<usize>,
    pub rewards: RewardConfig,
    pub playback: Playback,
}
