//! empathic: learning from implicit human feedback (EMPATHIC, Cui, Zhang et al., CoRL 2020).
//!
//! A person watches an agent; their facial reactions (OpenFace features) are mapped by a
//! small network to the reward of what the agent just did; the agent updates a belief over
//! reward functions and improves its behaviour.
//!
//! Module map (domain code never imports the UI):
//! - [`timeline`]: what an observer sees happen, shared by every task.
//! - [`robotaxi`]: the training task, its agents and the legacy recordings.
//! - [`reactions`]: OpenFace CSVs (recorded, live, simulated) to model input windows.
//! - [`mapping`]: the candle reaction mapping: network, loss, training protocol, checkpoints.
//! - [`inference`]: beliefs over the six reward rankings, updated event by event.
//! - [`experiments`]: the paper's experiments (H1, priors, proxies, null control, H2, H3) and their reports.
//! - [`online`]: online learning: the belief-driven agent learning from reactions (H2).
//! - [`stats`]: the significance tests of the experiments (Wilcoxon, sign, Kendall tau-b).
//! - [`session`]: sessions recorded, imported, simulated and read back, surviving faults.
//! - [`study`]: the study protocol (TOML) and the payout ledger.
//! - [`sorting`]: the robot sorting task: trajectories, their table, checks, returns.
//! - [`report`]: text for people: an error and its causes on one line, counted nouns.
//! - [`app`]: application state, actions and key maps (no drawing).
//! - [`ui`]: the views, drawn from state (no science).
//! - [`terminal`]: running a view in the terminal: one event channel, every ending.
//! - [`bundled`]: the sessions and training run built into the binary, unpacked on first use.
//! - [`cluster`]: job scripts for a Slurm cluster, their requests and submission.
//! - [`lsl`]: the Lab Streaming Layer through liblsl, loaded at run time (outlets, inlets).
//! - [`xdf`]: XDF 1.0 files (LabRecorder's format) written and read chunk by chunk.
//! - [`cli`]: the command line (the only place that uses `anyhow`).
pub mod app;
pub mod bundled;
pub mod cli;
pub mod cluster;
pub mod experiments;
pub mod inference;
pub mod lsl;
pub mod mapping;
pub mod online;
pub mod reactions;
pub mod report;
pub mod robotaxi;
pub mod session;
pub mod sorting;
pub mod stats;
pub mod study;
pub mod terminal;
pub mod timeline;
pub mod ui;
pub mod xdf;
