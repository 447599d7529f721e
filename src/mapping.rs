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
    /// No participant has the usable sessions the protocol needs; `usable` holds each
    /// participant's count, in name order.
    #[error(
        "no participant has the {needed} usable sessions the protocol needs ({})",
        short_of_sessions(.usable)
    )]
    TooFewSessions { needed: usize, usable: Vec<(String, usize)> },
    #[error("training was cancelled")]
    Cancelled,
    #[error("a lock was poisoned by a panicking thread")]
    Poisoned,
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// Participants named under an error before "and N more": the line stays about a
/// terminal's width however many there are.
const LISTED_PARTICIPANTS: usize = 4;

impl MappingError {
    /// Lines that explain the error below its one line (none for most errors).
    pub fn details(&self) -> Vec<String> {
        match self {
            Self::TooFewSessions { usable, .. } => {
                let each: Vec<String> = usable.iter().map(|(p, n)| format!("{p}: {n}")).collect();
                vec![
                    "per participant: one session held out, one for validation or the test half, \
                     one for training"
                        .to_owned(),
                    format!(
                        "usable sessions per participant: {}",
                        crate::report::first_of(&each, LISTED_PARTICIPANTS)
                    ),
                ]
            }
            _ => Vec::new(),
        }
    }
}

/// How many participants have how many usable sessions, most first ("200 have 2, 50
/// have 1"): a line of bounded length however many participants there are.
fn short_of_sessions(usable: &[(String, usize)]) -> String {
    let mut by_count = std::collections::BTreeMap::<usize, usize>::new();
    for (_, sessions) in usable {
        *by_count.entry(*sessions).or_default() += 1;
    }
    if by_count.is_empty() {
        return "none has a usable session".to_owned();
    }
    let groups: Vec<String> = by_count
        .iter()
        .rev()
        .map(|(sessions, participants)| {
            let verb = if *participants == 1 { "has" } else { "have" };
            format!("{participants} {verb} {sessions}")
        })
        .collect();
    groups.join(", ")
}
