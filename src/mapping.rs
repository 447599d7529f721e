//! The reaction mapping (stage 1, MAPPING.md): a network from windows of pooled OpenFace
//! frames to the reward class of the event they follow, its loss, training protocol,
//! random search and checkpoints. The network's passes are written by hand over `f32`
//! buffers; candle serves checkpoint I/O (safetensors, the reference's PyTorch file).
//!
//! - [`config`]: hyper-parameters (`RawHyperParams::check` gives `HyperParams`).
//! - [`model`]: the network with the reference's tensor names: eval mode, and training
//!   mode's forward and backward passes.
//! - [`dense`]: its fully connected layers' products, vectorised at run time.
//! - [`loss`]: the objective of Sec. 5 and its gradient.
//! - [`optim`]: Adam, as PyTorch computes it.
//! - [`dataset`]: samples from what a session provides, grouped by (subject, episode).
//! - [`protocol`]: the holdout episode, per-subject folds and the final split (Appx. F.1).
//! - [`train`]: the training loop with early stopping, progress as [`train::TrainEvent`]s.
//! - [`search`]: random search over hyper-parameters, parallel, streamed and resumable.
//! - [`run`]: a whole run (search, final models, curves, summary) in one output folder.
//! - [`predict`]: class probabilities for every full window of a recording.
//! - [`checkpoint`]: safetensors + JSON sidecar, and the reference's PyTorch import.

pub mod checkpoint;
pub mod config;
pub mod dataset;
pub mod dense;
pub mod loss;
pub mod model;
pub mod optim;
pub mod predict;
pub mod protocol;
pub mod run;
pub mod search;
pub mod train;

use std::path::PathBuf;

/// What can go wrong building, training, saving or loading a reaction mapping.
#[derive(Debug, thiserror::Error)]
pub enum MappingError {
    #[error("hyper-parameter `{setting}` is {value}, expected {expected}")]
    BadSetting { setting: &'static str, value: String, expected: &'static str },
    #[error("a window has {found} values, expected {expected} (frames x 89)")]
    WindowSize { expected: usize, found: usize },
    #[error("{path}: {message}")]
    /// A checkpoint, sidecar or search results file that cannot be used.
    File { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("subject {subject}, episode {episode}: {message}")]
    Episode { subject: String, episode: String, message: String },
    #[error("{0}")]
    Protocol(String),
    #[error("training was cancelled")]
    Cancelled,
    #[error("a lock was poisoned by a panicking thread")]
    Poisoned,
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}
