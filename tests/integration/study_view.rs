//! Snapshots of the study's screens, from a study run with real live sessions (the
//! simulated observer) and fixed ticks.

use std::path::Path;
use std::time::{Duration, Instant};

use empathic::app::action::Action;
use empathic::app::capture::ReactionPlan;
use empathic::app::jobs::study_episodes::{self, EpisodeError, EpisodeStarter, StudyEpisode};
use empathic::app::recording::{RecordingSession, RecordingSetup};
use empathic::app::shell::{App, LockedView};
use empathic::app::study::StudyState;
use empathic::app::trajectory_recording::{TrajectorySession, TrajectorySetup};
use empathic::app::work::{Effect, Message};
use empathic::reactions::observer::{Difficulty, Population};
use empathic::robotaxi::EpisodeConfig;
use empathic::session::plan::{Feed, ShownEpisode};
use empathic::study::progress::Progress;
use empathic::study::protocol::{EpisodePlan, Protocol, TrajectoryPlan};
use empathic::ui::study::{MIN_SIZE, StudyView};
use empathic::ui::theme::{ColorMode, Theme};
use insta::assert_snapshot;

use crate::support::{draw_app, without_live_status};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

const STUDY: &str = r#"
name = "Snapshot study"
steps = 10
vehicles = ["yellow bus", "green van"]
[practice]
enabled = false
[[episode]]
agent = "passenger"
seed = 1
[[episode]]
agent = "parked-car"
seed = 2
"#;

struct Starter(std::path::PathBuf);

impl Starter {
    fn start(&self, feed: Feed, start: Instant) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let setup = RecordingSetup {
            sessions_dir: self.0.clone(),
            name: None,
            participant: "p1".into(),
            condition: "observe".into(),
            notes: String::new(),
            episode: feed,
            steps_per_second: 10.0,
            reactions: ReactionPlan::Simulated {
                population: Population::new(0, Difficulty::Easy),
                person: 0,
                session: 0,
            },
            tail: Duration::from_millis(100),
            outlets: None,
        };
        Ok(Box::new(RecordingSession::start(setup, start)?))
    }
}

impl EpisodeStarter for Starter {
    fn practice(
        &mut self,
        seed: u64,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        self.start(Feed::drive(seed, EpisodeConfig { steps: 10, ..EpisodeConfig::STUDY }), start)
    }
    fn observed(
        &mut self,
        _index: usize,
        plan: &EpisodePlan,
        _vehicle: &str,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let config = EpisodeConfig { steps: 10, ..EpisodeConfig::STUDY };
        self.start(ShownEpisode::from_plan(plan, config)?.into(), start)
    }
    fn trajectory(
        &mut self,
        _index: usize,
        plan: &TrajectoryPlan,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let TrajectoryPlan { file, trajectory, table } = plan.clone();
        let setup = TrajectorySetup {
            sessions_dir: self.0.clone(),
            name: None,
            participant: "p1".into(),
            condition: "observe".into(),
            notes: String::new(),
            trajectory,
            table,
            file,
            reactions: ReactionPlan::Simulated {
                population: Population::new(0, Difficulty::Easy),
                person: 0,
                session: 3,
            },
            tail: Duration::from_millis(100),
            outlets: None,
        };
        Ok(Box::new(TrajectorySession::start(setup, start)?))
    }
}

/// A study and the starter its work is performed with, as the runtime does after every
/// update.
struct Driven {
    state: StudyState,
    starter: Starter,
}

impl Driven {
    fn update(&mut self, action: Action) {
        self.state.update(action);
        self.state.perform_pending(&mut self.starter, Instant::now());
    }
}

impl std::ops::Deref for Driven {
    type Target = StudyState;

    fn deref(&self) -> &StudyState {
        &self.state
    }
}

fn study_of(text: &str, dir: &Path) -> Driven {
    let protocol = Protocol::parse(text, Path::new(".")).unwrap();
    let state = StudyState::new(protocol, "p1", Progress::path(dir, "p1")).unwrap();
    Driven { state, starter: Starter(dir.to_owned()) }
}

fn study(dir: &Path) -> Driven {
    study_of(STUDY, dir)
}

fn draw(state: &StudyState, width: u16, height: u16) -> Terminal<TestBackend> {
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|f| f.render_widget(StudyView { state, theme: &theme }, f.area())).unwrap();
    terminal
}

fn watch_to_the_end(state: &mut Driven) {
    for _ in 0..20 {
        state.update(Action::Tick(Duration::from_millis(100)));
    }
}

#[test]
fn the_screens_of_a_study() {
    let dir = tempfile::tempdir().unwrap();
    let mut state = study(dir.path());
    assert_snapshot!("instructions", draw(&state, 80, 24).backend());
    state.update(Action::Confirm);
    state.update(Action::SelectNext);
    assert_snapshot!("lease", draw(&state, 80, 24).backend());
    state.update(Action::Confirm);
    watch_to_the_end(&mut state);
    assert_snapshot!("settled", draw(&state, 80, 24).backend());
    state.update(Action::Confirm);
    state.update(Action::Abort);
    assert_snapshot!("confirm_abort", draw(&state, 80, 24).backend());
    state.update(Action::Decline);
    state.update(Action::Confirm);
    watch_to_the_end(&mut state);
    state.update(Action::Confirm);
    assert_snapshot!("summary", draw(&state, 80, 24).backend());
}

#[test]
fn a_robot_trajectory_after_the_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sorting/recycle-can.csv");
    let text = format!(
        "name = \"Robot study\"\nvehicles = [\"bus\"]\n[practice]\nenabled = false\n\
         [[episode]]\nagent = \"passenger\"\n[[trajectory]]\nfile = {bundled:?}\n"
    );
    let mut state = study_of(&text, dir.path());
    state.update(Action::Confirm);
    state.update(Action::Confirm);
    watch_to_the_end(&mut state);
    state.update(Action::Confirm);
    assert_snapshot!("robot_intro", draw(&state, 80, 24).backend());
    state.update(Action::Confirm);
    for _ in 0..30 {
        state.update(Action::Tick(Duration::from_millis(100)));
    }
    let screen = draw(&state, 80, 24).backend().to_string();
    for shown in ["Robot sorting", "From above", "From the side", "time 3.00 / 8.38 s", "REC"] {
        assert!(screen.contains(shown), "{shown}: {screen}");
    }
}

#[test]
fn below_the_minimum_size_it_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let state = study(dir.path());
    let (width, height) = MIN_SIZE;
    assert_snapshot!("minimum", draw(&state, width, height).backend());
    let text = draw(&state, width, height - 1).backend().to_string();
    assert!(text.contains("Terminal too small"), "{text}");
    for (w, h) in [(0, 0), (1, 1), (3, 40), (120, 2)] {
        draw(&state, w, h);
    }
}

/// The application locked on `study`, as `study run` opens it, and its starter.
fn locked(study: Driven) -> (App<LockedView>, Starter) {
    (App::locked_on(LockedView::Study(study.state)), study.starter)
}

/// Updates the application and performs the work it asks for, as the runtime does.
fn update(app: &mut App<LockedView>, starter: &mut Starter, action: Action) {
    app.update(action);
    loop {
        let effects = app.take_effects();
        if effects.is_empty() {
            return;
        }
        for effect in effects {
            let Effect::Study(effect) = effect else { panic!("{effect:?}") };
            let message = study_episodes::perform(effect, starter, Instant::now());
            app.receive(Message::Study(message));
        }
    }
}

#[test]
fn the_study_in_the_application_names_only_itself_at_80x24_and_160x48() {
    let dir = tempfile::tempdir().unwrap();
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let (mut app, mut starter) = locked(study(dir.path()));
    assert_snapshot!("locked_80x24", draw_app(&app, &theme, 80, 24).backend());
    update(&mut app, &mut starter, Action::Confirm);
    assert_snapshot!("locked_lease_160x48", draw_app(&app, &theme, 160, 48).backend());
    update(&mut app, &mut starter, Action::Confirm);
    for _ in 0..4 {
        update(&mut app, &mut starter, Action::Tick(Duration::from_millis(100)));
    }
    let watching = draw_app(&app, &theme, 160, 48);
    assert_snapshot!("locked_watching_160x48", without_live_status(&watching));
    assert!(watching.backend().to_string().contains("● REC p1-passenger-seed1"));
    app.update(Action::ToggleHelp);
    let help = without_live_status(&draw_app(&app, &theme, 80, 24));
    assert_snapshot!("locked_help", help);
    for view in empathic::app::view_id::ViewId::ALL {
        assert!(!help.contains(view.title()), "{view:?} is offered: {help}");
    }
}
