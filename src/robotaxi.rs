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
//! - [`python`]: the authors' Python randomness (MT19937 `random`, CPython 3.6 set
//!   order), to regenerate their study run.
//! - [`study_agent`]: the study's run regenerated from the authors' seed, and recordings
//!   checked move by move against the study agent.
//! - [`statistics`]: per-step task statistics of a recorded episode (`Q*`, optimality,
//!   `Q^pi_b`, advantages, surprise) by Monte Carlo rollouts.

pub mod agents;
pub mod dynamics;
pub mod episode;
pub mod field;
pub mod planner;
pub mod python;
pub mod record;
pub mod statistics;
pub mod study_agent;
pub mod verify;

pub use agents::{
    Agent, BeliefDrivenAgent, KeyboardDriver, MixedAgent, PseudoOptimalAgent, RandomAgent,
};
pub use dynamics::{Action, Env, EpisodeConfig, RewardConfig, StepOutcome};
pub use field::{Bus, Cell, Field, Heading, ObjectKind, Point};
pub use planner::{Planner, RewardMapping};
pub use record::{RecordError, Recording};
