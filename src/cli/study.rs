//! `empathic study run`: a participant through a study (the paper's protocol).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use super::app::LockedStart;
use super::args::ViewArgs;
use super::console::{require_terminal, say, warn};
use super::lsl::{LslArgs, LslOpenFaceArgs};
use super::numbers;
use super::openface::OpenFaceArgs;
use crate::app::capture::ReactionPlan;
use crate::app::jobs::study_episodes::{EpisodeError, EpisodeStarter, StudyEpisode};
use crate::app::recording::{DEFAULT_TAIL, RecordingSession, RecordingSetup};
use crate::app::study::{Stage, StudyState};
use crate::app::trajectory_recording::{TrajectorySession, TrajectorySetup};
use crate::reactions::observer::{Difficulty, Population};
use crate::robotaxi::EpisodeConfig;
use crate::session::outlets::Outlets;
use crate::session::plan::{Feed, ShownEpisode};
use crate::study::ledger::{dollars, signed_dollars};
use crate::study::progress::{Progress, Status};
use crate::study::protocol::{EpisodePlan, OpenFaceTable, Protocol, TrajectoryPlan};
use crate::terminal::Ending;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};

/// Arguments of `empathic study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    command: StudyCommand,
}

#[derive(Debug, Subcommand)]
enum StudyCommand {
    /// Walk a participant through a study file: instructions, practice, leases,
    /// observed episodes (each recorded as a session) and the payout ledger.
    #[command(
        after_help = "Examples:\n  # Run a study file with participant p07, OpenFace as study.toml says.\n  empathic study run study.toml --participant p07\n  # The same, published on LSL.\n  empathic study run study.toml --participant p07 --lsl"
    )]
    Run(RunArgs),
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The study file (TOML; see the README).
    study: PathBuf,
    /// The participant's id (ASCII letters, digits, `-`, `_`, `.`); running again with the
    /// same id resumes at the next episode.
    #[arg(long, value_name = "ID")]
    participant: String,
    /// The sessions folder the study is recorded into (created if needed).
    #[arg(long, value_name = "DIR", default_value = "study-sessions")]
    sessions: PathBuf,
    /// Seconds reactions are still recorded after each episode's last step.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TAIL.as_secs_f64())]
    tail: f64,
    #[command(flatten)]
    reactions: StudyReactions,
    #[command(flatten)]
    lsl: LslArgs,
}

#[derive(Debug, Args)]
#[command(next_help_heading = "Reactions (default: the simulated observer)")]
#[command(group(clap::ArgGroup::new("reaction_source").multiple(true)
    .args(["follow", "lsl_openface", "openface", "camera", "video"])))]
struct StudyReactions {
    /// OpenFace started by empathic for each episode's session (and stopped at its
    /// end); the study file's `[openface]` table gives the same, these flags win.
    #[command(flatten)]
    started: OpenFaceArgs,
    /// Follow the CSV an OpenFace started by hand is writing (`FeatureExtraction
    /// -device 0 -aus -pose -of FILE`); each episode's session records the file from
    /// its start, and the clock offset is estimated from the lines that arrive during
    /// the episode.
    #[arg(long, value_name = "FILE.csv",
          conflicts_with_all = ["lsl_openface", "openface", "camera", "video"])]
    follow: Option<PathBuf>,
    #[command(flatten)]
    lsl: LslOpenFaceArgs,
    /// With OpenFace's output: the face to read in output of several faces (`face_id`;
    /// 0 is the first); the other faces' rows are recorded, not used.
    #[arg(long, value_name = "N", default_value_t = 0,
          value_parser = numbers::count(0_u32, 1000))]
    face: u32,
    /// Seed of the simulated population.
    #[arg(long, value_name = "S", default_value_t = 0, conflicts_with = "reaction_source",
          value_parser = numbers::seed)]
    population_seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(
        long,
        value_name = "D",
        default_value = "paper-like",
        conflicts_with = "reaction_source"
    )]
    difficulty: Difficulty,
    /// Which person of the population watches.
    #[arg(long, value_name = "I", default_value_t = 0, conflicts_with = "reaction_source",
          value_parser = numbers::count(0_usize, 999))]
    person: usize,
}

pub fn run(args: StudyArgs) -> Result<ExitCode> {
    match args.command {
        StudyCommand::Run(args) => run_study(&args),
    }
}

fn run_study(args: &RunArgs) -> Result<ExitCode> {
    anyhow::ensure!(
        args.tail.is_finite() && (0.0..=600.0).contains(&args.tail),
        "--tail must be between 0 and 600 seconds (got {})",
        args.tail
    );
    let protocol = Protocol::read(&args.study)?;
    crate::session::name::check("participant", &args.participant)?;
    require_terminal(None)?;
    let outlets = args.lsl.open(&args.participant, false)?;
    std::fs::create_dir_all(&args.sessions)
        .with_context(|| format!("creating the sessions folder {}", args.sessions.display()))?;
    let progress_path = Progress::path(&args.sessions, &args.participant);
    let starter = SessionStarter {
        sessions_dir: args.sessions.clone(),
        participant: args.participant.clone(),
        study: protocol.name.clone(),
        episodes: protocol.episodes.len(),
        config: protocol.config,
        pace: protocol.steps_per_second,
        tail: Duration::from_secs_f64(args.tail),
        reactions: reaction_plan(&args.reactions, protocol.openface.as_ref())?,
        outlets,
    };
    let state = StudyState::new(protocol, &args.participant, progress_path)?;
    let (mut state, mut starter, ended) =
        LockedStart::new(&args.view)?.open_study(state, Box::new(starter))?;
    // Leaving early (q, a signal, a dropped connection) keeps what was recorded and
    // saves the progress, so the same command resumes.
    if !matches!(state.stage(), Stage::Summary | Stage::Aborted) {
        let reason = ended.as_ref().map_or("the terminal view failed", |e| e.reason());
        state.abort(reason);
    }
    state.perform_pending(starter.as_mut(), Instant::now());
    let ending = ended.context("running the terminal view")?;
    print_summary(&state, args);
    // A study stopped before its end is no success to a script, however it was left.
    if ending == Ending::Quit && state.progress().status != Status::Complete {
        return Ok(ExitCode::from(1));
    }
    Ok(ending.exit_code())
}

/// The study's reactions: what the command line names, else the study file's
/// `[openface]`, else the simulated observer.
fn reaction_plan(
    reactions: &StudyReactions,
    table: Option<&OpenFaceTable>,
) -> Result<ReactionPlan> {
    let face = reactions.face;
    let named = &reactions.started;
    let started = match table {
        Some(table) if named.camera.is_none() && named.video.is_none() => OpenFaceArgs {
            openface: named.openface.clone().or_else(|| table.binary.clone()),
            camera: table.camera,
            video: table.video.clone(),
        },
        _ => named.clone(),
    };
    if let Some(path) = &reactions.follow {
        return Ok(ReactionPlan::Follow { path: path.clone(), face });
    }
    if let Some(plan) = reactions.lsl.plan(face)? {
        return Ok(plan);
    }
    if let Some(launch) = started.launch()? {
        return Ok(ReactionPlan::Started { launch, face });
    }
    Ok(ReactionPlan::Simulated {
        population: Population::new(reactions.population_seed, reactions.difficulty),
        person: reactions.person,
        session: 0,
    })
}

fn print_summary(state: &StudyState, args: &RunArgs) {
    let progress = state.progress();
    let ledger = progress.ledger(state.protocol().payout);
    for (entry, done) in ledger.entries.iter().zip(&progress.episodes) {
        say(&format!(
            "session {} ({}): {:+} points, {} -> {}  [{}]",
            entry.episode,
            entry.vehicle,
            entry.points,
            signed_dollars(entry.net),
            dollars(entry.balance),
            done.session
        ));
    }
    for (index, session) in progress.trajectories.iter().enumerate() {
        say(&format!("robot trajectory {}: [{session}]", index + 1));
    }
    let robots = state.protocol().trajectories.len();
    let left = state.protocol().episodes.len().saturating_sub(progress.next_episode())
        + robots.saturating_sub(progress.trajectories.len());
    say(&format!(
        "participant {}: balance {}; {} of {} episodes and {} of {robots} robot trajectories done{}; sessions in {}",
        progress.participant,
        dollars(ledger.balance()),
        progress.episodes.len(),
        state.protocol().episodes.len(),
        progress.trajectories.len(),
        if left > 0 { " (run again to resume)" } else { "" },
        args.sessions.display()
    ));
    if let Some(problem) = state.problem() {
        warn(&format!("warning: {problem}"));
    }
}

/// Starts each episode of the study as a live session.
struct SessionStarter {
    sessions_dir: PathBuf,
    participant: String,
    study: String,
    episodes: usize,
    config: EpisodeConfig,
    pace: f64,
    tail: Duration,
    reactions: ReactionPlan,
    outlets: Option<Outlets>,
}

impl SessionStarter {
    /// The study's reactions; the simulated observer's `observer_session`-th session.
    fn reactions_for(&self, observer_session: u64) -> ReactionPlan {
        match &self.reactions {
            ReactionPlan::Simulated { population, person, .. } => ReactionPlan::Simulated {
                population: *population,
                person: *person,
                session: observer_session,
            },
            other => other.clone(),
        }
    }

    fn start(
        &self,
        name: String,
        condition: &str,
        notes: String,
        episode: Feed,
        observer_session: u64,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let reactions = self.reactions_for(observer_session);
        let setup = RecordingSetup {
            sessions_dir: self.sessions_dir.clone(),
            name: Some(name),
            participant: self.participant.clone(),
            condition: condition.to_owned(),
            notes,
            episode,
            steps_per_second: self.pace,
            reactions,
            tail: self.tail,
            outlets: self.outlets.clone(),
        };
        Ok(Box::new(RecordingSession::start(setup, start)?))
    }
}

impl EpisodeStarter for SessionStarter {
    fn practice(
        &mut self,
        seed: u64,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let name = format!("{}-practice", self.participant);
        let notes = format!("study {:?}: the practice drive", self.study);
        self.start(name, "practice", notes, Feed::drive(seed, self.config), 0, start)
    }

    fn observed(
        &mut self,
        index: usize,
        plan: &EpisodePlan,
        vehicle: &str,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let shown = ShownEpisode::from_plan(plan, self.config)?;
        let name = format!("{}-{:02}-{}", self.participant, index + 1, shown.id);
        let notes = format!(
            "study {:?}: session {} of {}, vehicle {vehicle}",
            self.study,
            index + 1,
            self.episodes
        );
        self.start(name, "observe", notes, shown.into(), index as u64 + 1, start)
    }

    fn trajectory(
        &mut self,
        index: usize,
        plan: &TrajectoryPlan,
        start: Instant,
    ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
        let TrajectoryPlan { file, trajectory, table } = plan.clone();
        let name = format!("{}-robot-{:02}-{}", self.participant, index + 1, trajectory.id);
        let notes =
            format!("study {:?}: robot trajectory {} after the episodes", self.study, index + 1);
        let setup = TrajectorySetup {
            sessions_dir: self.sessions_dir.clone(),
            name: Some(name),
            participant: self.participant.clone(),
            condition: "observe".to_owned(),
            notes,
            trajectory,
            table,
            file,
            reactions: self.reactions_for(self.episodes as u64 + 1 + index as u64),
            tail: self.tail,
            outlets: self.outlets.clone(),
        };
        Ok(Box::new(TrajectorySession::start(setup, start)?))
    }
}
