//! Online learning (INFERENCE.md, H2): the belief-driven agent drives Robotaxi while a
//! person watches; after each pickup, once the reaction window around it is complete
//! (its look-ahead has arrived), the mapping's output on that window updates the belief
//! over the six reward rankings and the agent re-plans.
//!
//! - [`learner`]: reaction frames in, belief updates out (clock-agnostic: pickups are
//!   placed on the reaction clock by the caller).
//! - [`run`]: one episode of the agent with its learner, logged step by step.
//! - [`trial`]: a simulated observer watching a run on a simulated clock, beside the
//!   random policy on the same fields, and the H2 counts over trials.

pub mod learner;
pub mod run;
pub mod trial;

pub use learner::{AUTHORS_OUTPUTS, BeliefUpdate, Learner};
pub use run::{AUTHORS_PAUSE_S, OnlineRun, OnlineStep};
pub use trial::{OnlineSettings, OnlineSummary, Trial, run_trials, summarise};

/// Which agent learns online.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OnlineAgent {
    /// The principled loop: each pickup's complete window updates the belief, and the
    /// agent re-chooses its ranking at once.
    Principled,
    /// The authors' online agent ([`OnlineRun::new`] with it, [`Learner::authors`]).
    Authors,
}

impl OnlineAgent {
    pub fn name(self) -> &'static str {
        match self {
            Self::Principled => "principled",
            Self::Authors => "authors",
        }
    }
}

/// What can stop online learning.
#[derive(Debug, thiserror::Error)]
pub enum OnlineError {
    #[error(transparent)]
    Mapping(#[from] crate::mapping::MappingError),
    #[error(transparent)]
    Inference(#[from] crate::inference::InferenceError),
    #[error(transparent)]
    Belief(#[from] crate::robotaxi::agents::BeliefError),
    #[error(transparent)]
    Stats(#[from] crate::stats::StatsError),
    #[error("{0}")]
    Settings(String),
}
