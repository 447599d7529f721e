//! Snapshots of the study's screens, from a study run with real live sessions (the
//! simulated observer) and fixed ticks.

use std::path::Path;
use std::time::{Duration, Instant};

use empathic::app::action::Action;
use empathic::app::capture::ReactionPlan;
use empathic::app::recording::{RecordingSession, RecordingSetup};
use empathic::app::shell::{App, LockedView};
use empathic::app::study::{EpisodeError, EpisodeStarter, StudyEpisode, StudyState};
use empathic::app::trajectory_recording::{TrajectorySession, TrajectorySetup};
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
    fn start(&self, feed: Feed) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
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
        Ok(Box::new(RecordingSession::start(setup, Instant::now())?))
    }
}

impl EpisodeStarter for Starter {
    fn practice(&mut self, seed: u64) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        self.start(Feed::drive(seed, EpisodeConfig { steps: 10, ..EpisodeConfig::STUDY }))
    }
    fn observed(
        &mut self,
        _index: usize,
        plan: &EpisodePlan,
        _vehicle: &str,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let config = EpisodeConfig { steps: 10, ..EpisodeConfig::STUDY };
        self.start(ShownEpisode::from_plan(plan, config)?.into())
    }
    fn trajectory(
        &mut self,
        _index: usize,
        plan: &TrajectoryPlan,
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
        Ok(Box::new(TrajectorySession::start(setup, Instant::now())?))
    }
}

fn study(dir: &Path) -> StudyState {
    let protocol = Protocol::parse(STUDY, Path::new(".")).unwrap();
    let progress = Progress::path(dir, "p1");
    StudyState::new(protocol, "p1", progress, Box::new(Starter(dir.to_owned()))).unwrap()
}

fn draw(state: &StudyState, width: u16, height: u16) -> Terminal<TestBackend> {
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|f| f.render_widget(StudyView { state, theme: &theme }, f.area())).unwrap();
    terminal
}

fn watch_to_the_end(state: &mut StudyState) {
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
    let protocol = Protocol::parse(&text, Path::new(".")).unwrap();
    let progress = Progress::path(dir.path(), "p1");
    let starter = Box::new(Starter(dir.path().to_owned()));
    let mut state = StudyState::new(protocol, "p1", progress, starter).unwrap();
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

/// The application locked on `state`, as `study run` opens it.
fn locked(state: StudyState) -> App<LockedView> {
    empathic::app::shell::App::locked_on(state.into())
}

#[test]
fn the_study_in_the_application_names_only_itself_at_80x24_and_160x48() {
    let dir = tempfile::tempdir().unwrap();
    let theme = Theme::load(None, ColorMode::TrueColor).unwrap();
    let mut app = locked(study(dir.path()));
    assert_snapshot!("locked_80x24", draw_app(&app, &theme, 80, 24).backend());
    app.update(Action::Confirm);
    assert_snapshot!("locked_lease_160x48", draw_app(&app, &theme, 160, 48).backend());
    app.update(Action::Confirm);
    for _ in 0..4 {
        app.update(Action::Tick(Duration::from_millis(100)));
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
