//! `empathic live`: the belief-driven agent learning online from a person's reactions
//! (OpenFace followed or on standard input, or the simulated observer), recorded as a
//! session whose timeline carries the belief and its entropy at every step.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, FromArgMatches};

use super::ThemeArgs;
use super::mapping::open_checkpoint;
use super::robotaxi::parse_pace;
use super::say;
use super::session::{
    RecordReactions, announce, check_recording, end_reason, note_other_faces, reaction_plan,
    run_headless,
};
use crate::app::learning::{LearningFinished, LearningSession, LearningSetup};
use crate::app::live::{DEFAULT_TAIL, session_base};
use crate::app::live_view::{LiveStage, LiveState};
use crate::app::view::ViewId;
use crate::inference::UpdateRule;
use crate::mapping::checkpoint::BUNDLED_PATH;
use crate::online::Learner;
use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::robotaxi::{EpisodeConfig, RewardMapping};
use crate::session::name;
use crate::terminal::Signals;

/// Arguments of `empathic live`.
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// The participant's id (letters, digits, `-`, `_`, `.`).
    #[arg(long, value_name = "ID")]
    participant: String,
    /// The sessions folder to record into (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The reaction mapping: a native checkpoint (`.safetensors` with its `.json`
    /// sidecar) or the reference's PyTorch `.pth` file [default: the checkpoint bundled
    /// with empathic, trained on the bundled simulated cohort].
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Pool every S OpenFace rows [default: the checkpoint's, 1 for the reference's].
    #[arg(long, value_name = "S")]
    stride: Option<usize>,
    /// Tempering exponent of the belief update: P(m) ∝ P(m) · P(m(q) | x)^beta.
    #[arg(long, value_name = "B", default_value_t = 1.0)]
    beta: f64,
    /// Share of the agent's choices that sample a ranking from the belief (the rest
    /// follow the most probable one); the reference sampled 80%.
    #[arg(long, value_name = "P", default_value_t = REFERENCE_SAMPLE_SHARE)]
    sample_share: f64,
    /// The episode's fields: those of `robotaxi run --seed S`'s first episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Steps of the episode.
    #[arg(long, value_name = "N", default_value_t = EpisodeConfig::STUDY.steps,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    steps: u32,
    /// Steps per second (the study showed about 1.2).
    #[arg(long, value_name = "R", default_value_t = STUDY_STEPS_PER_SECOND, value_parser = parse_pace)]
    pace: f64,
    /// Seconds reactions are still taken after the last step (late windows complete).
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_TAIL.as_secs_f64())]
    tail: f64,
    /// The session's name [default: <participant>-online-seed<S>]; `-2`, ... when taken.
    #[arg(long)]
    name: Option<String>,
    /// The study condition.
    #[arg(long, default_value = "online")]
    condition: String,
    /// Free-text notes stored with the session.
    #[arg(long, default_value = "")]
    notes: String,
    /// No terminal view: progress lines on standard output (for scripts and tests).
    #[arg(long)]
    headless: bool,
    #[command(flatten)]
    reactions: RecordReactions,
}

/// Where the application's Live view records when it was opened without `live`.
pub const APP_SESSIONS: &str = "sessions-recorded";
/// The participant the application's Live and Practice views record as.
pub const APP_PARTICIPANT: &str = "app";

/// Runs one online-learning episode (in the application's Live view, or headless) and
/// says what was saved.
pub fn run(args: &LiveArgs, theme: &ThemeArgs) -> Result<ExitCode> {
    check_recording(args.tail, &args.reactions, args.headless)?;
    name::check("participant", &args.participant).context("--participant")?;
    session_base(args.name.as_deref(), &args.participant, "online").context("--name")?;
    let (setup, origin) = setup(args)?;
    say(&format!("mapping: {origin}; belief update: {}", setup.learner.belief().rule()));
    if !args.headless {
        let live = LiveState::starting_at_once(setup);
        let app = super::app::start_with(live, super::app::bundled_practice()?)?;
        let (app, ending) = super::app::open(app, ViewId::Live, theme)?;
        if let LiveStage::Failed(problem) = app.views.live.stage() {
            bail!("{problem}");
        }
        return Ok(ending.exit_code());
    }
    // Watched before the session starts, so no signal is missed.
    let signals = Signals::watch().context("installing the signal handlers")?;
    let start = Instant::now();
    let mut live = LearningSession::start(setup, start)
        .with_context(|| format!("starting a session in {}", args.out.display()))?;
    announce(&live);
    let ending = run_headless(&mut live, start, &signals);
    let reason = end_reason(&live, &Ok(ending));
    let finished = live.finish(reason)?;
    note_other_faces(finished.faces_note.as_deref());
    say(&saved_line(&finished));
    Ok(ending.exit_code())
}

/// What the application's Live view starts with Enter: `empathic live`'s defaults
/// (the bundled checkpoint, the simulated observer) into [`APP_SESSIONS`].
pub fn app_setup() -> Result<LearningSetup> {
    let command = LiveArgs::augment_args(clap::Command::new("live"));
    let matches = command.try_get_matches_from([
        "live",
        "--participant",
        APP_PARTICIPANT,
        "--out",
        APP_SESSIONS,
    ])?;
    Ok(setup(&LiveArgs::from_arg_matches(&matches)?)?.0)
}

/// The session `args` describe, its mapping loaded and checked; and where the mapping
/// came from (its checkpoint's origin).
fn setup(args: &LiveArgs) -> Result<(LearningSetup, String)> {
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
        reactions: reaction_plan(&args.reactions),
        learner,
        model,
        sample_share: args.sample_share,
        tail: Duration::from_secs_f64(args.tail),
    };
    Ok((setup, checkpoint.meta.origin))
}

/// Finalises the Live view's session still running when the application closed (or
/// says where the one it finished was saved); `ended` is how the application ended.
pub fn finish_on_exit(live: &mut LiveState, ended: &std::io::Result<crate::terminal::Ending>) {
    if let Some(session) = live.take_session() {
        let reason = end_reason(&session, ended);
        let finished = session.finish(reason);
        match &finished {
            Ok(finished) => {
                note_other_faces(finished.faces_note.as_deref());
                say(&saved_line(finished));
            }
            Err(error) => say(&format!("the live session was not finalised: {error}")),
        }
        live.finished(finished.map_err(|error| crate::report::one_line(&error)));
    } else if let Some(finished) = live.saved() {
        say(&saved_line(finished));
    }
}

fn saved_line(finished: &LearningFinished) -> String {
    let belief: Vec<String> = finished.final_belief.iter().map(|p| format!("{p:.3}")).collect();
    format!(
        "saved {}; belief after the tail [{}] over rankings {}",
        finished.summary(),
        belief.join(", "),
        rankings(),
    )
}

/// The rankings' values in order, e.g. `0 = (+6, -1, -5)` for (passenger, roadblock,
/// parked car).
fn rankings() -> String {
    let names: Vec<String> = RewardMapping::RANKINGS
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let [p, r, c] = crate::robotaxi::ObjectKind::ALL.map(|k| m.value(k));
            format!("{i} = ({p:+}, {r:+}, {c:+})")
        })
        .collect();
    format!("{} (passenger, roadblock, parked car)", names.join("; "))
}
