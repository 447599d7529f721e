//! Robotaxi, the paper's training task: the field, its dynamics, the study's agents,
//! and the authors' legacy `.record` episodes.
//!
//! - [`field`]: cells, the bus, objects.
//! - [`dynamics`]: the wall rule, respawning, rewards, a seeded [`dynamics::Env`].
//! - [`planner`]: value iteration on the static map.
//! - [`agents`]: pseudo-optimal, mixed (study), belief-driven, random and keyboard agents.
//! - [`record`]: the legacy format, read and written.
//! - [`verify`]: checks a recording transition by transition against the rules.
//! - [`episode`]: playing agents in the environment, and episodes as observer timelines.
//! - [`statistics`]: per-step task statistics of a recorded episode (`Q*`, optimality,
//!   `Q^pi_b`, advantages, surprise) by Monte Carlo rollouts.

pub mod agents;
pub mod dynamics;
pub mod episode;
pub mod field;
pub mod planner;
pub mod record;
pub mod statistics;
pub mod verify;

pub use agents::{
    Agent, BeliefDrivenAgent, KeyboardDriver, MixedAgent, PseudoOptimalAgent, RandomAgent,
};
pub use dynamics::{Action, Env, EpisodeConfig, RewardConfig, StepOutcome};
pub use field::{Bus, Cell, Field, Heading, ObjectKind, Point};
pub use planner::{Planner, RewardMapping};
pub use record::{RecordError, Recording};
