//! Application state: what the views show, changed only through [`action::Action`].
//!
//! - [`action`]: the action enum.
//! - [`annotate`]: gestures and sentiments marked on a session's reaction stream.
//! - [`capture`]: the recording half of a live session: reaction source, folder, clock.
//! - [`cursor`]: a position in a recorded stream, moved by the keys of every playback.
//! - [`keymap`]: key tables per view (also the source of help and hints).
//! - [`focus`]: which panel of a view has the focus, and whether it is zoomed.
//! - [`evaluate`]: the Evaluate view: the paper's experiments on a run, part by part.
//! - [`episode`]: the snapshot the Robotaxi views draw.
//! - [`learning`]: a live online-learning session: the belief-driven agent learning from
//!   reactions as they stream in.
//! - [`jobs`]: background jobs (training, evaluation): their plans, messages and work.
//! - [`live`]: the Live view: a learning session started, running, saved.
//! - [`practice`]: the Practice view: a person drives with the arrow keys, recorded.
//! - [`observe`]: a session observed: both playbacks, reactions, mapping and belief.
//! - [`proxy`]: the human proxy test: a masked replay, a ranking of its colours.
//! - [`record`]: the record view: one session shown and recorded on the wall clock.
//! - [`session_slot`]: a session a view records, from its setup to what was saved.
//! - [`recording`]: a session recorded as it is shown, while reactions stream in.
//! - [`replay`]: the Replay view: any recorded session replayed, with its timeline.
//! - [`robotaxi_playback`]: a Robotaxi episode played back (in Observe, Proxy, Replay).
//! - [`shell`]: the application: one state per view, the view on screen, the help.
//! - [`study`]: a participant going through a study.
//! - [`train`]: the Train view: a mapping trained in the background, its curves.
//! - [`trajectory_recording`]: a session recorded showing a robot trajectory.
//! - [`trajectory`]: a robot trajectory played back.
//! - [`trajectory_snapshot`]: the snapshot the robot-trajectory views draw.
//! - [`view`]: what the shell needs of each view ([`view::View`]).
//! - [`view_id`]: which views exist ([`view_id::ViewId`]), their names and panels.
//! - [`work`]: background work as values: effects asked for, messages reported.

pub mod action;
pub mod annotate;
pub mod capture;
pub mod cursor;
pub mod episode;
pub mod evaluate;
pub mod focus;
pub mod jobs;
pub mod keymap;
pub mod learning;
pub mod live;
pub mod observe;
pub mod practice;
pub mod proxy;
pub mod record;
pub mod recording;
pub mod replay;
pub mod robotaxi_playback;
pub mod session_slot;
pub mod shell;
pub mod study;
pub mod train;
pub mod trajectory;
pub mod trajectory_recording;
pub mod trajectory_snapshot;
pub mod view;
pub mod view_id;
pub mod work;
