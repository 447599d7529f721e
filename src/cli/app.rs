//! The application in the terminal: every view's starting state, one screen for all.

use anyhow::{Context, Result};
use crossterm::event::KeyEvent;
use ratatui::Frame;

use crate::app::action::Action;
use crate::app::drive::DriveState;
use crate::app::observe::{MappingTrace, ObserveState};
use crate::app::replay::ReplayState;
use crate::app::shell::{App, Views};
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view::ViewId;
use crate::inference::UpdateRule;
use crate::mapping::checkpoint::Checkpoint;
use crate::reactions::features::Stride;
use crate::robotaxi::episode::{self, STUDY_STEPS_PER_SECOND};
use crate::robotaxi::{Env, EpisodeConfig, MixedAgent};
use crate::session::Session;
use crate::sorting::builtin::builtin;
use crate::sorting::table::Table;
use crate::terminal::{self, Ending, Screen};
use crate::ui::shell::AppView;
use crate::ui::theme::Theme;

/// The seed of the episodes the application starts with.
const START_SEED: u64 = 0;
/// The bundled session Observe opens on, and the checkpoint trained on the bundled
/// cohort (README, "The bundled mapping"), both inside the repository.
const BUNDLED_SESSION: &str = "sessions/sim-00-mixed-seed2020";
const BUNDLED_CHECKPOINT: &str = "models/bundled-cohort/final_0.safetensors";

fn in_repository(relative: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// The checkpoint trained on the bundled cohort.
pub fn bundled_checkpoint() -> std::path::PathBuf {
    in_repository(BUNDLED_CHECKPOINT)
}

/// The first built-in robot trajectory on the standard table.
pub fn first_trajectory() -> Result<(crate::sorting::trajectory::Trajectory, Table)> {
    let trajectory = builtin()?.into_iter().next().context("no built-in trajectory")?;
    Ok((trajectory, Table::standard()))
}

/// A Robotaxi session observed with a checkpoint's reading of it, beside `robot`.
pub fn observe(
    session_dir: &std::path::Path,
    checkpoint: &std::path::Path,
    robot: crate::sorting::trajectory::Trajectory,
    table: Table,
) -> Result<ObserveState> {
    let session = Session::open(session_dir)
        .with_context(|| format!("opening the session {}", session_dir.display()))?;
    let loaded = Checkpoint::open(checkpoint)
        .with_context(|| format!("loading the checkpoint {}", checkpoint.display()))?;
    let stride = Stride::new(loaded.meta.feature_stride.unwrap_or(Stride::DEFAULT.rows()))?;
    let net = loaded.net()?;
    let name =
        checkpoint.file_stem().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let mapping =
        MappingTrace::of(name, &net, &session, stride, UpdateRule::BAYES).with_context(|| {
            format!("reading {} with {}", session_dir.display(), checkpoint.display())
        })?;
    Ok(ObserveState::new(&session, Some(mapping), robot, table, stride))
}

/// The application as it opens without arguments: a bundled session observed with the
/// bundled checkpoint, the study agent's episode on seed 0 replayed, the first
/// built-in robot trajectory, a practice field on seed 0.
pub fn start() -> Result<App> {
    let (env_rng, agent_rng) = episode::seeded_rngs(START_SEED, 0);
    let env = Env::new(EpisodeConfig::STUDY, env_rng);
    let recording = episode::play(env, MixedAgent::new(agent_rng));
    let replay = ReplayState::new(format!("mixed agent, seed {START_SEED}"), recording);
    let (trajectory, table) = first_trajectory()?;
    let observe = observe(
        &in_repository(BUNDLED_SESSION),
        &bundled_checkpoint(),
        trajectory.clone(),
        table.clone(),
    )?;
    let sorting = TrajectoryPlayback::new(trajectory.id.clone(), trajectory, table);
    let (env_rng, _) = episode::seeded_rngs(START_SEED, 0);
    let practice = DriveState::new(
        format!("practice, seed {START_SEED}"),
        Env::new(EpisodeConfig::STUDY, env_rng),
        STUDY_STEPS_PER_SECOND,
    );
    Ok(App::new(Views { observe, replay, sorting, practice }))
}

/// Runs the application on `view` until the person leaves or the terminal goes away;
/// returns its final state and how it ended.
pub fn open(mut app: App, view: ViewId, theme: Theme) -> Result<(App, Ending)> {
    super::require_terminal(None)?;
    app.update(Action::ShowView(view));
    let mut screen = AppScreen { app, theme };
    let ending = terminal::run(&mut screen).context("running the terminal application")?;
    Ok((screen.app, ending))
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
