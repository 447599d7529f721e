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

/// `?` shows every key of the current view.
const HELP: Binding =
    Binding { keys: &[KeyCode::Char('?')], action: Action::ToggleHelp, help: "help", hint: true };
/// `q` or Esc closes the help, or else leaves the view.
const QUIT: Binding = Binding {
    keys: &[KeyCode::Char('q'), KeyCode::Esc],
    action: Action::Quit,
    help: "quit",
    hint: true,
};

/// Space holds a running episode and lets it go on.
const PAUSE: Binding = Binding {
    keys: &[KeyCode::Char(' ')],
    action: Action::TogglePlay,
    help: "pause/go on",
    hint: true,
};

/// The replay view's keys.
pub const REPLAY: &[Binding] = &[
    Binding {
        keys: &[KeyCode::Char(' ')],
        action: Action::TogglePlay,
        help: "play/pause",
        hint: true,
    },
    Binding {
        keys: &[KeyCode::Right, KeyCode::Char('>'), KeyCode::Char('.'), KeyCode::Char('l')],
        action: Action::StepForward,
        help: "step",
        hint: true,
    },
    Binding {
        keys: &[KeyCode::Left, KeyCode::Char('<'), KeyCode::Char(','), KeyCode::Char('h')],
        action: Action::StepBack,
        help: "back",
        hint: true,
    },
    Binding { keys: &[KeyCode::Char(']')], action: Action::Faster, help: "faster", hint: true },
    Binding { keys: &[KeyCode::Char('[')], action: Action::Slower, help: "slower", hint: true },
    Binding {
        keys: &[KeyCode::Home, KeyCode::Char('g')],
        action: Action::First,
        help: "first step",
        hint: false,
    },
    Binding {
        keys: &[KeyCode::End, KeyCode::Char('G')],
        action: Action::Last,
        help: "last step",
        hint: false,
    },
    HELP,
    QUIT,
];

/// The keys of a driven (practice) episode.
pub const DRIVE: &[Binding] = &[
    Binding {
        keys: &[KeyCode::Up, KeyCode::Char('w')],
        action: Action::Steer(Heading::North),
        help: "north",
        hint: true,
    },
    Binding {
        keys: &[KeyCode::Right, KeyCode::Char('d')],
        action: Action::Steer(Heading::East),
        help: "east",
        hint: true,
    },
    Binding {
        keys: &[KeyCode::Down, KeyCode::Char('s')],
        action: Action::Steer(Heading::South),
        help: "south",
        hint: true,
    },
    Binding {
        keys: &[KeyCode::Left, KeyCode::Char('a')],
        action: Action::Steer(Heading::West),
        help: "west",
        hint: true,
    },
    PAUSE,
    HELP,
    QUIT,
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
        for table in [REPLAY, DRIVE, LIVE] {
            let keys: Vec<KeyCode> = table.iter().flat_map(|b| b.keys.iter().copied()).collect();
            for (i, key) in keys.iter().enumerate() {
                assert!(!keys[i + 1..].contains(key), "{key:?} is bound twice");
            }
        }
    }
}
