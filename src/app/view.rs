//! What the shell needs of a view's state: its keys, its update and its effects (which
//! views exist is [`super::view_id`]).

use super::action::Action;
use super::keymap::Binding;
use super::work::Effect;

/// What a view did with an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The view changed (or chose to stay as it is): the action is spent.
    Used,
    /// Not the view's action; the application may handle it.
    Ignored,
}

/// What a view that records a session is doing, for the other views to tell of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Records {
    /// The episode goes on.
    Going,
    /// The episode waits; the reactions are still recorded.
    Paused,
}

/// What the application shell needs of a view's state (drawing is the UI's).
pub trait View {
    /// The view's keys now, those that would do nothing disabled.
    fn keys(&self) -> Vec<Binding>;
    /// Changes the state; the only way it changes.
    fn update(&mut self, action: Action) -> Outcome;
    /// Whether something moves on its own now (the loop then wakes more often).
    fn animating(&self) -> bool;
    /// Whether letters and digits typed are text now (a name being entered), not keys.
    fn accepts_text(&self) -> bool {
        false
    }
    /// The work the last updates asked for, for the runtime to perform.
    fn take_effects(&mut self) -> Vec<Effect> {
        Vec::new()
    }
    /// Whether the view records a session now, and how (it goes on whichever view is on
    /// screen).
    fn records(&self) -> Option<Records> {
        None
    }
    /// Whether the view has nothing more to show (an application locked on it closes).
    fn is_done(&self) -> bool {
        false
    }
}
