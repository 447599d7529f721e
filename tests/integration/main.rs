//! The integration tests, linked as one binary: each test file linked on its own
//! carried its own copy of candle and the crate (about 270 MB each with debug info),
//! which filled the CI machine's disk.

#![allow(clippy::unwrap_used, reason = "test helpers may unwrap")]

mod support;

mod annotate_view;
mod app_focus;
mod app_shell;
mod app_tmux;
mod bundled_sessions;
mod cli_eval;
mod cli_mapping;
mod cli_output;
mod cli_reactions;
mod cli_robotaxi;
mod cli_sessions;
mod cli_slurm;
mod cli_study;
mod cli_train;
mod evaluate_view;
mod features_fixtures;
mod live_session;
mod live_source;
mod live_view;
mod lsl_loopback;
mod mapping_cohort;
mod mapping_gradients;
mod mapping_reference;
mod mapping_statistics;
mod mapping_training;
mod module_map;
mod observer_information;
mod on_pty;
mod online_learning;
mod openface_double;
mod openface_spawn;
mod openface_variants;
mod practice_view;
mod proxy_view;
mod reaction_wakeup;
mod readme_examples;
mod record_view;
mod recording_variants;
mod reference_recordings;
mod replay_view;
mod robot_cohorts;
mod robotaxi_properties;
mod session_faults;
mod session_import;
mod session_xdf;
mod slurm_cluster;
mod sorting_sessions;
mod sorting_task;
mod streaming_output;
mod study_view;
mod terminal_hangup;
mod train_view;
