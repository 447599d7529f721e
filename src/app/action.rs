//! The one way application state changes.

use std::time::Duration;

use super::view_id::ViewId;
use crate::reactions::annotations::Channel;
use crate::robotaxi::Heading;
use crate::session::format::MaskColour;

/// Everything a view can be asked to do; keys map to these through the key map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Quit,
    ToggleHelp,
    /// Switch the application to a view.
    ShowView(ViewId),
    /// Move the focus to the view's next or previous panel.
    NextPanel,
    PreviousPanel,
    /// Draw the focused panel over the whole view, or put it back.
    ToggleZoom,
    TogglePlay,
    StepForward,
    StepBack,
    Faster,
    Slower,
    First,
    Last,
    /// Seek to the next or the previous event of a timeline.
    NextEvent,
    PreviousEvent,
    /// Drive the bus towards this direction at the next step.
    Steer(Heading),
    /// Go on / accept what is shown (Enter).
    Confirm,
    /// Refuse what is asked (n), or leave a prompt (Esc).
    Decline,
    /// Move a selection up or down a list.
    SelectPrevious,
    SelectNext,
    /// Stop the study (the experimenter's key; asks first).
    Abort,
    /// Start the view's background work (training, an evaluation).
    Start,
    /// Start a random search instead of training the paper's set.
    StartSearch,
    /// Stop the view's background work at its next checkpoint.
    Cancel,
    /// Evaluate the run the Train view produced.
    OpenInEvaluate,
    /// A character typed into a text field (a proxy id), and erasing the last one
    /// (also a ranking's last colour).
    Type(char),
    Erase,
    /// Put this colour next in the proxy test's ranking.
    Rank(MaskColour),
    /// Mark an onset of this channel at the cursor, or its offset when one is open.
    Mark(Channel),
    /// Delete the selected item (an annotation mark).
    Delete,
    /// Move the selected mark's onset, or its offset, to the cursor.
    SetOnset,
    SetOffset,
    /// Time passed (measured by the event loop, so updates stay deterministic).
    Tick(Duration),
}
