//! Sessions: one person observing one episode, recorded live, imported from separately
//! recorded parts, or generated from the simulated observer; read back for replay,
//! training and evaluation (SESSIONS.md).
//!
//! - [`format`](mod@format): the files of a session folder and their serde types.
//! - [`name`]: session and participant names; new folders, never overwriting.
//! - [`recorder`]: appending and syncing while recording; writing whole sessions.
//! - [`open`]: reading a session back, recovering what a crash cut off.
//! - [`segment`]: one OpenFace run of a session, read a line at a time.
//! - [`plan`]: the episode shown: a seeded agent played ahead, or a recording.
//! - [`data`]: what replay, training and export read from a session.
//! - [`cohort`]: many sessions at once, grouped by participant; the mapping's cohort.
//! - [`clock`]: aligning OpenFace's clock with the session clock.
//! - [`import`]: a session from a `.record` episode and an OpenFace CSV.
//! - [`simulated`]: cohorts of simulated persons watching episodes.
//! - [`markers`]: the game's events as markers (XDF files and the LSL outlet).
//! - [`outlets`]: the sessions a command records, published live on LSL (`--lsl`).
//! - [`export`]: legacy `.record`, feature and window CSVs.
//! - [`xdf`](mod@xdf): a session as one XDF file, and a LabRecorder file as a session.
//! - [`check`]: what a set of sessions holds and whether it is usable.
//! - `error`: what can go wrong, naming the session file and the remedy.

pub mod check;
pub mod clock;
pub mod cohort;
pub mod data;
pub mod export;
pub mod format;
pub mod import;
pub mod markers;
pub mod name;
pub mod open;
pub mod outlets;
pub mod plan;
pub mod recorder;
pub mod segment;
pub mod simulated;
pub mod xdf;

mod error;

pub use cohort::SessionSet;
pub use data::{RewardEvent, TrainingEpisode};
pub use error::{Recovery, SessionError};
pub use open::Session;
pub use recorder::Recorder;
pub use segment::{Alignment, ReactionSegment};
