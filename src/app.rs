//! Application state: what the views show, changed only through [`action::Action`].
//!
//! - [`action`]: the action enum.
//! - [`keymap`]: key tables per view (also the source of help and hints).
//! - [`controls`]: help and quit, the same in every view.
//! - [`drive`]: a person driving with the arrow keys (practice).
//! - [`episode`]: the snapshot the Robotaxi views draw.
//! - [`live`]: a live session: an episode shown and recorded while reactions stream in.
//! - [`replay`]: a Robotaxi replay.
//! - [`study`]: a participant going through a study.

pub mod action;
pub mod capture;
pub mod controls;
pub mod cursor;
pub mod drive;
pub mod episode;
pub mod keymap;
pub mod live;
pub mod live_trajectory;
pub mod replay;
pub mod study;
pub mod trajectory;
