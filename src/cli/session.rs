//! `empathic record`, `empathic session import|export|check` and
//! `empathic simulate cohort`: recording, bringing in, exporting and checking sessions.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use super::app::LockedStart;
use super::robotaxi::{AgentChoice, parse_pace};
use super::{ThemeArgs, say, show, write_new_file};
use crate::app::action::Action;
use crate::app::live::{
    DEFAULT_TAIL, Finished, LiveRun, LiveSession, LiveSetup, ReactionPlan, self_ending,
};
use crate::app::live_trajectory::{TrajectorySession, TrajectorySetup};
use crate::app::record::{RecordRun, WallClocked};
use crate::reactions::features::Stride;
use crate::reactions::observer::{Difficulty, Population};
use crate::reactions::windows::WindowSpec;
use crate::report::counted;
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::robotaxi::study_agent::STUDY_EPISODES;
use crate::session::check::check;
use crate::session::import::{
    ImportSpec, Imported, StepTimes, TrajectoryImportSpec, import, import_trajectory,
    read_step_times,
};
use crate::session::plan::ShownEpisode;
use crate::session::simulated::{
    CohortSpec, EPISODES_PER_PERSON, EpisodeChoice, PAPER_EPISODES, RobotCohortSpec,
    TRAJECTORIES_PER_PERSON, generate, generate_robot,
};
use crate::session::{Session, export};
use crate::sorting::{Table, Trajectory};
use crate::study::protocol::StudyAgent;
use crate::terminal::{Ending, Signals};

/// Arguments of `empathic session`.
#[derive(Debug, Args)]
pub struct SessionArgs {
    #[command(subcommand)]
    command: SessionCommand,
}

#[derive(Debug, Subcommand)]
enum SessionCommand {
    /// Make a session from a `.record` episode (or a robot trajectory) and a separately
    /// recorded OpenFace CSV.
    Import(ImportArgs),
    /// Write a session's episode as `.record`, or its features or windows as CSV.
    Export(ExportArgs),
    /// Check sessions (session folders or sessions folders) and say what they hold.
    Check(CheckArgs),
}

#[derive(Debug, Args)]
struct ImportArgs {
    #[command(flatten)]
    shown: ImportedEpisode,
    /// The trajectory's table [default: `table.json` beside it].
    #[arg(long, value_name = "FILE", requires = "trajectory")]
    table: Option<PathBuf>,
    /// The OpenFace CSV of the person watching it.
    #[arg(long, value_name = "FILE.csv")]
    openface: PathBuf,
    /// OpenFace's timestamp, in ms, when the episode's first step (or the trajectory's
    /// first sample) was shown: how far into the video it starts; negative if the video
    /// started later.
    #[arg(long, value_name = "N", default_value_t = 0.0, allow_negative_numbers = true)]
    offset_ms: f64,
    /// The face to read in files of several faces (`face_id`; 0 is the first).
    #[arg(long, value_name = "N", default_value_t = 0)]
    face: u32,
    #[command(flatten)]
    times: StepTimesArgs,
    /// The participant's id (letters, digits, `-`, `_`, `.`).
    #[arg(long, value_name = "ID")]
    participant: String,
    /// Gesture annotations of the reactions (`annotations.json` format).
    #[arg(long, value_name = "FILE.json")]
    annotations: Option<PathBuf>,
    /// The study condition.
    #[arg(long, default_value = "observe")]
    condition: String,
    /// Free-text notes stored with the session.
    #[arg(long, default_value = "")]
    notes: String,
    /// The sessions folder to add the session to (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What the imported reactions watched.
#[derive(Debug, Args)]
#[group(required = true, multiple = false)]
struct ImportedEpisode {
    /// A Robotaxi episode, in the legacy `.record` format.
    #[arg(long, value_name = "FILE.record")]
    record: Option<PathBuf>,
    /// A robot sorting trajectory, shown at its 40 Hz from its first sample.
    #[arg(long, value_name = "FILE.csv")]
    trajectory: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[group(multiple = false, conflicts_with = "trajectory")]
struct StepTimesArgs {
    /// The steady pace the episode was shown at [default: 1.2].
    #[arg(long, value_name = "R", value_parser = parse_pace)]
    steps_per_second: Option<f64>,
    /// When each step was shown: one time in seconds per line, the initial field first.
    #[arg(long, value_name = "FILE")]
    step_times: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct ExportArgs {
    /// The session folder.
    session: PathBuf,
    #[command(flatten)]
    outputs: ExportOutputs,
    /// Emit a pooled frame every S data rows (features and windows).
    #[arg(long, value_name = "S", default_value_t = Stride::DEFAULT.rows())]
    stride: usize,
    /// Pooled frames before the anchor in each window (k).
    #[arg(long, value_name = "K", default_value_t = WindowSpec::REFERENCE.before)]
    window_before: usize,
    /// Pooled frames after the anchor in each window (l).
    #[arg(long, value_name = "L", default_value_t = WindowSpec::REFERENCE.after)]
    window_after: usize,
}

#[derive(Debug, Args)]
#[group(required = true, multiple = true)]
struct ExportOutputs {
    /// The episode as a legacy `.record` file.
    #[arg(long, value_name = "FILE.record")]
    record: Option<PathBuf>,
    /// The pooled feature frames as CSV.
    #[arg(long, value_name = "FILE.csv")]
    features: Option<PathBuf>,
    /// The model input window around each reward event as CSV.
    #[arg(long, value_name = "FILE.csv")]
    windows: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// Session folders or sessions folders.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: SessionArgs) -> Result<ExitCode> {
    match args.command {
        SessionCommand::Import(args) => import_session(&args),
        SessionCommand::Export(args) => export_session(&args),
        SessionCommand::Check(args) => check_sessions(&args),
    }
}

fn import_session(args: &ImportArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.offset_ms.is_finite(), "--offset-ms must be a number of milliseconds");
    let imported = match (&args.shown.record, &args.shown.trajectory) {
        (_, Some(file)) => import_robot_session(args, file)?,
        (Some(record), None) => import_robotaxi_session(args, record)?,
        (None, None) => bail!("give the episode with --record or --trajectory"),
    };
    for warning in &imported.warnings {
        eprintln!("warning: {warning}");
    }
    say(&format!("imported {}", imported.dir.display()));
    Ok(ExitCode::SUCCESS)
}

fn import_robotaxi_session(args: &ImportArgs, record: &Path) -> Result<Imported> {
    let step_times = match (&args.times.step_times, args.times.steps_per_second) {
        (Some(path), _) => StepTimes::Given(read_step_times(path)?),
        (None, rate) => {
            StepTimes::Steady { steps_per_second: rate.unwrap_or(STUDY_STEPS_PER_SECOND) }
        }
    };
    let spec = ImportSpec {
        record: record.to_owned(),
        openface: args.openface.clone(),
        face: args.face,
        episode_start_s: args.offset_ms / 1000.0,
        step_times,
        participant: args.participant.clone(),
        annotations: args.annotations.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
    };
    import(&spec, &args.out)
        .with_context(|| format!("importing {} into {}", record.display(), args.out.display()))
}

fn import_robot_session(args: &ImportArgs, file: &Path) -> Result<Imported> {
    let (trajectory, table) = super::sorting::load_checked(file, args.table.as_deref())?;
    let spec = TrajectoryImportSpec {
        trajectory,
        table,
        file: file.to_owned(),
        openface: args.openface.clone(),
        face: args.face,
        trajectory_start_s: args.offset_ms / 1000.0,
        participant: args.participant.clone(),
        annotations: args.annotations.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
    };
    import_trajectory(&spec, &args.out)
        .with_context(|| format!("importing {} into {}", file.display(), args.out.display()))
}

fn export_session(args: &ExportArgs) -> Result<ExitCode> {
    let session = Session::open(&args.session)?;
    for note in &session.recovered {
        eprintln!("note: {note}");
    }
    let stride = Stride::new(args.stride)?;
    if let Some(path) = &args.outputs.record {
        if session.sorting.is_some() {
            bail!(
                "{} is a robot sorting session: it has no Robotaxi episode to write as .record \
                 (its trajectory is {} inside it)",
                session.dir.display(),
                crate::session::format::TRAJECTORY_FILE
            );
        }
        write_new_file(path, export::record_text(&session).as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.outputs.features {
        write_new_file(path, export::features_csv(&session, stride).as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    if let Some(path) = &args.outputs.windows {
        let spec = WindowSpec { before: args.window_before, after: args.window_after };
        write_new_file(path, export::windows_csv(&session, stride, spec).as_bytes())?;
        say(&format!("wrote {}", path.display()));
    }
    Ok(ExitCode::SUCCESS)
}

fn check_sessions(args: &CheckArgs) -> Result<ExitCode> {
    let report = check(&args.dirs)?;
    if args.json {
        say(&serde_json::to_string_pretty(&report)?);
    } else {
        show(&report.to_string());
    }
    Ok(if report.all_usable() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Arguments of `empathic record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The participant's id (letters, digits, `-`, `_`, `.`).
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
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Steps of the agent's episode [default: 200, the study's].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    steps: Option<u32>,
    /// The pilot's settings (400 steps, +2 per passenger).
    #[arg(long)]
    pilot: bool,
}

#[derive(Debug, Args)]
#[command(next_help_heading = "Reactions (default: the simulated observer)")]
#[command(group(clap::ArgGroup::new("openface").args(["follow", "stdin"])))]
pub(super) struct RecordReactions {
    /// Follow the CSV OpenFace is writing (`FeatureExtraction -device 0 -of FILE`).
    #[arg(long, value_name = "FILE.csv", conflicts_with = "stdin")]
    follow: Option<PathBuf>,
    /// With --follow: record even though the file does not exist yet (OpenFace is
    /// about to create it); without it, a missing file is an error.
    #[arg(long, requires = "follow")]
    wait_for_file: bool,
    /// Read OpenFace lines from standard input.
    #[arg(long)]
    stdin: bool,
    /// With --follow or --stdin: the face to read in output of several faces
    /// (`face_id`; 0 is the first); the other faces' rows are recorded, not used.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "openface")]
    face: u32,
    /// Seed of the simulated population.
    #[arg(long, value_name = "S", default_value_t = 0, conflicts_with_all = ["follow", "stdin"])]
    population_seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(long, value_name = "D", default_value = "paper-like", conflicts_with_all = ["follow", "stdin"])]
    difficulty: Difficulty,
    /// Which person of the population watches.
    #[arg(long, value_name = "I", default_value_t = 0, conflicts_with_all = ["follow", "stdin"])]
    person: usize,
    /// Which of the person's sessions this is (fresh randomness, same person).
    #[arg(long, value_name = "K", default_value_t = 0, conflicts_with_all = ["follow", "stdin"])]
    observer_session: u64,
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
pub fn record(args: &RecordArgs, theme: &ThemeArgs) -> Result<ExitCode> {
    check_recording(args.tail, &args.reactions, args.headless)?;
    // Watched before the session starts, so no signal is missed.
    let signals = Signals::watch().context("installing the signal handlers")?;
    let (saved, ending) = match &args.episode.trajectory {
        Some(file) => record_trajectory(args, file, &signals, theme)?,
        None => record_episode(args, &signals, theme)?,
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

/// What a recording needs before it starts: a tail of 0 to 600 s, a terminal unless
/// `headless`, and a followed file that exists (unless waiting for it was asked).
pub(super) fn check_recording(
    tail: f64,
    reactions: &RecordReactions,
    headless: bool,
) -> Result<()> {
    check_tail(tail)?;
    if !headless {
        super::require_terminal(Some("--headless"))?;
    }
    check_follow(reactions)
}

/// A recording's tail and reactions, as [`check_recording`] checks them.
pub(super) fn check_reactions(tail: f64, reactions: &RecordReactions) -> Result<()> {
    check_tail(tail)?;
    check_follow(reactions)
}

fn check_tail(tail: f64) -> Result<()> {
    anyhow::ensure!(
        tail.is_finite() && (0.0..=600.0).contains(&tail),
        "--tail must be between 0 and 600 seconds (got {tail})"
    );
    Ok(())
}

fn check_follow(reactions: &RecordReactions) -> Result<()> {
    if let Some(path) = &reactions.follow {
        if !reactions.wait_for_file && !path.exists() {
            bail!(
                "--follow {}: the file does not exist; start OpenFace first (FeatureExtraction \
                 -device 0 -of FILE), or give --wait-for-file to wait for it",
                path.display()
            );
        }
    }
    Ok(())
}

pub(super) fn reaction_plan(reactions: &RecordReactions) -> ReactionPlan {
    match (&reactions.follow, reactions.stdin) {
        (Some(path), _) => ReactionPlan::Follow { path: path.clone(), face: reactions.face },
        (None, true) => ReactionPlan::Stdin { face: reactions.face },
        (None, false) => ReactionPlan::Simulated {
            population: Population::new(reactions.population_seed, reactions.difficulty),
            person: reactions.person,
            session: reactions.observer_session,
        },
    }
}

fn starting(args: &RecordArgs) -> String {
    format!("starting a session in {}", args.out.display())
}

/// The application to record in, unless `headless`: ready before the session starts,
/// so that nothing but the terminal can fail once it has.
fn locked_start(args: &RecordArgs, theme: &ThemeArgs) -> Result<Option<LockedStart>> {
    (!args.headless).then(|| LockedStart::new(theme)).transpose()
}

/// Records a Robotaxi episode; returns what was saved, and how it ended.
fn record_episode(
    args: &RecordArgs,
    signals: &Signals,
    theme: &ThemeArgs,
) -> Result<(Saved, Ending)> {
    let episode = if let Some(path) = &args.episode.record {
        ShownEpisode::load(path)?
    } else {
        let base = if args.episode.pilot { EpisodeConfig::PILOT } else { EpisodeConfig::STUDY };
        let config = EpisodeConfig { steps: args.episode.steps.unwrap_or(base.steps), ..base };
        ShownEpisode::play(study_agent(args.episode.agent), args.episode.seed, config)
    };
    let setup = LiveSetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
        episode: episode.into(),
        steps_per_second: args.pace,
        reactions: reaction_plan(&args.reactions),
        tail: Duration::from_secs_f64(args.tail),
    };
    let app = locked_start(args, theme)?;
    let start = Instant::now();
    let live = LiveSession::start(setup, start).with_context(|| starting(args))?;
    record_run(RecordRun::Episode(WallClocked::new(live, start)), start, signals, app)
}

/// Records a robot trajectory; returns what was saved, and how it ended.
fn record_trajectory(
    args: &RecordArgs,
    file: &Path,
    signals: &Signals,
    theme: &ThemeArgs,
) -> Result<(Saved, Ending)> {
    let (trajectory, table) = super::sorting::load_checked(file, args.episode.table.as_deref())?;
    let setup = TrajectorySetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
        trajectory,
        table,
        file: file.to_owned(),
        reactions: reaction_plan(&args.reactions),
        tail: Duration::from_secs_f64(args.tail),
    };
    let app = locked_start(args, theme)?;
    let start = Instant::now();
    let live = TrajectorySession::start(setup, start).with_context(|| starting(args))?;
    record_run(RecordRun::Trajectory(WallClocked::new(live, start)), start, signals, app)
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
            (run, ended) = app.open(run)?;
            ended
        }
    };
    let saved = finish_recording(run, &ended)?;
    Ok((saved, ended.context("running the terminal view")?))
}

/// Finalises a recording that ended as `ended` says; returns what it saved.
fn finish_recording(run: RecordRun, ended: &std::io::Result<Ending>) -> Result<Saved> {
    match run {
        RecordRun::Episode(WallClocked { live, .. }) => {
            let reason = end_reason(&live, ended);
            let finished = live.finish(reason)?;
            note_other_faces(finished.faces_note.as_deref());
            Ok(Saved { line: saved_line(&finished), frames: finished.frames })
        }
        RecordRun::Trajectory(WallClocked { live, .. }) => {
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

/// Says where a recording is written and where its reactions come from.
pub(super) fn announce(live: &(impl LiveRun + ?Sized)) {
    say(&format!("recording {}", live.dir().display()));
    say(&format!("reactions: {}", live.source_status().label));
}

/// Why a session's recording ended, as stored in it.
pub(super) fn end_reason(live: &impl LiveRun, ended: &std::io::Result<Ending>) -> &'static str {
    self_ending(live).unwrap_or_else(|| {
        ended.as_ref().map_or("the terminal view failed", |ending| ending.reason())
    })
}

pub(super) fn saved_line(finished: &Finished) -> String {
    let clock = finished.clock.map_or_else(
        || "no clock estimate".to_owned(),
        |c| format!("clock offset {:+.3} s ± {:.3} s", c.offset_s, c.spread_s),
    );
    format!("saved {}, {clock}", finished.outline())
}

/// Runs the session without a terminal, a progress line per second, until it is
/// complete, recording fails or a signal arrives.
pub(super) fn run_headless(
    live: &mut (impl LiveRun + ?Sized),
    start: Instant,
    signals: &Signals,
) -> Ending {
    let mut last = start;
    let mut next_report = 1.0;
    loop {
        if let Some(ending) = signals.received() {
            return ending;
        }
        if live.is_complete() || live.failure().is_some() {
            return Ending::Quit;
        }
        std::thread::sleep(Duration::from_millis(20));
        let now = Instant::now();
        live.update(Action::Tick(now - last));
        last = now;
        let t = live.elapsed().as_secs_f64();
        if t >= next_report {
            next_report = t.floor() + 1.0;
            say(&progress_line(live));
        }
    }
}

fn progress_line(live: &(impl LiveRun + ?Sized)) -> String {
    let (step, last) = live.position();
    let source = live.source_status();
    let clock = source.clock.map_or_else(
        || "clock -".to_owned(),
        |c| format!("clock {:+.3}±{:.3} s", c.offset_s, c.spread_s),
    );
    let missing = source
        .missing_file
        .map_or_else(String::new, |path| format!(" FILE MISSING: {path} (waiting for OpenFace)"));
    let faces = match source.other_faces {
        0 => String::new(),
        n => format!(" face {} ({n} rows of other faces left out)", source.face),
    };
    format!(
        "t={:.1}s {} {step}/{last} return {:+} frames {} ({:.1} fps) bad {} {clock}{faces}{missing}",
        live.elapsed().as_secs_f64(),
        live.unit(),
        live.total(),
        source.frames,
        source.fps,
        source.bad_lines
    )
}

/// Says what a recording left out of output of several faces, once it ended.
pub(super) fn note_other_faces(note: Option<&str>) {
    if let Some(note) = note {
        super::warn(&format!("note: {note}"));
    }
}

/// Arguments of `empathic simulate cohort`.
#[derive(Debug, Args)]
pub struct CohortArgs {
    /// What the persons watch: Robotaxi episodes, or robot sorting trajectories.
    #[arg(long, value_enum, default_value_t = CohortTask::Robotaxi)]
    task: CohortTask,
    /// How many simulated persons (persons 0..N of the population).
    #[arg(long, value_name = "N")]
    subjects: usize,
    /// With `--task sorting`: a folder of trajectory files (`*.csv`, with its
    /// `table.json`) [default: the eight built-in trajectories, as in sessions/sorting/].
    #[arg(long, value_name = "DIR")]
    trajectories: Option<PathBuf>,
    /// Study episodes by number [default: 2,37,41,31,30,46, the paper's], regenerated
    /// from the authors' seed (`robotaxi run --agent mixed --study`).
    #[arg(long, value_name = "LIST", value_delimiter = ',', conflicts_with = "played")]
    episodes: Vec<u32>,
    /// Read the episodes from `episode_<n>.record` files in this folder instead.
    #[arg(long, value_name = "DIR", conflicts_with = "played")]
    recordings: Option<PathBuf>,
    /// Instead of reference episodes: E fresh episodes of the study agent, episode e
    /// played from seed `--agent-seed + e`.
    #[arg(long, value_name = "E")]
    played: Option<usize>,
    /// The first seed of the played episodes.
    #[arg(long, value_name = "S", default_value_t = 0, requires = "played")]
    agent_seed: u64,
    /// Steps of each played episode.
    #[arg(long, value_name = "N", default_value_t = EpisodeConfig::STUDY.steps, requires = "played")]
    steps: u32,
    /// Episodes (or trajectories) each person watches: person i watches list entries
    /// i, i+1, ... (cyclic) [default: 3 episodes, or 7 trajectories, as in the study].
    #[arg(long, value_name = "K")]
    per_person: Option<usize>,
    /// Seed of the population the persons are drawn from.
    #[arg(long, value_name = "S")]
    seed: u64,
    /// easy, paper-like, or null (gestures independent of events).
    #[arg(long, value_name = "D", default_value = "paper-like")]
    difficulty: Difficulty,
    /// The pace the episodes are shown at.
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    steps_per_second: f64,
    /// The sessions folder to write (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What a simulated cohort watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum CohortTask {
    Robotaxi,
    Sorting,
}

/// Generates a simulated cohort as ordinary sessions.
pub fn cohort(args: &CohortArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.subjects > 0, "--subjects must be at least 1");
    anyhow::ensure!(args.per_person != Some(0), "--per-person must be at least 1");
    let population = Population::new(args.seed, args.difficulty);
    let written = match args.task {
        CohortTask::Robotaxi => robotaxi_cohort(args, population)?,
        CohortTask::Sorting => robot_cohort(args, population)?,
    };
    say(&format!(
        "wrote {} of {} (population seed {}, {}) into {}",
        counted(written.len(), "SIMULATED session", "SIMULATED sessions"),
        counted(args.subjects, "person", "persons"),
        args.seed,
        args.difficulty,
        args.out.display()
    ));
    Ok(ExitCode::SUCCESS)
}

fn robotaxi_cohort(args: &CohortArgs, population: Population) -> Result<Vec<PathBuf>> {
    anyhow::ensure!(args.trajectories.is_none(), "--trajectories needs --task sorting");
    let episodes = match args.played {
        Some(0) => bail!("--played must be at least 1"),
        Some(count) => EpisodeChoice::Played { count, seed: args.agent_seed, steps: args.steps },
        None => {
            let numbers = if args.episodes.is_empty() {
                PAPER_EPISODES.to_vec()
            } else {
                args.episodes.clone()
            };
            if let Some(recordings) = &args.recordings {
                EpisodeChoice::Recorded { numbers, recordings: recordings.clone() }
            } else {
                if let Some(n) = numbers.iter().find(|&&n| n as usize >= STUDY_EPISODES) {
                    bail!(
                        "episode {n} is not one of the study's {STUDY_EPISODES} (0 to {})",
                        STUDY_EPISODES - 1
                    );
                }
                EpisodeChoice::Study { numbers }
            }
        }
    };
    let spec = CohortSpec {
        subjects: args.subjects,
        episodes,
        per_person: args.per_person.unwrap_or(EPISODES_PER_PERSON),
        population,
        steps_per_second: args.steps_per_second,
    };
    generate(&spec, &args.out)
        .with_context(|| format!("generating the cohort into {}", args.out.display()))
}

fn robot_cohort(args: &CohortArgs, population: Population) -> Result<Vec<PathBuf>> {
    anyhow::ensure!(
        args.played.is_none() && args.episodes.is_empty(),
        "--task sorting shows trajectories (--trajectories DIR), not Robotaxi episodes"
    );
    let (trajectories, table) = match &args.trajectories {
        Some(dir) => trajectory_folder(dir)?,
        None => (crate::sorting::builtin::builtin_named()?, Table::standard()),
    };
    let spec = RobotCohortSpec {
        subjects: args.subjects,
        trajectories,
        table,
        per_person: args.per_person.unwrap_or(TRAJECTORIES_PER_PERSON),
        population,
        tail_s: DEFAULT_TAIL.as_secs_f64(),
    };
    generate_robot(&spec, &args.out)
        .with_context(|| format!("generating the robot cohort into {}", args.out.display()))
}

/// Every trajectory file (`*.csv`) of `dir`, in name order, checked against the folder's
/// `table.json`.
fn trajectory_folder(dir: &Path) -> Result<(Vec<(Trajectory, String)>, Table)> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| path.extension().is_some_and(|ext| ext == "csv"))
        .collect();
    files.sort();
    anyhow::ensure!(!files.is_empty(), "{} holds no trajectory files (*.csv)", dir.display());
    let mut table = None;
    let mut trajectories = Vec::new();
    for file in files {
        let (trajectory, checked) = super::sorting::load_checked(&file, None)?;
        table = Some(checked);
        trajectories.push((trajectory, file.display().to_string()));
    }
    Ok((trajectories, table.context("no table")?))
}
