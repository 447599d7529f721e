//! The application: one state per view and its panel focus, the view on screen, and
//! the help modal.
//!
//! Keys go to the modal first (the help, while shown), then to the view on screen,
//! then to the application's own table (views, the panel focus and zoom, help, quit);
//! time passes only for the view on screen, except for the views that record (Live and
//! Practice), whose sessions record on whatever is shown (a practice drive pauses while
//! the person looks elsewhere).
//!
//! An application locked on one view (a study, a recording) shows only that view, with
//! the keys that switch views or move the panel focus off, and closes when the view is
//! done.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::action::Action;
use super::annotate::AnnotateState;
use super::evaluate::EvaluateState;
use super::focus::Focus;
use super::keymap::{self, Binding, HELP_SHOWN, LEAVE_ZOOM};
use super::live::LiveState;
use super::observe::ObserveState;
use super::practice::PracticeState;
use super::proxy::ProxyTest;
use super::record::RecordRun;
use super::replay::ReplayState;
use super::study::StudyState;
use super::train::TrainState;
use super::trajectory::TrajectoryPlayback;
use super::view::{Outcome, Records, View};
use super::view_id::ViewId;
use super::work::{Effect, Message};

/// The views whose sessions record whichever view is on screen.
const RECORDING: [ViewId; 2] = [ViewId::Live, ViewId::Practice];

/// The state of every view.
#[derive(Debug)]
pub struct Views {
    pub observe: ObserveState,
    pub replay: ReplayState,
    pub sorting: TrajectoryPlayback,
    pub practice: PracticeState,
    pub train: TrainState,
    pub evaluate: EvaluateState,
    pub proxy: ProxyTest,
    pub annotate: AnnotateState,
    pub live: LiveState,
}

impl Views {
    /// The state of a view.
    pub fn view(&self, id: ViewId) -> &dyn View {
        match id {
            ViewId::Observe => &self.observe,
            ViewId::Replay => &self.replay,
            ViewId::Sorting => &self.sorting,
            ViewId::Practice => &self.practice,
            ViewId::Train => &self.train,
            ViewId::Evaluate => &self.evaluate,
            ViewId::Proxy => &self.proxy,
            ViewId::Annotate => &self.annotate,
            ViewId::Live => &self.live,
        }
    }

    fn view_mut(&mut self, id: ViewId) -> &mut dyn View {
        match id {
            ViewId::Observe => &mut self.observe,
            ViewId::Replay => &mut self.replay,
            ViewId::Sorting => &mut self.sorting,
            ViewId::Practice => &mut self.practice,
            ViewId::Train => &mut self.train,
            ViewId::Evaluate => &mut self.evaluate,
            ViewId::Proxy => &mut self.proxy,
            ViewId::Annotate => &mut self.annotate,
            ViewId::Live => &mut self.live,
        }
    }
}

/// What an application shows: its nine views ([`Views`]), or the one view it is locked
/// on ([`LockedView`]), which needs none of the others.
pub trait Shown {
    /// Whether the application is locked on one view (no view or panel keys).
    const LOCKED: bool;
    /// The view on screen, `active` being the one chosen.
    fn on_screen(&self, active: ViewId) -> &dyn View;
    fn on_screen_mut(&mut self, active: ViewId) -> &mut dyn View;
    /// The name of the view on screen.
    fn title(&self, active: ViewId) -> &'static str;
    /// Time passed for the views that go on while another is on screen.
    fn tick_elsewhere(&mut self, active: ViewId, action: Action);
    /// Whether a view not on screen moves on its own.
    fn animating_elsewhere(&self) -> bool;
    /// The views not on screen that record a session now, and how.
    fn recording_elsewhere(&self, active: ViewId) -> Vec<(ViewId, Records)>;
    /// The view to show after `action` (a view key, or Train's run opened in Evaluate).
    fn switch(&mut self, active: ViewId, action: Action) -> Option<ViewId>;
    /// The work the views asked for since the last call.
    fn take_effects(&mut self) -> Vec<Effect>;
    /// Takes in what background work reported.
    fn receive(&mut self, message: Message);
    /// Whether the application closes on its own (its locked view is done).
    fn done(&self) -> bool;
}

impl Shown for Views {
    const LOCKED: bool = false;

    fn on_screen(&self, active: ViewId) -> &dyn View {
        self.view(active)
    }

    fn on_screen_mut(&mut self, active: ViewId) -> &mut dyn View {
        self.view_mut(active)
    }

    fn title(&self, active: ViewId) -> &'static str {
        active.title()
    }

    fn tick_elsewhere(&mut self, active: ViewId, action: Action) {
        for view in RECORDING {
            if view != active {
                self.view_mut(view).update(action);
            }
        }
    }

    fn animating_elsewhere(&self) -> bool {
        RECORDING.iter().any(|&view| self.view(view).animating())
    }

    fn recording_elsewhere(&self, active: ViewId) -> Vec<(ViewId, Records)> {
        RECORDING
            .into_iter()
            .filter(|&view| view != active)
            .filter_map(|view| Some((view, self.view(view).records()?)))
            .collect()
    }

    fn switch(&mut self, active: ViewId, action: Action) -> Option<ViewId> {
        match action {
            Action::ShowView(view) => {
                // A practice drive left pauses.
                if active == ViewId::Practice && view != ViewId::Practice {
                    self.practice.pause();
                }
                Some(view)
            }
            Action::OpenInEvaluate => self.evaluate_training(),
            _ => None,
        }
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        ViewId::ALL.into_iter().flat_map(|id| self.view_mut(id).take_effects()).collect()
    }

    fn receive(&mut self, message: Message) {
        match message {
            Message::Train(message) => self.train.receive(message),
            Message::Evaluate(message) => self.evaluate.receive(message),
            Message::ProxySaved(outcome) => self.proxy.saved(outcome),
            Message::AnnotationsSaved(outcome) => self.annotate.saved(outcome),
            Message::Live(message) => self.live.receive(message),
            Message::Practice(message) => self.practice.receive(message),
            Message::Study(_) => {}
        }
    }

    fn done(&self) -> bool {
        false
    }
}

impl Views {
    /// Evaluates the run the Train view finished, on the sessions it trained on (unless
    /// an evaluation is still going: its messages would mix with the new one's), and
    /// shows it.
    fn evaluate_training(&mut self) -> Option<ViewId> {
        let run = self.train.finished_run()?;
        if !self.evaluate.is_running() {
            let plan = self.evaluate.plan().of_run(run, &self.train.plan().sessions);
            self.evaluate.begin(plan);
        }
        Some(ViewId::Evaluate)
    }
}

/// The one view an application is locked on, for a command that must not let the
/// person wander: a participant in a study, a recording.
#[expect(clippy::large_enum_variant, reason = "one per application, moved in and out once")]
pub enum LockedView {
    Study(StudyState),
    Record(RecordRun),
}

impl LockedView {
    /// The name in the tab bar and the help.
    pub fn title(&self) -> &'static str {
        match self {
            Self::Study(_) => "Study",
            Self::Record(_) => "Record",
        }
    }

    fn view(&self) -> &dyn View {
        match self {
            Self::Study(study) => study,
            Self::Record(record) => record,
        }
    }

    fn view_mut(&mut self) -> &mut dyn View {
        match self {
            Self::Study(study) => study,
            Self::Record(record) => record,
        }
    }
}

impl Shown for LockedView {
    const LOCKED: bool = true;

    fn on_screen(&self, _: ViewId) -> &dyn View {
        self.view()
    }

    fn on_screen_mut(&mut self, _: ViewId) -> &mut dyn View {
        self.view_mut()
    }

    fn title(&self, _: ViewId) -> &'static str {
        LockedView::title(self)
    }

    fn tick_elsewhere(&mut self, _: ViewId, _: Action) {}

    fn animating_elsewhere(&self) -> bool {
        false
    }

    fn recording_elsewhere(&self, _: ViewId) -> Vec<(ViewId, Records)> {
        Vec::new()
    }

    fn switch(&mut self, _: ViewId, _: Action) -> Option<ViewId> {
        None
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        self.view_mut().take_effects()
    }

    /// Only a study asks for work of its own (its episodes, its progress).
    fn receive(&mut self, message: Message) {
        if let (Self::Study(study), Message::Study(message)) = (self, message) {
            study.receive(message);
        }
    }

    fn done(&self) -> bool {
        self.view().is_done()
    }
}

impl std::fmt::Debug for LockedView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple(self.title()).finish_non_exhaustive()
    }
}

/// Whether an action switches views or moves the panel focus: off in a locked
/// application, whose one view has no panels of its own to focus.
fn off_when_locked(action: Action) -> bool {
    matches!(
        action,
        Action::ShowView(_)
            | Action::OpenInEvaluate
            | Action::NextPanel
            | Action::PreviousPanel
            | Action::ToggleZoom
    )
}

/// The character a key types into a text field, if it types one.
fn typed(code: KeyCode) -> Option<char> {
    match code {
        KeyCode::Char(c) if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') => Some(c),
        _ => None,
    }
}

/// The whole application's state: the nine views, or (`App<LockedView>`) the one view it
/// is locked on.
#[derive(Debug)]
pub struct App<S = Views> {
    active: ViewId,
    /// Each view's focus, by its place in [`ViewId::ALL`]; a view keeps its own.
    focus: [Focus; ViewId::ALL.len()],
    help: bool,
    quit: bool,
    pub views: S,
}

impl App<LockedView> {
    /// An application locked on `view`: the only view it shows, until it is done.
    pub fn locked_on(view: LockedView) -> Self {
        Self::new(view)
    }
}

impl App {
    /// The state of a view.
    pub fn view(&self, id: ViewId) -> &dyn View {
        self.views.view(id)
    }
}

impl<S: Shown> App<S> {
    /// The application on its first view.
    pub fn new(views: S) -> Self {
        let focus = [Focus::default(); ViewId::ALL.len()];
        Self { active: ViewId::ALL[0], focus, help: false, quit: false, views }
    }

    /// The name of the view on screen.
    pub fn title(&self) -> &'static str {
        self.views.title(self.active)
    }

    /// The view on screen.
    pub fn active(&self) -> ViewId {
        self.active
    }

    /// Which panel of a view has the focus, and whether it is zoomed.
    pub fn focus(&self, view: ViewId) -> Focus {
        self.focus[view.index()]
    }

    /// The name of the focused panel of the view on screen (none in a locked application).
    pub fn focused_panel(&self) -> Option<&'static str> {
        let panels = self.active.panels();
        (!S::LOCKED).then(|| panels.get(self.focus(self.active).panel).copied()).flatten()
    }

    /// Changes the focus of the view on screen.
    fn refocus(&mut self, change: impl FnOnce(Focus, usize) -> Focus) {
        let focus = &mut self.focus[self.active.index()];
        *focus = change(*focus, self.active.panels().len());
    }

    /// The state of the view on screen.
    fn on_screen(&self) -> &dyn View {
        self.views.on_screen(self.active)
    }

    fn on_screen_mut(&mut self) -> &mut dyn View {
        self.views.on_screen_mut(self.active)
    }

    /// The keys that work now, in the order they are looked up.
    pub fn keys(&self) -> Vec<Binding> {
        if self.help { HELP_SHOWN.to_vec() } else { self.view_keys() }
    }

    /// The keys of the view on screen, then the application's that reach past it: one
    /// whose every key the view takes, or types as text, is left out, and so are those
    /// that switch views or move the panel focus in a locked application; while a panel
    /// is zoomed, quitting puts it back first.
    pub fn view_keys(&self) -> Vec<Binding> {
        let view = self.on_screen();
        let mut keys = view.keys();
        let taken = |code: &KeyCode| {
            (view.accepts_text() && typed(*code).is_some())
                || keys.iter().any(|binding| binding.keys.contains(code))
        };
        let locked = S::LOCKED;
        let zoomed = self.focus(self.active).zoomed;
        let global: Vec<Binding> = keymap::global()
            .into_iter()
            .filter(|binding| !binding.keys.iter().all(taken))
            .filter(|binding| !(locked && off_when_locked(binding.action)))
            .map(|binding| match binding.action {
                Action::Quit if zoomed => Binding { help: LEAVE_ZOOM, ..binding },
                _ => binding,
            })
            .collect();
        keys.extend(global);
        keys
    }

    /// The action a key asks for now, if any; a view taking text gets letters and
    /// digits as typed characters.
    pub fn action_for(&self, key: KeyEvent) -> Option<Action> {
        let plain = !key.modifiers.intersects(KeyModifiers::CONTROL | KeyModifiers::ALT);
        if let Some(c) =
            typed(key.code).filter(|_| plain && !self.help && self.on_screen().accepts_text())
        {
            return Some(Action::Type(c));
        }
        keymap::action_for(&self.keys(), key)
    }

    /// Handles a key press.
    pub fn press(&mut self, key: KeyEvent) {
        if let Some(action) = self.action_for(key) {
            self.update(action);
        }
    }

    /// Changes the state: the view on screen first, then the application.
    pub fn update(&mut self, action: Action) {
        if matches!(action, Action::Tick(_)) {
            self.views.tick_elsewhere(self.active, action);
        }
        if self.help && action != Action::ToggleHelp && !matches!(action, Action::Tick(_)) {
            return;
        }
        if S::LOCKED && off_when_locked(action) {
            return;
        }
        if self.on_screen_mut().update(action) == Outcome::Used {
            return;
        }
        match action {
            Action::ToggleHelp => self.help = !self.help,
            Action::Quit if self.focus(self.active).zoomed => self.refocus(|f, _| f.zoom_toggled()),
            Action::Quit => self.quit = true,
            Action::ShowView(_) | Action::OpenInEvaluate => {
                if let Some(view) = self.views.switch(self.active, action) {
                    self.active = view;
                }
            }
            Action::NextPanel => self.refocus(Focus::next),
            Action::PreviousPanel => self.refocus(Focus::previous),
            Action::ToggleZoom => self.refocus(|f, _| f.zoom_toggled()),
            _ => {}
        }
    }

    /// The views not on screen that record a session now, and how (the tab bar says so).
    pub fn recording_elsewhere(&self) -> Vec<(ViewId, Records)> {
        self.views.recording_elsewhere(self.active)
    }

    /// Takes in what background work reported (whichever view is on screen).
    pub fn receive(&mut self, message: Message) {
        self.views.receive(message);
    }

    /// The work the views asked for since the last call, for the runtime to perform.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        self.views.take_effects()
    }

    pub fn help_shown(&self) -> bool {
        self.help
    }

    /// Whether the person left, or the view a locked application shows is done.
    pub fn should_quit(&self) -> bool {
        self.quit || self.views.done()
    }

    /// Whether the view on screen moves on its own.
    pub fn animating(&self) -> bool {
        self.on_screen().animating() || self.views.animating_elsewhere()
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use crossterm::event::{KeyCode, KeyModifiers};

    use super::*;
    use crate::app::learning::{LearningSession, LearningSetup};
    use crate::app::recording::{RecordingRun as _, RecordingSession, RecordingSetup};
    use crate::app::session_slot::SessionMessage;
    use crate::session::Session;

    fn app() -> App {
        crate::cli::app::start().unwrap()
    }

    fn press<S: Shown>(app: &mut App<S>, code: KeyCode) {
        app.press(KeyEvent::new(code, KeyModifiers::NONE));
    }

    fn digit(view: ViewId) -> KeyCode {
        let position = ViewId::ALL.iter().position(|&v| v == view).unwrap();
        KeyCode::Char(char::from(b'1' + position as u8))
    }

    #[test]
    fn digits_and_capitals_switch_views() {
        let mut app = app();
        let last = ViewId::ALL[ViewId::ALL.len() - 1];
        press(&mut app, digit(last));
        assert_eq!(app.active(), last);
        press(&mut app, KeyCode::Char(ViewId::Train.letter()));
        assert_eq!(app.active(), ViewId::Train);
    }

    #[test]
    fn tab_moves_the_focus_of_the_view_on_screen_only() {
        let mut app = app();
        let panels = ViewId::Observe.panels().len();
        press(&mut app, KeyCode::Tab);
        press(&mut app, KeyCode::Tab);
        assert_eq!(app.active(), ViewId::Observe, "Tab no longer switches views");
        assert_eq!(app.focus(ViewId::Observe), Focus { panel: 2, zoomed: false });
        press(&mut app, KeyCode::BackTab);
        press(&mut app, KeyCode::BackTab);
        press(&mut app, KeyCode::BackTab);
        assert_eq!(app.focus(ViewId::Observe).panel, panels - 1, "the first wraps to the last");
        press(&mut app, digit(ViewId::Train));
        assert_eq!(app.focus(ViewId::Train), Focus::default(), "each view has its own");
        press(&mut app, KeyCode::Tab);
        press(&mut app, digit(ViewId::Observe));
        assert_eq!(app.focus(ViewId::Observe).panel, panels - 1, "and keeps it");
        assert_eq!(app.focus(ViewId::Train).panel, 1);
    }

    #[test]
    fn z_zooms_the_focused_panel_and_q_puts_it_back_before_quitting() {
        let mut app = app();
        press(&mut app, KeyCode::Char('z'));
        assert!(app.focus(ViewId::Observe).zoomed);
        press(&mut app, KeyCode::Tab);
        assert_eq!(
            app.focus(ViewId::Observe),
            Focus { panel: 1, zoomed: true },
            "Tab stays zoomed"
        );
        let quit = |app: &App| {
            let keys = app.keys();
            keys.iter().find(|b| b.action == Action::Quit).map(|b| b.help)
        };
        assert_eq!(quit(&app), Some(LEAVE_ZOOM), "the help says what q does now");
        press(&mut app, KeyCode::Char('q'));
        assert!(!app.focus(ViewId::Observe).zoomed && !app.should_quit());
        assert_eq!(quit(&app), Some("quit"));
        press(&mut app, KeyCode::Char('z'));
        press(&mut app, KeyCode::Esc);
        assert!(!app.focus(ViewId::Observe).zoomed && !app.should_quit());
        press(&mut app, KeyCode::Esc);
        assert!(app.should_quit());
    }

    #[test]
    fn the_proxy_prompt_types_z_and_tab_still_moves_the_focus() {
        let mut app = app();
        press(&mut app, digit(ViewId::Proxy));
        press(&mut app, KeyCode::Enter);
        press(&mut app, KeyCode::Char('z'));
        assert_eq!(app.views.proxy.proxy(), "z");
        assert!(!app.focus(ViewId::Proxy).zoomed);
        press(&mut app, KeyCode::Tab);
        assert_eq!(app.focus(ViewId::Proxy).panel, 1);
    }

    #[test]
    fn the_help_takes_keys_first_and_quit_closes_it() {
        let mut app = app();
        press(&mut app, digit(ViewId::Replay));
        press(&mut app, KeyCode::Char('?'));
        assert!(app.help_shown());
        press(&mut app, digit(ViewId::Practice));
        press(&mut app, KeyCode::Char(' '));
        assert_eq!(app.active(), ViewId::Replay, "keys under the help do nothing");
        assert!(!app.views.replay.is_playing());
        press(&mut app, KeyCode::Char('q'));
        assert!(!app.help_shown() && !app.should_quit());
        press(&mut app, KeyCode::Char('q'));
        assert!(app.should_quit());
    }

    #[test]
    fn time_passes_only_in_the_view_on_screen() {
        let mut app = app();
        press(&mut app, digit(ViewId::Replay));
        press(&mut app, KeyCode::Char(' '));
        app.update(Action::Tick(Duration::from_secs(5)));
        assert_eq!(app.views.replay.position().0, 6, "1.2 steps a second");
        app.update(Action::ShowView(ViewId::Observe));
        app.update(Action::Tick(Duration::from_secs(5)));
        assert_eq!(app.views.replay.position().0, 6);
        assert!(app.views.observe.time_s().abs() < 1e-12);
    }

    /// Starts the session a view asked for, as the runtime does, in `dir`.
    fn start_in(app: &mut App, dir: &std::path::Path) {
        let mut effects = app.take_effects();
        assert_eq!(effects.len(), 1, "{effects:?}");
        let started = std::time::Instant::now();
        match effects.remove(0) {
            Effect::StartPractice(setup) => {
                let setup = RecordingSetup { sessions_dir: dir.to_owned(), ..*setup };
                let session = RecordingSession::start(setup, started)
                    .map(Box::new)
                    .map_err(|e| e.to_string());
                app.receive(Message::Practice(SessionMessage::Started(session)));
            }
            Effect::StartLive(setup) => {
                let setup = LearningSetup { sessions_dir: dir.to_owned(), ..*setup };
                let session =
                    LearningSession::start(setup, started).map(Box::new).map_err(|e| e.to_string());
                app.receive(Message::Live(SessionMessage::Started(session)));
            }
            other => panic!("no session asked for: {other:?}"),
        }
    }

    #[test]
    fn a_practice_drive_starts_with_its_first_key_and_pauses_on_another_view() {
        let mut app = app();
        press(&mut app, digit(ViewId::Practice));
        app.update(Action::Tick(Duration::from_secs(5)));
        assert!(app.take_effects().is_empty(), "nothing is recorded before a key");
        press(&mut app, KeyCode::Up);
        let dir = tempfile::tempdir().unwrap();
        start_in(&mut app, dir.path());
        app.update(Action::Tick(Duration::from_secs(5)));
        let position = |app: &App| app.views.practice.session().unwrap().position().0;
        assert_eq!(position(&app), 6, "the first key drives, at 1.2 steps a second");
        app.update(Action::ShowView(ViewId::Replay));
        app.update(Action::Tick(Duration::from_secs(5)));
        assert_eq!(position(&app), 6, "the drive waits while the person looks elsewhere");
        let session = app.views.practice.session().unwrap();
        assert!((session.elapsed().as_secs_f64() - 10.0).abs() < 1e-9, "it records meanwhile");
        assert!(app.animating());
    }

    #[test]
    fn a_live_session_asked_for_is_an_effect_and_keeps_time_on_any_view() {
        let mut app = app();
        press(&mut app, digit(ViewId::Live));
        press(&mut app, KeyCode::Enter);
        let dir = tempfile::tempdir().unwrap();
        start_in(&mut app, dir.path());
        press(&mut app, KeyCode::Enter);
        assert!(app.take_effects().is_empty(), "asked once");
        app.update(Action::ShowView(ViewId::Replay));
        app.update(Action::Tick(Duration::from_secs(2)));
        assert!(app.animating(), "a live session keeps the loop awake");
        let session = app.views.live.session().unwrap();
        assert!((session.elapsed().as_secs_f64() - 2.0).abs() < 1e-9);
        assert_eq!(session.position().0, 2, "1.2 steps a second");
        press(&mut app, digit(ViewId::Live));
        press(&mut app, KeyCode::Char('c'));
        let mut effects = app.take_effects();
        let Some(Effect::FinishLive { session, reason }) = effects.pop() else {
            panic!("the session is handed over to be finalised")
        };
        assert!(effects.is_empty());
        assert_eq!(reason, crate::app::live::STOPPED);
        assert!(app.views.live.session().is_none() && !app.animating());
        let finished = session.finish(&reason).map(Box::new).map_err(|e| e.to_string());
        app.receive(Message::Live(SessionMessage::Finished(finished)));
        let saved = app.views.live.saved().unwrap();
        let session = Session::open(&saved.dir).unwrap();
        assert_eq!(session.meta.status, crate::session::format::Status::Aborted);
        assert_eq!(session.meta.end.unwrap().reason, reason);
        assert!(!app.animating());
    }

    #[test]
    fn the_proxy_test_opens_with_its_keys_as_keys_and_enter_opens_the_prompt() {
        let mut app = app();
        press(&mut app, digit(ViewId::Proxy));
        press(&mut app, digit(ViewId::Annotate));
        assert_eq!(app.active(), ViewId::Annotate, "the digit switched views");
        press(&mut app, digit(ViewId::Proxy));
        press(&mut app, KeyCode::Char('q'));
        assert!(app.should_quit(), "q quits before the prompt is opened");
        let mut app = self::app();
        press(&mut app, digit(ViewId::Proxy));
        press(&mut app, KeyCode::Enter);
        press(&mut app, KeyCode::Char('8'));
        assert_eq!(app.views.proxy.proxy(), "8");
        assert_eq!(app.active(), ViewId::Proxy);
    }

    #[test]
    fn the_proxy_prompt_types_the_view_keys_until_esc_leaves_it() {
        let mut app = app();
        press(&mut app, digit(ViewId::Proxy));
        press(&mut app, KeyCode::Enter);
        for c in ['1', 'q', 'O'] {
            press(&mut app, KeyCode::Char(c));
        }
        assert_eq!(app.views.proxy.proxy(), "1qO");
        assert!(app.active() == ViewId::Proxy && !app.should_quit());
        let keys = app.keys();
        let esc = keys.iter().find(|b| b.keys.contains(&KeyCode::Esc));
        assert_eq!(esc.map(|b| b.help), Some("leave the prompt"));
        let typed_away = |b: &&Binding| matches!(b.action, Action::Quit | Action::ShowView(_));
        assert_eq!(keys.iter().find(typed_away).map(|b| b.help), None, "not listed while typed");
        press(&mut app, KeyCode::Esc);
        assert!(!app.should_quit());
        press(&mut app, digit(ViewId::Observe));
        assert_eq!(app.active(), ViewId::Observe);
    }

    /// The application locked on the recording of a practice drive into `dir`.
    fn locked_on_a_recording(dir: &std::path::Path) -> App<LockedView> {
        let mut app = app();
        app.update(Action::ShowView(ViewId::Practice));
        press(&mut app, KeyCode::Up);
        let effects = app.take_effects();
        let [Effect::StartPractice(setup)] = effects.as_slice() else { panic!("{effects:?}") };
        let setup = RecordingSetup { sessions_dir: dir.to_owned(), ..*setup.clone() };
        let start = std::time::Instant::now();
        let live = RecordingSession::start(setup, start).unwrap();
        App::locked_on(LockedView::Record(RecordRun::Episode(live)))
    }

    #[test]
    fn view_keys_do_nothing_in_a_locked_application_and_are_not_listed() {
        let dir = tempfile::tempdir().unwrap();
        let mut app = locked_on_a_recording(dir.path());
        let view_keys = keymap::global().into_iter().filter(|b| off_when_locked(b.action));
        let codes: Vec<KeyCode> = view_keys.flat_map(|b| b.keys.iter().copied()).collect();
        assert!(codes.contains(&KeyCode::Char('9')) && codes.contains(&KeyCode::Char('L')));
        assert!(codes.contains(&KeyCode::Tab) && codes.contains(&KeyCode::Char('z')));
        for &code in &codes {
            press(&mut app, code);
            assert_eq!(app.active(), ViewId::ALL[0], "{code:?} switched");
            assert_eq!(app.focus(ViewId::ALL[0]), Focus::default(), "{code:?} moved the focus");
        }
        app.update(Action::ShowView(ViewId::Live));
        assert_eq!((app.active(), app.title()), (ViewId::ALL[0], "Record"));
        let listed: Vec<Action> = app.view_keys().iter().map(|b| b.action).collect();
        assert_eq!(listed, [Action::TogglePlay, Action::Quit, Action::ToggleHelp]);
        assert!(!app.should_quit());
        press(&mut app, KeyCode::Char('?'));
        assert!(app.help_shown());
        press(&mut app, KeyCode::Char('q'));
        assert!(!app.help_shown() && !app.should_quit(), "q closes the help first");
        press(&mut app, KeyCode::Char('q'));
        assert!(app.should_quit());
    }

    #[test]
    fn a_disabled_key_falls_through_to_nothing() {
        let mut app = app();
        press(&mut app, digit(ViewId::Replay));
        press(&mut app, KeyCode::Left);
        assert_eq!(app.views.replay.position().0, 0);
        assert!(!app.should_quit());
    }
}
