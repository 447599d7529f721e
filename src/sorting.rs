//! The robotic sorting task (the paper's deployment domain, SORTING.md): a Franka Panda
//! puts objects into a recycling bin, +2 for a can, -1 for anything else.
//!
//! - [`arm`]: forward kinematics from the Panda's DH parameters, inverse kinematics.
//! - [`table`]: the bin and the objects on the table (`table.json`).
//! - [`trajectory`]: the 40 Hz trajectory file, its checks, its events and the
//!   observer's timeline.
//! - [`builtin`]: the eight trajectories made from key-frames.

pub mod arm;
pub mod builtin;
pub mod table;
pub mod trajectory;

pub use table::Table;
pub use trajectory::Trajectory;
