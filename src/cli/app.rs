//! The application in the terminal: every view's starting state, one screen for all.

use anyhow::{Context, Result};
use crossterm::event::KeyEvent;
use ratatui::Frame;

use crate::app::action::Action;
use crate::app::drive::DriveState;
use crate::app::replay::ReplayState;
use crate::app::shell::App;
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view::ViewId;
use crate::robotaxi::episode::{self, STUDY_STEPS_PER_SECOND};
use crate::robotaxi::{Env, EpisodeConfig, MixedAgent};
use crate::sorting::builtin::builtin;
use crate::sorting::table::Table;
use crate::terminal::{self, Screen};
use crate::ui::shell::AppView;
use crate::ui::theme::Theme;

/// The seed of the episodes the application starts with.
const START_SEED: u64 = 0;

/// The application as it opens without arguments: the study agent's episode on seed 0
/// replayed, the first built-in robot trajectory, a practice field on seed 0.
pub fn start() -> Result<App> {
    let (env_rng, agent_rng) = episode::seeded_rngs(START_SEED, 0);
    let env = Env::new(EpisodeConfig::STUDY, env_rng);
    let recording = episode::play(env, MixedAgent::new(agent_rng));
    let replay = ReplayState::new(format!("mixed agent, seed {START_SEED}"), recording);
    let trajectory = builtin()?.into_iter().next().context("no built-in trajectory")?;
    let sorting = TrajectoryPlayback::new(trajectory.id.clone(), trajectory, Table::standard());
    let (env_rng, _) = episode::seeded_rngs(START_SEED, 0);
    let practice = DriveState::new(
        format!("practice, seed {START_SEED}"),
        Env::new(EpisodeConfig::STUDY, env_rng),
        STUDY_STEPS_PER_SECOND,
    );
    Ok(App::new(replay, sorting, practice))
}

/// Runs the application on `view` until the person leaves; returns its final state.
pub fn open(mut app: App, view: ViewId, theme: Theme) -> Result<App> {
    super::require_terminal(None)?;
    app.update(Action::ShowView(view));
    let mut screen = AppScreen { app, theme };
    terminal::run(&mut screen).context("running the terminal application")?;
    Ok(screen.app)
}

struct AppScreen {
    app: App,
    theme: Theme,
}

impl Screen for AppScreen {
    fn action_for(&self, key: KeyEvent) -> Option<Action> {
        self.app.action_for(key)
    }

    fn update(&mut self, action: Action) {
        self.app.update(action);
    }

    fn draw(&self, frame: &mut Frame) {
        frame.render_widget(AppView { app: &self.app, theme: &self.theme }, frame.area());
    }

    fn should_quit(&self) -> bool {
        self.app.should_quit()
    }

    fn animating(&self) -> bool {
        self.app.animating()
    }
}
