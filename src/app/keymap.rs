//! Keys as data: one table per view maps keys to actions, and the help panel and hint
//! line are built from the same table, so they cannot drift from behaviour.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::action::Action;
use super::view_id::ViewId;
use crate::reactions::annotations::Channel;
use crate::robotaxi::Heading;
use crate::session::format::MaskColour;

/// Keys that do one action, with the words the help shows.
#[derive(Debug, Clone, Copy)]
pub struct Binding {
    pub keys: &'static [KeyCode],
    pub action: Action,
    pub help: &'static str,
    /// Shown in the one-line hint under the view, not only in the help.
    pub hint: bool,
    /// Whether the key does something now; disabled keys are shown dimmed and ignored.
    pub enabled: bool,
}

impl Binding {
    /// This binding, enabled only when `enabled` holds.
    pub const fn when(self, enabled: bool) -> Self {
        Self { enabled, ..self }
    }
}

const fn bind(keys: &'static [KeyCode], action: Action, help: &'static str, hint: bool) -> Binding {
    Binding { keys, action, help, hint, enabled: true }
}

/// `?` shows every key of the current view.
const HELP: Binding = bind(&[KeyCode::Char('?')], Action::ToggleHelp, "help", true);
/// `q` or Esc closes the help, or puts a zoomed panel back, or else leaves.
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

/// A playback's keys, the step and seek keys named in its own units.
const fn playback(
    forward: &'static str,
    back: &'static str,
    first: &'static str,
    last: &'static str,
) -> [Binding; 7] {
    [
        PLAY,
        bind(FORWARD_KEYS, Action::StepForward, forward, true),
        bind(BACK_KEYS, Action::StepBack, back, true),
        FASTER,
        SLOWER,
        bind(FIRST_KEYS, Action::First, first, false),
        bind(LAST_KEYS, Action::Last, last, false),
    ]
}

/// The replay view's keys (help, quit and the view keys are the application's).
pub const REPLAY: &[Binding] = &playback("step", "back", "first step", "last step");

/// Seeking a replay's timeline from event to event.
pub const REPLAY_EVENTS: &[Binding] = &[
    bind(&[KeyCode::Char('n')], Action::NextEvent, "next event", true),
    bind(&[KeyCode::Char('N')], Action::PreviousEvent, "previous event", false),
];

/// Typing a proxy id (letters and digits are typed, not looked up, so `q` and the view
/// keys do not work until Esc leaves the prompt; it opens on Enter only).
pub const PROXY_NAME: &[Binding] = &[
    bind(&[KeyCode::Enter], Action::Confirm, "start the test", true),
    bind(&[KeyCode::Backspace], Action::Erase, "erase", true),
    bind(&[KeyCode::Esc], Action::Decline, "leave the prompt", true),
];

/// No proxy id yet and its prompt closed: the keys are keys until Enter opens it.
pub const PROXY_UNNAMED: &[Binding] =
    &[bind(&[KeyCode::Enter], Action::Confirm, "type the proxy id", true)];

/// Ranking the proxy test's colours, most rewarding first.
pub const PROXY_RANK: &[Binding] = &[
    bind(&[KeyCode::Char('b')], Action::Rank(MaskColour::Blue), "rank blue next", true),
    bind(&[KeyCode::Char('o')], Action::Rank(MaskColour::Orange), "rank orange next", true),
    bind(&[KeyCode::Char('v')], Action::Rank(MaskColour::Violet), "rank violet next", true),
    bind(&[KeyCode::Backspace], Action::Erase, "take back the last", true),
    bind(&[KeyCode::Enter], Action::Confirm, "submit the ranking", true),
];

/// The robot-trajectory playback's keys (steps of half a second).
pub const TRAJECTORY: &[Binding] = &playback("+0.5 s", "-0.5 s", "start", "end");

/// The Observe view's keys: a session on its own clock, stepped by seconds.
pub const OBSERVE: &[Binding] = &playback("+1 s", "-1 s", "start", "end");

/// The Annotate view's playback: a tenth of a second a step, to place marks finely.
pub const ANNOTATE_PLAYBACK: &[Binding] = &playback("+0.1 s", "-0.1 s", "start", "end");

/// Marking the 7 gestures and the 3 sentiments (a key marks the onset at the cursor,
/// again the offset), and the list of marks.
pub const ANNOTATE: &[Binding] = &[
    bind(&[KeyCode::Char('s')], Action::Mark(Channel::Smile), "smile on/off", false),
    bind(&[KeyCode::Char('p')], Action::Mark(Channel::Pout), "pout on/off", false),
    bind(&[KeyCode::Char('r')], Action::Mark(Channel::EyebrowRaise), "eyebrow raise on/off", false),
    bind(&[KeyCode::Char('f')], Action::Mark(Channel::EyebrowFrown), "eyebrow frown on/off", false),
    bind(&[KeyCode::Char('y')], Action::Mark(Channel::HeadNod), "head nod on/off", false),
    bind(&[KeyCode::Char('n')], Action::Mark(Channel::HeadShake), "head shake on/off", false),
    bind(&[KeyCode::Char('e')], Action::Mark(Channel::EyeRoll), "eye roll on/off", false),
    bind(&[KeyCode::Char('+')], Action::Mark(Channel::Positive), "positive on/off", false),
    bind(&[KeyCode::Char('-')], Action::Mark(Channel::Negative), "negative on/off", false),
    bind(&[KeyCode::Char('=')], Action::Mark(Channel::Neutral), "neutral on/off", false),
    bind(&[KeyCode::Down, KeyCode::Char('j')], Action::SelectNext, "next mark", false),
    bind(&[KeyCode::Up, KeyCode::Char('k')], Action::SelectPrevious, "previous mark", false),
    bind(&[KeyCode::Enter], Action::Confirm, "go to the mark", false),
    bind(&[KeyCode::Char('{')], Action::SetOnset, "mark's onset here", true),
    bind(&[KeyCode::Char('}')], Action::SetOffset, "mark's offset here", true),
    bind(&[KeyCode::Char('x'), KeyCode::Delete], Action::Delete, "delete the mark", true),
];

/// The Train view's keys.
pub const TRAIN: &[Binding] = &[
    bind(&[KeyCode::Enter], Action::Start, "train", true),
    bind(&[KeyCode::Char('r')], Action::StartSearch, "random search", true),
    bind(&[KeyCode::Char('c')], Action::Cancel, "cancel", true),
    bind(&[KeyCode::Char('e')], Action::OpenInEvaluate, "evaluate the run", true),
    bind(&[KeyCode::Down, KeyCode::Char('j')], Action::SelectNext, "next model", false),
    bind(&[KeyCode::Up, KeyCode::Char('k')], Action::SelectPrevious, "previous model", false),
];

/// The Evaluate view's keys.
pub const EVALUATE: &[Binding] = &[
    bind(&[KeyCode::Enter], Action::Start, "evaluate", true),
    bind(&[KeyCode::Char('c')], Action::Cancel, "cancel", true),
];

/// The keys of the Practice view: drive, pause, stop and save.
pub const DRIVE: &[Binding] = &[
    NORTH,
    EAST,
    SOUTH,
    WEST,
    PAUSE,
    bind(&[KeyCode::Char('c')], Action::Cancel, "stop and save", true),
    bind(&[KeyCode::Enter], Action::Confirm, "drive again", false),
];

/// The application's keys in every view, after the view's own; the view digits are
/// added from [`ViewId::ALL`] by [`global`].
const GLOBAL: &[Binding] = &[
    HELP,
    QUIT,
    bind(&[KeyCode::Tab], Action::NextPanel, "next panel", true),
    bind(&[KeyCode::BackTab], Action::PreviousPanel, "previous panel", true),
    ZOOM,
];

/// `z` draws the focused panel over the whole view, and puts it back.
const ZOOM: Binding = bind(&[KeyCode::Char('z')], Action::ToggleZoom, "zoom", true);

/// What `q` and Esc say while a panel is zoomed: they put it back before they quit.
pub const LEAVE_ZOOM: &str = "leave the zoom";

/// The keys that choose each view of [`ViewId::ALL`]: its digit (`1` for the first) and
/// its letter.
static VIEW_KEYS: [[KeyCode; 2]; ViewId::ALL.len()] = {
    let mut keys = [[KeyCode::Null; 2]; ViewId::ALL.len()];
    let mut index = 0;
    while index < keys.len() {
        let digit = (b'1' + index as u8) as char;
        keys[index] = [KeyCode::Char(digit), KeyCode::Char(ViewId::ALL[index].letter())];
        index += 1;
    }
    keys
};

/// The application's keys: a digit and a letter per view, the panel focus and zoom, help
/// and quit.
pub fn global() -> Vec<Binding> {
    let views = ViewId::ALL
        .iter()
        .zip(&VIEW_KEYS)
        .map(|(&view, keys)| bind(keys, Action::ShowView(view), view.title(), false));
    views.chain(GLOBAL.iter().copied()).collect()
}

/// What closes the help overlay (every other key is ignored while it is shown).
pub const HELP_SHOWN: &[Binding] = &[bind(
    &[KeyCode::Char('?'), KeyCode::Char('q'), KeyCode::Esc],
    Action::ToggleHelp,
    "close",
    true,
)];

/// The study's text screens (instructions, settlements, summary); help and quit are
/// the application's (the study asks before a quit stops an episode).
pub const STUDY_TEXT: &[Binding] =
    &[bind(&[KeyCode::Enter], Action::Confirm, "continue", true), ABORT];

/// The end of a study.
pub const STUDY_DONE: &[Binding] = &[bind(&[KeyCode::Enter], Action::Confirm, "leave", true)];

/// Choosing the vehicle to lease.
pub const STUDY_LEASE: &[Binding] = &[
    bind(&[KeyCode::Up, KeyCode::Char('k')], Action::SelectPrevious, "previous", true),
    bind(&[KeyCode::Down, KeyCode::Char('j')], Action::SelectNext, "next", true),
    bind(&[KeyCode::Enter], Action::Confirm, "lease it", true),
    ABORT,
];

/// Watching an observed episode.
pub const STUDY_WATCH: &[Binding] = &[PAUSE, ABORT];

/// Driving the practice episode.
pub const STUDY_PRACTICE: &[Binding] = &[NORTH, EAST, SOUTH, WEST, PAUSE, ABORT];

/// Answering "abort the study?" (`q` and Esc answer no rather than quit).
pub const CONFIRM: &[Binding] = &[
    bind(&[KeyCode::Char('y'), KeyCode::Enter], Action::Confirm, "yes", true),
    bind(&[KeyCode::Char('n'), KeyCode::Esc, KeyCode::Char('q')], Action::Decline, "no", true),
];

/// The record view's keys: `q` (or Esc) leaves the application, and with it stops and
/// saves the recording.
pub const RECORD: &[Binding] = &[PAUSE, Binding { help: "stop and save", ..QUIT }];

/// The Live view's keys: start the session, pause it, stop and save it.
pub const LIVE_VIEW: &[Binding] = &[
    bind(&[KeyCode::Enter], Action::Start, "start the live session", true),
    PAUSE,
    bind(&[KeyCode::Char('c')], Action::Cancel, "stop and save", true),
];

/// `table` with each binding enabled when `can` allows its action.
pub fn enabled_by(table: &[Binding], can: impl Fn(Action) -> bool) -> Vec<Binding> {
    table.iter().map(|&binding| binding.when(can(binding.action))).collect()
}

/// The action a key press asks for in `table`; Ctrl-C always quits.
pub fn action_for(table: &[Binding], key: KeyEvent) -> Option<Action> {
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(Action::Quit);
    }
    table
        .iter()
        .find(|binding| binding.enabled && binding.keys.contains(&key.code))
        .map(|binding| binding.action)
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
        KeyCode::BackTab => "S-Tab".to_owned(),
        KeyCode::Enter => "Enter".to_owned(),
        KeyCode::Backspace => "Backspace".to_owned(),
        KeyCode::Delete => "Del".to_owned(),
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
        assert_eq!(action_for(&global(), press(KeyCode::Esc)), Some(Action::Quit));
        assert_eq!(
            action_for(&global(), press(KeyCode::Char('1'))),
            Some(Action::ShowView(ViewId::ALL[0]))
        );
        assert_eq!(
            action_for(&global(), press(KeyCode::Char('A'))),
            Some(Action::ShowView(ViewId::Annotate))
        );
        assert_eq!(action_for(REPLAY, press(KeyCode::Char('z'))), None);
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(action_for(REPLAY, ctrl_c), Some(Action::Quit));
    }

    #[test]
    fn disabled_keys_do_nothing() {
        let table = [PLAY.when(false)];
        assert_eq!(action_for(&table, press(KeyCode::Char(' '))), None);
    }

    #[test]
    fn view_keys_leave_the_application_keys_alone() {
        let global = global();
        let prompt_keys = PROXY_NAME.iter().filter(|b| b.action != Action::Decline);
        let prompt: Vec<Binding> = prompt_keys.copied().collect();
        for table in [
            OBSERVE,
            REPLAY,
            REPLAY_EVENTS,
            TRAJECTORY,
            DRIVE,
            PROXY_RANK,
            // Esc leaves a prompt rather than the application (the prompt types `q`).
            &prompt,
            PROXY_UNNAMED,
            ANNOTATE_PLAYBACK,
            ANNOTATE,
            TRAIN,
            EVALUATE,
        ] {
            for key in table.iter().flat_map(|b| b.keys) {
                assert!(!global.iter().any(|g| g.keys.contains(key)), "{key:?} is global");
            }
        }
    }

    #[test]
    fn no_key_is_bound_twice() {
        let global = global();
        let tables = [
            &global[..],
            HELP_SHOWN,
            OBSERVE,
            REPLAY,
            REPLAY_EVENTS,
            PROXY_NAME,
            PROXY_UNNAMED,
            PROXY_RANK,
            TRAJECTORY,
            DRIVE,
            RECORD,
            &[ANNOTATE_PLAYBACK, ANNOTATE].concat(),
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
