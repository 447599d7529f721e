//! `empathic robotaxi`: verify recordings, play agents headless, replay episodes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;

use super::args::{AgentChoice, PRINTED_FRAME_SIZE, ViewArgs, parse_size};
use super::console::{say, show, write_new_file};
use super::numbers;
use super::setup::{DriveArgs, practice_setup};
use crate::app::action::Action;
use crate::app::practice::{PracticeStage, PracticeState};
use crate::app::replay::ReplayState;
use crate::app::view::View as _;
use crate::app::view_id::ViewId;
use crate::report::counted;
use crate::robotaxi::episode::{self, Summary};
use crate::robotaxi::study_agent::{
    NoPolicy, Reproduction, STUDY_EPISODES, StudyAgentCheck, study_episodes,
};
use crate::robotaxi::verify::{self, Report};
use crate::robotaxi::{
    Agent, Env, EpisodeConfig, MixedAgent, ObjectKind, PseudoOptimalAgent, RandomAgent, Recording,
    RewardConfig,
};
use crate::session::{Session, export};
use crate::ui::replay::ReplayView;

#[derive(Debug, Args)]
pub struct RobotaxiArgs {
    #[command(subcommand)]
    command: RobotaxiCommand,
}

#[derive(Debug, Subcommand)]
enum RobotaxiCommand {
    /// Check every transition of recorded episodes against the environment's rules.
    #[command(
        after_help = "Examples:\n  # Check recorded episodes, and that the study agent could have made their moves.\n  empathic robotaxi verify --agent mixed episode_0.record episode_1.record"
    )]
    Verify(VerifyArgs),
    /// Play agents headless and summarise (optionally export legacy recordings).
    #[command(
        after_help = "Examples:\n  # The authors' study run, exported as .record files.\n  empathic robotaxi run --agent mixed --study --export-record episodes\n  # 100 random episodes, summarised as JSON.\n  empathic robotaxi run --agent random --episodes 100 --json"
    )]
    Run(RunArgs),
    /// Replay an episode in the terminal.
    #[command(
        after_help = "Examples:\n  # Replay an episode in the terminal.\n  empathic robotaxi replay episodes/episode_2.record\n  # Print step 13 as text.\n  empathic robotaxi replay episodes/episode_2.record --render-step 13"
    )]
    Replay(ReplayArgs),
    /// Drive the bus yourself with the arrow keys (the study's practice episode).
    #[command(
        after_help = "Examples:\n  # Drive the practice episode, recorded with the SIMULATED observer.\n  empathic robotaxi drive --participant p01 --out lab"
    )]
    Drive(DriveArgs),
}

#[derive(Debug, Args)]
struct VerifyArgs {
    /// Legacy `.record` files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The reward table, e.g. `passenger=6,roadblock=-1,parked-car=-5` (or `study`,
    /// `pilot`); types not given are read from each file: what the steps entering
    /// them pay.
    #[arg(long, value_name = "TABLE", value_parser = parse_rewards)]
    rewards: Option<RewardOverride>,
    /// Also feed the files, in the order given, to one study agent (its planners
    /// persisting from file to file) and count the recorded moves that the policy named
    /// by each step's `Agent:` reproduces.
    #[arg(long, value_enum)]
    agent: Option<CheckedAgent>,
    /// Standard output as JSON instead of text: one object per file, then the total.
    #[arg(long)]
    json: bool,
}

/// An agent whose recorded moves `verify` can check.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum CheckedAgent {
    /// The study agent, as it ran.
    Mixed,
}

/// Rewards given on the command line, per type ([`ObjectKind::index`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RewardOverride([Option<i32>; 3]);

fn parse_rewards(text: &str) -> Result<RewardOverride, String> {
    let whole = |r: RewardConfig| RewardOverride(ObjectKind::ALL.map(|k| Some(r.reward(k))));
    match text {
        "study" => return Ok(whole(RewardConfig::STUDY)),
        "pilot" => return Ok(whole(RewardConfig::PILOT)),
        _ => {}
    }
    let mut table = [None; 3];
    for entry in text.split(',') {
        let expected = "TYPE=VALUE with TYPE passenger, roadblock or parked-car, e.g. passenger=6";
        let (name, value) =
            entry.split_once('=').ok_or_else(|| format!("{entry:?} is not {expected}"))?;
        let kind = ObjectKind::ALL
            .into_iter()
            .find(|k| k.name().replace(' ', "-") == name.trim())
            .ok_or_else(|| format!("{name:?} is not an object type; expected {expected}"))?;
        let value = value
            .trim()
            .parse()
            .map_err(|_| format!("{value:?} for {name} is not a whole number"))?;
        table[kind.index()] = Some(value);
    }
    Ok(RewardOverride(table))
}

/// The reward table used for a file and where each value came from.
#[derive(Debug, Clone, Serialize)]
struct RewardsUsed {
    passenger: i32,
    roadblock: i32,
    parked_car: i32,
    /// Per type: `option`, `file line N`, or `study value (never entered)`.
    source: [String; 3],
}

impl RewardsUsed {
    fn new(recording: &Recording, given: Option<RewardOverride>) -> Self {
        let read = recording.rewards_read();
        let given = given.map_or([None; 3], |g| g.0);
        let value = |kind: ObjectKind| given[kind.index()].unwrap_or(read.rewards.reward(kind));
        let source =
            ObjectKind::ALL.map(|kind| match (given[kind.index()], read.read_at[kind.index()]) {
                (Some(_), _) => "option".to_owned(),
                (None, Some(line)) => format!("file line {line}"),
                (None, None) => "study value (never entered)".to_owned(),
            });
        Self {
            passenger: value(ObjectKind::Passenger),
            roadblock: value(ObjectKind::Roadblock),
            parked_car: value(ObjectKind::ParkedCar),
            source,
        }
    }

    fn config(&self) -> RewardConfig {
        RewardConfig {
            passenger: self.passenger,
            roadblock: self.roadblock,
            parked_car: self.parked_car,
        }
    }

    /// `passenger +6 (file line 120), roadblock -1 (option), ...`.
    fn describe(&self) -> String {
        let rewards = self.config();
        ObjectKind::ALL
            .map(|kind| {
                format!("{kind} {:+} ({})", rewards.reward(kind), self.source[kind.index()])
            })
            .join(", ")
    }
}

#[derive(Debug, Args)]
struct EpisodeSource {
    /// Who drives.
    #[arg(long, value_enum, default_value_t = AgentChoice::Mixed)]
    agent: AgentChoice,
    /// The random seed: the same seed gives the same episodes.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// The pilot's settings (400 steps, +2 per passenger) instead of the study's.
    #[arg(long)]
    pilot: bool,
}

#[derive(Debug, Args)]
struct RunArgs {
    #[command(flatten)]
    source: EpisodeSource,
    /// How many episodes one agent plays, in a row [default: 1, or 50 with --study].
    #[arg(long, value_parser = numbers::count(1_u32, 10_000))]
    episodes: Option<u32>,
    /// The authors' study run, draw for draw from their seed: its first 50 episodes are
    /// the study's recordings (with --export-record: `episode_<i>.record`).
    #[arg(long, conflicts_with_all = ["seed", "pilot"])]
    study: bool,
    /// Write each episode as `<agent>-seed<S>-<i>.record` into this folder.
    #[arg(long, value_name = "DIR")]
    export_record: Option<PathBuf>,
    /// Standard output as JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// A legacy `.record` file or a Robotaxi session folder; without one, an agent
    /// plays a fresh episode.
    file: Option<PathBuf>,
    #[command(flatten)]
    source: EpisodeSource,
    /// Print the frame at this step as text instead of opening the terminal view.
    #[arg(long, value_name = "STEP", value_parser = numbers::count(0_usize, 10_000))]
    render_step: Option<usize>,
    /// Size of the printed frame.
    #[arg(long, value_name = "WxH", default_value = PRINTED_FRAME_SIZE, value_parser = parse_size)]
    size: (u16, u16),
}

pub fn run(args: RobotaxiArgs) -> Result<ExitCode> {
    match args.command {
        RobotaxiCommand::Verify(args) => verify_files(&args),
        RobotaxiCommand::Run(args) => run_episodes(&args),
        RobotaxiCommand::Replay(args) => replay(&args),
        RobotaxiCommand::Drive(args) => drive(&args),
    }
}

#[derive(Serialize)]
struct FileReport<'a> {
    file: &'a Path,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    transitions: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    rewards: Option<&'a RewardsUsed>,
    violations: &'a [verify::Violation],
    #[serde(skip_serializing_if = "Option::is_none")]
    agent: Option<Result<&'a Reproduction, String>>,
}

/// Misses shown per file.
const MISSES_SHOWN: usize = 5;

fn verify_files(args: &VerifyArgs) -> Result<ExitCode> {
    let (mut transitions, mut violations, mut unreadable) = (0, 0, 0);
    let (mut moves, mut reproduced) = (0, 0);
    let mut study_agent = args.agent.map(|CheckedAgent::Mixed| StudyAgentCheck::new());
    for path in &args.files {
        let (report, rewards, agent, error) = match Recording::read(path) {
            Ok(recording) => {
                let rewards = RewardsUsed::new(&recording, args.rewards);
                let config =
                    EpisodeConfig { steps: recording.step_limit, rewards: rewards.config() };
                let agent = study_agent.as_mut().map(|check| check.check(&recording));
                (verify::verify(&recording, config), Some(rewards), agent, None)
            }
            Err(e) => (Report::default(), None, None, Some(e.to_string())),
        };
        transitions += report.transitions;
        violations += report.violations.len();
        unreadable += usize::from(error.is_some());
        if let Some(Ok(agent)) = &agent {
            moves += agent.moves;
            reproduced += agent.reproduced;
        }
        // A file the agent cannot follow counts all its moves as not reproduced.
        if let Some(Err(_)) = &agent {
            moves += report.transitions;
        }
        let agent = agent.map(|result| {
            result.map(|r| Reproduction {
                misses: r.misses.into_iter().take(MISSES_SHOWN).collect(),
                ..r
            })
        });
        if args.json {
            let line = FileReport {
                file: path,
                error,
                transitions: report.transitions,
                rewards: rewards.as_ref(),
                violations: &report.violations,
                agent: agent.as_ref().map(|r| r.as_ref().map_err(ToString::to_string)),
            };
            say(&serde_json::to_string(&line)?);
        } else {
            show(&verify_text(path, &report, rewards.as_ref(), agent.as_ref(), error.as_deref()));
        }
    }
    let files = args.files.len();
    let agent_total = study_agent.is_some().then_some(AgentTotal { moves, reproduced });
    if args.json {
        let total = serde_json::json!({"total": {"files": files, "unreadable": unreadable, "transitions": transitions, "violations": violations, "agent": agent_total}});
        say(&total.to_string());
    } else {
        say(&format!(
            "total: {files} files, {transitions} transitions, {violations} violations, {unreadable} unreadable"
        ));
        if let Some(AgentTotal { moves, reproduced }) = agent_total {
            say(&format!("study agent: reproduced {reproduced} of {moves} recorded moves"));
        }
    }
    let missed = moves - reproduced;
    Ok(if violations + unreadable + missed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

#[derive(Serialize)]
struct AgentTotal {
    moves: usize,
    reproduced: usize,
}

fn verify_text(
    path: &Path,
    report: &Report,
    rewards: Option<&RewardsUsed>,
    agent: Option<&Result<Reproduction, NoPolicy>>,
    error: Option<&str>,
) -> String {
    let mut out = String::new();
    if let Some(error) = error {
        let _ = writeln!(out, "{}: unreadable: {error}", path.display());
        return out;
    }
    let _ = writeln!(
        out,
        "{}: {} transitions, {} violations",
        path.display(),
        report.transitions,
        report.violations.len()
    );
    if let Some(rewards) = rewards {
        let _ = writeln!(out, "  rewards: {}", rewards.describe());
    }
    for violation in &report.violations {
        let _ = writeln!(out, "  {violation}");
    }
    match agent {
        Some(Ok(agent)) => {
            let _ = writeln!(
                out,
                "  study agent: reproduced {} of {} moves",
                agent.reproduced, agent.moves
            );
            for miss in &agent.misses {
                let [keep, left, right] = miss.q;
                let _ = writeln!(
                    out,
                    "  step {} (line {}): policy {} chose {:?} (Q keep {keep:.3}, left {left:.3}, right {right:.3}), the recording moved as {:?}",
                    miss.step, miss.line, miss.policy, miss.chosen, miss.recorded
                );
            }
        }
        Some(Err(e)) => {
            let _ = writeln!(out, "  study agent: cannot follow this file: {e}");
        }
        None => {}
    }
    out
}

fn config_for(source: &EpisodeSource) -> EpisodeConfig {
    if source.pilot { EpisodeConfig::PILOT } else { EpisodeConfig::STUDY }
}

fn agent_for(choice: AgentChoice, rng: rand_chacha::ChaCha8Rng) -> Box<dyn Agent> {
    match choice {
        AgentChoice::Mixed => Box::new(MixedAgent::new(rng)),
        AgentChoice::Passenger => Box::new(PseudoOptimalAgent::new(0)),
        AgentChoice::Roadblock => Box::new(PseudoOptimalAgent::new(1)),
        AgentChoice::ParkedCar => Box::new(PseudoOptimalAgent::new(2)),
        AgentChoice::Random => Box::new(RandomAgent::new(rng)),
    }
}

fn play_one(source: &EpisodeSource, index: u64) -> Recording {
    let (env_rng, agent_rng) = episode::seeded_rngs(source.seed, index);
    let env = Env::new(config_for(source), env_rng);
    let agent = agent_for(source.agent, agent_rng);
    episode::play(env, agent)
}

/// `count` episodes played in a row by one agent: episode `i` on the environment stream
/// of index `i`, the agent drawing from the stream of episode 0 throughout.
fn play_run(source: &EpisodeSource, count: u32) -> Vec<Recording> {
    let (_, agent_rng) = episode::seeded_rngs(source.seed, 0);
    let mut agent = agent_for(source.agent, agent_rng);
    (0..u64::from(count))
        .map(|index| {
            let (env_rng, _) = episode::seeded_rngs(source.seed, index);
            episode::play(Env::new(config_for(source), env_rng), &mut agent)
        })
        .collect()
}

#[derive(Serialize)]
struct EpisodeLine {
    episode: u32,
    agent: AgentChoice,
    seed: u64,
    #[serde(flatten)]
    summary: Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    file: Option<PathBuf>,
}

fn run_episodes(args: &RunArgs) -> Result<ExitCode> {
    if let Some(dir) = &args.export_record {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    if args.study && args.source.agent != AgentChoice::Mixed {
        bail!("--study replays the study agent: use it with --agent mixed");
    }
    let rewards = config_for(&args.source).rewards;
    let recordings = if args.study {
        study_episodes(args.episodes.map_or(STUDY_EPISODES, |n| n as usize))
    } else {
        play_run(&args.source, args.episodes.unwrap_or(1))
    };
    let mut totals = Vec::new();
    let mut pickups = [0; 3];
    for (index, recording) in (0u32..).zip(recordings) {
        let summary = Summary::of(&recording, rewards);
        let file = match &args.export_record {
            Some(dir) => {
                let agent = args
                    .source
                    .agent
                    .to_possible_value()
                    .map_or_else(String::new, |v| v.get_name().to_owned());
                let name = if args.study {
                    format!("episode_{index}.record")
                } else {
                    format!("{agent}-seed{}-{index:03}.record", args.source.seed)
                };
                let path = dir.join(name);
                write_new_file(&path, recording.to_legacy_text().as_bytes())?;
                Some(path)
            }
            None => None,
        };
        totals.push(summary.total);
        for (sum, n) in pickups.iter_mut().zip(summary.pickups) {
            *sum += n;
        }
        let line = EpisodeLine {
            episode: index,
            agent: args.source.agent,
            seed: args.source.seed,
            summary,
            file,
        };
        if args.json {
            say(&serde_json::to_string(&line)?);
        } else {
            let [p, r, c] = line.summary.pickups;
            let written =
                line.file.as_ref().map_or_else(String::new, |f| format!("  -> {}", f.display()));
            say(&format!(
                "episode {index:>3}: return {:+4}  passengers {p:>2}  roadblocks {r:>2}  parked cars {c:>2}{written}",
                line.summary.total
            ));
        }
    }
    let mean = totals.iter().sum::<i64>() as f64 / totals.len().max(1) as f64;
    if args.json {
        say(
            &serde_json::json!({"episodes": totals.len(), "mean_return": mean, "pickups": pickups})
                .to_string(),
        );
    } else {
        say(&format!(
            "{}: mean return {mean:+.2}; pickups: {}",
            counted(totals.len(), "episode", "episodes"),
            pickups_text(pickups)
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// Opens the application on a replay, or prints one frame.
fn replay(args: &ReplayArgs) -> Result<ExitCode> {
    let theme = args.view.theme.load()?;
    let mut state = if let Some(path) = &args.file {
        if path.is_dir() {
            super::app::replay(path)?
        } else {
            let name = path
                .file_name()
                .map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
            ReplayState::recording(name, Recording::read(path)?)
        }
    } else {
        let agent = args
            .source
            .agent
            .to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_owned());
        let title = format!("{agent} agent, seed {}", args.source.seed);
        ReplayState::recording(title, play_one(&args.source, 0))
    };
    if let Some(step) = args.render_step {
        let (_, last) = state.position();
        if step > last {
            bail!("--render-step {step} is past the replay's last step {last}");
        }
        state.seek(step);
        let (width, height) = args.size;
        let focus = crate::app::focus::Focus::default();
        let view = ReplayView { snapshot: state.snapshot(), focus, theme: &theme };
        show(&crate::ui::render_to_text(view, width, height));
        return Ok(ExitCode::SUCCESS);
    }
    let _ = state.update(Action::TogglePlay);
    let mut app = super::app::start()?;
    app.views.replay = state;
    let (_, ending) = super::app::open(app, ViewId::Replay, &args.view)?;
    Ok(ending.exit_code())
}

/// Drives a practice episode in the application's Practice view, recorded as a
/// session from the first key; says what was saved.
fn drive(args: &DriveArgs) -> Result<ExitCode> {
    if let Some(path) = &args.export_record {
        if path.exists() {
            bail!("{} exists; recordings are never overwritten", path.display());
        }
    }
    let practice = PracticeState::new(practice_setup(args)?);
    let app = super::app::start_with(super::app::bundled_live()?, practice)?;
    let (app, ending) = super::app::open(app, ViewId::Practice, &args.view)?;
    // Printed with `say`: after a hangup there is no terminal to print to.
    let practice = &app.views.practice;
    for finished in practice.drives() {
        say(&format!(
            "drove {} of {} steps: return {:+}; {}",
            finished.summary.steps,
            args.config().steps,
            finished.summary.total,
            pickups_text(finished.summary.pickups)
        ));
    }
    if let PracticeStage::Failed(problem) = practice.stage() {
        bail!("{problem}");
    }
    match (practice.drives().last(), &args.export_record) {
        (None, _) => say("not driven: nothing was recorded"),
        (Some(last), Some(path)) => {
            let session = Session::open(&last.dir)?;
            write_new_file(path, export::record_text(&session).as_bytes())?;
            say(&format!("saved {} (from {})", path.display(), last.dir.display()));
        }
        (Some(_), None) => {}
    }
    Ok(ending.exit_code())
}

/// Passengers, roadblocks and parked cars picked up, each counted in the singular for one.
fn pickups_text([passengers, roadblocks, parked_cars]: [usize; 3]) -> String {
    [
        counted(passengers, "passenger", "passengers"),
        counted(roadblocks, "roadblock", "roadblocks"),
        counted(parked_cars, "parked car", "parked cars"),
    ]
    .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pickups_count_in_the_singular_for_one() {
        assert_eq!(pickups_text([1, 0, 2]), "1 passenger, 0 roadblocks, 2 parked cars");
        assert_eq!(pickups_text([3, 1, 1]), "3 passengers, 1 roadblock, 1 parked car");
    }
}
