//! Beliefs over Robotaxi's six reward rankings, updated from the mapping's class
//! probabilities one event at a time (spec: INFERENCE.md; paper Appx. H).
//!
//! A ranking ([`RewardMapping::RANKINGS`]) gives each object type one of the values
//! -5, -1, +6; an event of type `q` with class probabilities `[P(-5), P(-1), P(+6)]`
//! is explained by ranking `m` with likelihood `P(m(q))`. The [`Belief`] holds the
//! log posterior under an [`UpdateRule`], which every output should state (`belief`);
//! the rankings as predictions, and Kendall's tau between them, are in `ranking`.
//!
//! [`RewardMapping::RANKINGS`]: crate::robotaxi::planner::RewardMapping::RANKINGS

mod belief;
mod ranking;

pub use belief::{Belief, InferenceError, UpdateRule, map_preferring};
pub use ranking::{RANKING_COUNT, TRUE_RANKING, class_of_value, predicted_class, ranking_tau};
