//! Application state: what the views show, changed only through [`action::Action`].
//!
//! - [`action`]: the action enum.
//! - [`keymap`]: key tables per view (also the source of help and hints).
//! - [`replay`]: a Robotaxi replay.

pub mod action;
pub mod keymap;
pub mod replay;
