//! Reactions: OpenFace output (recorded, live or simulated) turned into model input.
//!
//! The path is the same whatever produced the reactions (FEATURES.md): CSV lines are
//! parsed one at a time against a header's [`openface::Columns`], each
//! [`openface::Frame`] goes through one [`features::FeatureExtractor`], and the pooled
//! frames it emits are cut into model [`windows`] around events. [`annotations`] turn
//! gesture intervals into the 10 auxiliary channels; [`observer`] is a seeded model of a
//! person that writes what OpenFace would; [`live`] follows a CSV as it is written;
//! [`trace`] picks the channels the views plot; [`process`] runs OpenFace itself as a
//! child of a session. Errors name the file and line (`error`).

pub mod annotations;
pub mod features;
pub mod live;
pub mod observer;
pub mod openface;
pub mod process;
pub mod trace;
pub mod windows;

mod error;

pub use error::{LineProblem, ReactionsError};
