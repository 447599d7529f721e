//! `empathic record`: one observed episode (a Robotaxi agent's, a `.record` played back,
//! or a robot trajectory) recorded as a session, in the application locked on it or
//! headless.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;

use super::app::LockedStart;
use super::args::{AgentChoice, ViewArgs, parse_pace};
use super::console::say;
use super::inputs::load_checked;
use super::lsl::LslArgs;
use super::numbers;
use super::recording::{
    RecordReactions, announce, check_recording, end_reason, note_other_faces, reaction_plan,
    run_headless, saved_line,
};
use crate::app::record::RecordRun;
use crate::app::recording::{DEFAULT_TAIL, RecordingSession, RecordingSetup};
use crate::app::trajectory_recording::{TrajectorySession, TrajectorySetup};
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::session::outlets::Outlets;
use crate::session::plan::ShownEpisode;
use crate::study::protocol::StudyAgent;
use crate::terminal::{Ending, Signals};

/// Arguments of `empathic record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The participant's id (ASCII letters, digits, `-`, `_`, `.`).
    #[arg(long, value_name = "ID")]
    participant: String,
    /// The sessions folder to record into (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The session's name [default: <participant>-<episode>]; `-2`, ... when taken.
    #[arg(long)]
    name: Option<String>,
    /// Steps per second (the study showed about 1.2).
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pace: f64,
    /// Seconds reactions are still recorded after the last step.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TAIL.as_secs_f64())]
    tail: f64,
    /// The study condition.
    #[arg(long, default_value = "observe")]
    condition: String,
    /// Free-text notes stored with the session.
    #[arg(long, default_value = "")]
    notes: String,
    /// No terminal view: progress lines on standard output (for scripts and tests).
    #[arg(long)]
    headless: bool,
    #[command(flatten)]
    episode: RecordEpisode,
    #[command(flatten)]
    reactions: RecordReactions,
    #[command(flatten)]
    lsl: LslArgs,
}

#[derive(Debug, Args)]
#[command(next_help_heading = "Episode")]
struct RecordEpisode {
    /// Play back a legacy `.record` episode instead of an agent.
    #[arg(long, value_name = "FILE.record", conflicts_with_all = ["agent", "seed", "steps", "pilot"])]
    record: Option<PathBuf>,
    /// Show a robot sorting trajectory (at its own 40 Hz) instead of Robotaxi.
    #[arg(long, value_name = "FILE.csv", conflicts_with_all = ["record", "agent", "seed", "steps", "pilot", "pace"])]
    trajectory: Option<PathBuf>,
    /// The trajectory's table [default: `table.json` beside it].
    #[arg(long, value_name = "FILE", requires = "trajectory")]
    table: Option<PathBuf>,
    /// Who drives.
    #[arg(long, value_enum, default_value_t = AgentChoice::Mixed)]
    agent: AgentChoice,
    /// The agent's seed (the same as `robotaxi run --seed S`'s first episode).
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// Steps of the agent's episode [default: 200, the study's].
    #[arg(long, value_name = "N", value_parser = numbers::count(1_u32, 10_000))]
    steps: Option<u32>,
    /// The pilot's settings (400 steps, +2 per passenger).
    #[arg(long)]
    pilot: bool,
}

fn study_agent(choice: AgentChoice) -> StudyAgent {
    match choice {
        AgentChoice::Mixed => StudyAgent::Mixed,
        AgentChoice::Passenger => StudyAgent::Passenger,
        AgentChoice::Roadblock => StudyAgent::Roadblock,
        AgentChoice::ParkedCar => StudyAgent::ParkedCar,
        AgentChoice::Random => StudyAgent::Random,
    }
}

/// Records one observed episode.
pub fn record(args: &RecordArgs) -> Result<ExitCode> {
    check_recording(args.tail, &args.reactions, args.headless)?;
    let outlets = args.lsl.open(&args.participant, false)?;
    // Watched before the session starts, so no signal is missed.
    let signals = Signals::watch().context("installing the signal handlers")?;
    let (saved, ending) = match &args.episode.trajectory {
        Some(file) => record_trajectory(args, file, outlets, &signals)?,
        None => record_episode(args, outlets, &signals)?,
    };
    say(&saved.line);
    if saved.frames == 0 {
        say("NO REACTIONS: not one reaction frame arrived, so this session is not usable for \
             training (check that the reaction source was running)");
        if ending == Ending::Quit {
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ending.exit_code())
}

/// What a recording saved: the line saying so, and the reaction frames recorded.
struct Saved {
    line: String,
    frames: u64,
}

fn starting(args: &RecordArgs) -> String {
    format!("starting a session in {}", args.out.display())
}

/// The application to record in, unless `headless`: ready before the session starts,
/// so that nothing but the terminal can fail once it has.
fn locked_start(args: &RecordArgs) -> Result<Option<LockedStart>> {
    (!args.headless).then(|| LockedStart::new(&args.view)).transpose()
}

/// Records a Robotaxi episode; returns what was saved, and how it ended.
fn record_episode(
    args: &RecordArgs,
    outlets: Option<Outlets>,
    signals: &Signals,
) -> Result<(Saved, Ending)> {
    let episode = if let Some(path) = &args.episode.record {
        ShownEpisode::load(path)?
    } else {
        let base = if args.episode.pilot { EpisodeConfig::PILOT } else { EpisodeConfig::STUDY };
        let config = EpisodeConfig { steps: args.episode.steps.unwrap_or(base.steps), ..base };
        ShownEpisode::play(study_agent(args.episode.agent), args.episode.seed, config)
    };
    let setup = RecordingSetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
        episode: episode.into(),
        steps_per_second: args.pace,
        reactions: reaction_plan(&args.reactions)?,
        tail: Duration::from_secs_f64(args.tail),
        outlets,
    };
    let app = locked_start(args)?;
    let start = Instant::now();
    let live = RecordingSession::start(setup, start).with_context(|| starting(args))?;
    record_run(RecordRun::Episode(live), start, signals, app)
}

/// Records a robot trajectory; returns what was saved, and how it ended.
fn record_trajectory(
    args: &RecordArgs,
    file: &Path,
    outlets: Option<Outlets>,
    signals: &Signals,
) -> Result<(Saved, Ending)> {
    let (trajectory, table) = load_checked(file, args.episode.table.as_deref())?;
    let setup = TrajectorySetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
        trajectory,
        table,
        file: file.to_owned(),
        reactions: reaction_plan(&args.reactions)?,
        tail: Duration::from_secs_f64(args.tail),
        outlets,
    };
    let app = locked_start(args)?;
    let start = Instant::now();
    let live = TrajectorySession::start(setup, start).with_context(|| starting(args))?;
    record_run(RecordRun::Trajectory(live), start, signals, app)
}

/// Shows and records a session started at `start` to its end, headless or in `app`
/// locked on it, then finalises it; a terminal view that failed is reported after.
fn record_run(
    mut run: RecordRun,
    start: Instant,
    signals: &Signals,
    app: Option<LockedStart>,
) -> Result<(Saved, Ending)> {
    announce(run.live());
    let ended = match app {
        None => Ok(run_headless(run.live_mut(), start, signals)),
        Some(app) => {
            let ended;
            (run, ended) = app.open_recording(run, start)?;
            ended
        }
    };
    let saved = finish_recording(run, &ended)?;
    Ok((saved, ended.context("running the terminal view")?))
}

/// Finalises a recording that ended as `ended` says; returns what it saved.
fn finish_recording(run: RecordRun, ended: &std::io::Result<Ending>) -> Result<Saved> {
    match run {
        RecordRun::Episode(live) => {
            let reason = end_reason(&live, ended);
            let finished = live.finish(reason)?;
            note_other_faces(finished.faces_note.as_deref());
            Ok(Saved { line: saved_line(&finished), frames: finished.frames })
        }
        RecordRun::Trajectory(live) => {
            let reason = end_reason(&live, ended);
            let finished = live.finish(reason)?;
            note_other_faces(finished.faces_note.as_deref());
            let line = format!(
                "saved {}: {}, {} samples, return {:+}, {} reaction frames",
                finished.dir.display(),
                finished.status.name(),
                finished.samples,
                finished.total,
                finished.frames
            );
            Ok(Saved { line, frames: finished.frames })
        }
    }
}
