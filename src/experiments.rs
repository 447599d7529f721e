//! The paper's experiments as library code: each takes sessions and models and returns
//! what its report shows (the command line only parses and prints).
//!
//! - [`robot`]: H3, robot sorting trajectories ranked by the positivity of reactions.

pub mod robot;
