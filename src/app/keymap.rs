//! Keys as data: one table per view maps keys to actions, and the help panel and hint
//! line are built from the same table, so they cannot drift from behaviour.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::action::Action;
use crate::robotaxi::Heading;

/// Keys that do one action, with the words the help shows.
#[derive(Debug, Clone, Copy)]
pub struct Binding {
    pub keys: &'static [KeyCode],
    pub action: Action,
    pub help: &'static str,
    /// Shown in the one-line hint under the view, not only in the help.
    pub hint: bool,
}

const fn bind(keys: &'static [KeyCode], action: Action, help: &'static str, hint: bool) -> Binding {
    Binding { keys, action, help, hint }
}

/// `?` shows every key of the current view.
const HELP: Binding = bind(&[KeyCode::Char('?')], Action::ToggleHelp, "help", true);
/// `q` or Esc closes the help, or else leaves the view.
const QUIT: Binding = bind(&[KeyCode::Char('q'), KeyCode::Esc], Action::Quit, "quit", true);

const NORTH: Binding =
    bind(&[KeyCode::Up, KeyCode::Char('w')], Action::Steer(Heading::North), "north", true);
const EAST: Binding =
    bind(&[KeyCode::Right, KeyCode::Char('d')], Action::Steer(Heading::East), "east", true);
const SOUTH: Binding =
    bind(&[KeyCode::Down, KeyCode::Char('s')], Action::Steer(Heading::South), "south", true);
const WEST: Binding =
    bind(&[KeyCode::Left, KeyCode::Char('a')], Action::Steer(Heading::West), "west", true);
const PAUSE: Binding = bind(&[KeyCode::Char(' ')], Action::TogglePlay, "pause/go on", true);
/// The experimenter's key to stop a study (it asks first).
const ABORT: Binding = bind(&[KeyCode::Char('X')], Action::Abort, "abort the study", true);

const PLAY: Binding = bind(&[KeyCode::Char(' ')], Action::TogglePlay, "play/pause", true);
const FORWARD_KEYS: &[KeyCode] =
    &[KeyCode::Right, KeyCode::Char('>'), KeyCode::Char('.'), KeyCode::Char('l')];
const BACK_KEYS: &[KeyCode] =
    &[KeyCode::Left, KeyCode::Char('<'), KeyCode::Char(','), KeyCode::Char('h')];
const FASTER: Binding = bind(&[KeyCode::Char(']')], Action::Faster, "faster", true);
const SLOWER: Binding = bind(&[KeyCode::Char('[')], Action::Slower, "slower", true);
const FIRST_KEYS: &[KeyCode] = &[KeyCode::Home, KeyCode::Char('g')];
const LAST_KEYS: &[KeyCode] = &[KeyCode::End, KeyCode::Char('G')];

/// The replay view's keys.
pub const REPLAY: &[Binding] = &[
    PLAY,
    bind(FORWARD_KEYS, Action::StepForward, "step", true),
    bind(BACK_KEYS, Action::StepBack, "back", true),
    FASTER,
    SLOWER,
    bind(FIRST_KEYS, Action::First, "first step", false),
    bind(LAST_KEYS, Action::Last, "last step", false),
    HELP,
    QUIT,
];

/// The robot-trajectory playback's keys (steps of half a second).
pub const TRAJECTORY: &[Binding] = &[
    PLAY,
    bind(FORWARD_KEYS, Action::StepForward, "+0.5 s", true),
    bind(BACK_KEYS, Action::StepBack, "-0.5 s", true),
    FASTER,
    SLOWER,
    bind(FIRST_KEYS, Action::First, "start", false),
    bind(LAST_KEYS, Action::Last, "end", false),
    HELP,
    QUIT,
];

/// The keys of a driven (practice) episode.
pub const DRIVE: &[Binding] = &[NORTH, EAST, SOUTH, WEST, PAUSE, HELP, QUIT];

/// The study's text screens (instructions, settlements, summary).
pub const STUDY_TEXT: &[Binding] =
    &[bind(&[KeyCode::Enter], Action::Confirm, "continue", true), ABORT, HELP, QUIT];

/// The end of a study.
pub const STUDY_DONE: &[Binding] =
    &[bind(&[KeyCode::Enter], Action::Confirm, "leave", true), HELP, QUIT];

/// Choosing the vehicle to lease.
pub const STUDY_LEASE: &[Binding] = &[
    bind(&[KeyCode::Up, KeyCode::Char('k')], Action::SelectPrevious, "previous", true),
    bind(&[KeyCode::Down, KeyCode::Char('j')], Action::SelectNext, "next", true),
    bind(&[KeyCode::Enter], Action::Confirm, "lease it", true),
    ABORT,
    HELP,
    QUIT,
];

/// Watching an observed episode.
pub const STUDY_WATCH: &[Binding] = &[PAUSE, ABORT, HELP, QUIT];

/// Driving the practice episode.
pub const STUDY_PRACTICE: &[Binding] = &[NORTH, EAST, SOUTH, WEST, PAUSE, ABORT, HELP, QUIT];

/// Answering "abort the study?".
pub const CONFIRM: &[Binding] = &[
    bind(&[KeyCode::Char('y'), KeyCode::Enter], Action::Confirm, "yes", true),
    bind(&[KeyCode::Char('n'), KeyCode::Esc], Action::Decline, "no", true),
];

/// The keys of a live session (recording).
pub const LIVE: &[Binding] = &[PAUSE, HELP, Binding { help: "stop and save", ..QUIT }];

/// The action a key press asks for in `table`; Ctrl-C always quits.
pub fn action_for(table: &[Binding], key: KeyEvent) -> Option<Action> {
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(Action::Quit);
    }
    table.iter().find(|binding| binding.keys.contains(&key.code)).map(|binding| binding.action)
}

/// How a key is written in hints and help.
pub fn key_label(code: KeyCode) -> String {
    match code {
        KeyCode::Char(' ') => "space".to_owned(),
        KeyCode::Char(c) => c.to_string(),
        KeyCode::Left => "←".to_owned(),
        KeyCode::Right => "→".to_owned(),
        KeyCode::Up => "↑".to_owned(),
        KeyCode::Down => "↓".to_owned(),
        KeyCode::Home => "Home".to_owned(),
        KeyCode::End => "End".to_owned(),
        KeyCode::Esc => "Esc".to_owned(),
        KeyCode::Tab => "Tab".to_owned(),
        KeyCode::Enter => "Enter".to_owned(),
        other => format!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn keys_map_to_their_actions() {
        assert_eq!(action_for(REPLAY, press(KeyCode::Char(' '))), Some(Action::TogglePlay));
        assert_eq!(action_for(REPLAY, press(KeyCode::Char('>'))), Some(Action::StepForward));
        assert_eq!(action_for(REPLAY, press(KeyCode::Left)), Some(Action::StepBack));
        assert_eq!(action_for(REPLAY, press(KeyCode::Esc)), Some(Action::Quit));
        assert_eq!(action_for(REPLAY, press(KeyCode::Char('z'))), None);
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(action_for(REPLAY, ctrl_c), Some(Action::Quit));
    }

    #[test]
    fn no_key_is_bound_twice() {
        let tables = [
            REPLAY,
            DRIVE,
            LIVE,
            STUDY_TEXT,
            STUDY_DONE,
            STUDY_LEASE,
            STUDY_WATCH,
            STUDY_PRACTICE,
            CONFIRM,
        ];
        for table in tables {
            let keys: Vec<KeyCode> = table.iter().flat_map(|b| b.keys.iter().copied()).collect();
            for (i, key) in keys.iter().enumerate() {
                assert!(!keys[i + 1..].contains(key), "{key:?} is bound twice");
            }
        }
    }
}
