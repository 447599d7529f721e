//! empathic: learning from implicit human feedback (EMPATHIC, Cui, Zhang et al., CoRL 2020).
//!
//! A person watches an agent; their facial reactions (OpenFace features) are mapped by a
//! small network to the reward of what the agent just did; the agent updates a belief over
//! reward functions and improves its behaviour.
//!
//! Module map (domain code never imports the UI):
//! - [`timeline`]: what an observer sees happen, shared by every task.
//! - [`mapping`]: the candle reaction mapping: network, loss, training protocol, checkpoints.
//! - [`cli`]: the command line (the only place that uses `anyhow`).
pub mod cli;
pub mod mapping;
pub mod timeline;
