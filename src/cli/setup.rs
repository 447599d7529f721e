//! The sessions `live` and `robotaxi drive` start, from their arguments: checked and
//! made into setups. With no argument given, they are what the application's Live and
//! Practice views start.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, FromArgMatches};

use super::args::{ViewArgs, parse_pace};
use super::checkpoints::open_checkpoint;
use super::lsl::{LslArgs, LslOpenFaceArgs};
use super::numbers;
use super::openface::OpenFaceArgs;
use super::recording::{RecordReactions, check_reactions, reaction_plan};
use crate::app::learning::LearningSetup;
use crate::app::recording::{DEFAULT_TAIL, RecordingSetup, session_base};
use crate::inference::UpdateRule;
use crate::mapping::checkpoint::BUNDLED_PATH;
use crate::online::Learner;
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;
use crate::robotaxi::episode::{self, STUDY_STEPS_PER_SECOND};
use crate::session::name;
use crate::session::plan::Feed;

/// Where the application's Live view records when it was opened without `live`.
pub const APP_SESSIONS: &str = "sessions-recorded";
/// The participant the application's Live and Practice views record as.
pub const APP_PARTICIPANT: &str = "app";

/// Arguments of `empathic live`.
#[derive(Debug, Args)]
pub struct LiveArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The participant's id (ASCII letters, digits, `-`, `_`, `.`).
    #[arg(long, value_name = "ID")]
    pub(super) participant: String,
    /// The sessions folder to record into (created if needed).
    #[arg(long, value_name = "DIR")]
    pub(super) out: PathBuf,
    /// The reaction mapping: a `train` output folder (its first final model), a native
    /// checkpoint (`.safetensors` with its `.json` sidecar) or the reference's PyTorch
    /// `.pth` file [default: the checkpoint bundled with empathic, trained on the bundled
    /// simulated cohort].
    #[arg(long, value_name = "RUN|FILE")]
    model: Option<PathBuf>,
    /// Pool every S OpenFace rows [default: the checkpoint's, 1 for the reference's].
    #[arg(long, value_name = "S", value_parser = numbers::count(1_usize, 1000))]
    stride: Option<usize>,
    /// Tempering exponent of the belief update: P(m) ∝ P(m) · P(m(q) | x)^beta.
    #[arg(long, value_name = "B", default_value_t = 1.0)]
    beta: f64,
    /// Share of the agent's choices that sample a ranking from the belief (the rest
    /// follow the most probable one); the reference sampled 80%.
    #[arg(long, value_name = "P", default_value_t = REFERENCE_SAMPLE_SHARE)]
    sample_share: f64,
    /// The episode's fields: those of `robotaxi run --seed S`'s first episode.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// Steps of the episode.
    #[arg(long, value_name = "N", default_value_t = EpisodeConfig::STUDY.steps,
          value_parser = numbers::count(1_u32, 10_000))]
    steps: u32,
    /// Steps per second (the study showed about 1.2).
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pace: f64,
    /// Seconds reactions are still taken after the last step (late windows complete).
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TAIL.as_secs_f64())]
    pub(super) tail: f64,
    /// The session's name [default: <participant>-online-seed<S>]; `-2`, ... when taken.
    #[arg(long)]
    pub(super) name: Option<String>,
    /// The study condition.
    #[arg(long, default_value = "online")]
    condition: String,
    /// Free-text notes stored with the session.
    #[arg(long, default_value = "")]
    notes: String,
    /// No terminal view: progress lines on standard output (for scripts and tests).
    #[arg(long)]
    pub(super) headless: bool,
    #[command(flatten)]
    pub(super) reactions: RecordReactions,
    #[command(flatten)]
    pub(super) lsl: LslArgs,
}

/// What the application's Live view starts with Enter: `empathic live`'s defaults
/// (the bundled checkpoint, the simulated observer unless OpenFace is `started` or
/// `lsl_openface` names an LSL stream) into [`APP_SESSIONS`], published as `lsl` asks.
pub(super) fn app_live_setup(
    started: &OpenFaceArgs,
    lsl_openface: &LslOpenFaceArgs,
    lsl: &LslArgs,
) -> Result<LearningSetup> {
    let command = LiveArgs::augment_args(clap::Command::new("live"));
    let matches = command.try_get_matches_from([
        "live",
        "--participant",
        APP_PARTICIPANT,
        "--out",
        APP_SESSIONS,
    ])?;
    let mut args = LiveArgs { lsl: lsl.clone(), ..LiveArgs::from_arg_matches(&matches)? };
    args.reactions.start_openface(started.clone());
    args.reactions.take_lsl_openface(lsl_openface.clone());
    Ok(live_setup(&args)?.0)
}

/// The session `args` describe, its mapping loaded and checked; and where the mapping
/// came from (its checkpoint's origin).
pub(super) fn live_setup(args: &LiveArgs) -> Result<(LearningSetup, String)> {
    let (checkpoint, stride) = open_checkpoint(args.model.as_deref(), args.stride)?;
    let model = args.model.as_ref().map_or_else(
        || format!("{BUNDLED_PATH} (bundled with empathic)"),
        |path| path.display().to_string(),
    );
    let rule = UpdateRule::tempered(args.beta).context("--beta")?;
    let learner =
        Learner::new(checkpoint.net()?, stride, rule).with_context(|| format!("using {model}"))?;
    let setup = LearningSetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: args.condition.clone(),
        notes: args.notes.clone(),
        seed: args.seed,
        config: EpisodeConfig { steps: args.steps, ..EpisodeConfig::STUDY },
        steps_per_second: args.pace,
        reactions: reaction_plan(&args.reactions)?,
        learner,
        model,
        sample_share: args.sample_share,
        tail: Duration::from_secs_f64(args.tail),
        outlets: args.lsl.open(&args.participant, true)?,
    };
    Ok((setup, checkpoint.meta.origin))
}

#[derive(Debug, Args)]
pub(super) struct DriveArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The random seed of the field: the same seed gives the same objects.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    seed: u64,
    /// Steps per second (the study played 1.2).
    #[arg(long, value_name = "R", default_value_t = episode::STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pace: f64,
    /// The pilot's settings (400 steps, +2 per passenger) instead of the study's.
    #[arg(long)]
    pilot: bool,
    /// The participant's id (ASCII letters, digits, `-`, `_`, `.`).
    #[arg(long, value_name = "ID", default_value = APP_PARTICIPANT)]
    participant: String,
    /// The sessions folder the drive is recorded into (created if needed).
    #[arg(long, value_name = "DIR", default_value = APP_SESSIONS)]
    out: PathBuf,
    /// The session's name [default: <participant>-practice-seed<S>]; `-2`, ... when taken.
    #[arg(long)]
    name: Option<String>,
    /// Seconds reactions are still recorded after the last step.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TAIL.as_secs_f64())]
    tail: f64,
    /// Also save the driven episode as a legacy `.record` file (never overwritten; the
    /// last drive, when the person drove again).
    #[arg(long, value_name = "FILE")]
    pub(super) export_record: Option<PathBuf>,
    #[command(flatten)]
    reactions: RecordReactions,
}

impl DriveArgs {
    pub(super) fn config(&self) -> EpisodeConfig {
        if self.pilot { EpisodeConfig::PILOT } else { EpisodeConfig::STUDY }
    }
}

/// The practice session `args` describe, checked.
pub(super) fn practice_setup(args: &DriveArgs) -> Result<RecordingSetup> {
    check_reactions(args.tail, &args.reactions)?;
    name::check("participant", &args.participant).context("--participant")?;
    let episode = Feed::drive(args.seed, args.config());
    session_base(args.name.as_deref(), &args.participant, &episode.shown().id).context("--name")?;
    Ok(RecordingSetup {
        sessions_dir: args.out.clone(),
        name: args.name.clone(),
        participant: args.participant.clone(),
        condition: "practice".to_owned(),
        notes: String::new(),
        episode,
        steps_per_second: args.pace,
        reactions: reaction_plan(&args.reactions)?,
        tail: Duration::from_secs_f64(args.tail),
        outlets: None,
    })
}

/// What the application's Practice view records: `robotaxi drive`'s defaults, its
/// reactions from OpenFace when `started` names it, or from the LSL stream
/// `lsl_openface` names.
pub(super) fn app_practice_setup(
    started: &OpenFaceArgs,
    lsl_openface: &LslOpenFaceArgs,
) -> Result<RecordingSetup> {
    let command = DriveArgs::augment_args(clap::Command::new("drive"));
    let matches = command.try_get_matches_from(["drive"])?;
    let mut args = DriveArgs::from_arg_matches(&matches)?;
    args.reactions.start_openface(started.clone());
    args.reactions.take_lsl_openface(lsl_openface.clone());
    practice_setup(&args)
}
