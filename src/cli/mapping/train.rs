//! `empathic train`: a reaction mapping trained on sessions, headless, into one output
//! folder (see [`crate::mapping::run`] for its layout).

use std::collections::BTreeSet;
use std::io::{IsTerminal as _, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, LazyLock};
use std::time::Duration;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::app::jobs::training::{OutFolder, TrainPlan};
use crate::app::train::TrainState;
use crate::app::view_id::ViewId;
use crate::cli::console::LeftOut;
use crate::cli::numbers;
use crate::mapping::MappingError;
use crate::mapping::config::{Ablation, Target};
use crate::mapping::dataset::Cohort;
use crate::mapping::run::{
    Prepared, RunSettings, RunSpec, RunSummary, execute, fit_cohort, prepare,
};
use crate::mapping::train::{EpochLosses, JobId, Monitor, TrainEvent};
use crate::reactions::features::Stride;
use crate::robotaxi::statistics::{
    DEFAULT_HORIZON, DEFAULT_ROLLOUTS, RolloutSettings, TaskStatistic,
};
use crate::session::SessionSet;
use crate::session::format::ReactionRows;

/// Exit status of a run stopped by a signal (as a shell reports SIGINT).
const CANCELLED: u8 = 130;

/// Arguments of `empathic train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub(super) view: crate::cli::args::ViewArgs,
    /// Continue the Slurm run in RUN: merge the trials its array tasks saved and train
    /// the final models (what its final job runs; the other options come from the run).
    #[arg(long, value_name = "RUN", exclusive = true)]
    pub resume: Option<PathBuf>,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    #[command(flatten)]
    pub cluster: ClusterArgs,
}

/// Spreading a search over a Slurm cluster.
#[derive(Debug, Args)]
#[command(next_help_heading = "Cluster (Slurm)")]
pub struct ClusterArgs {
    /// Write the search as a Slurm job array (RUN/slurm/search.sbatch, one task per
    /// trial) and a final job that merges the trials and trains the final models,
    /// instead of training here.
    #[arg(long, requires = "search", conflicts_with = "view")]
    pub slurm: bool,
    /// Submit both jobs with sbatch and print their ids.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
    /// At most K array tasks running at once.
    #[arg(long, value_name = "K", default_value_t = 16, requires = "slurm",
          value_parser = numbers::count(1_usize, 10_000))]
    pub parallel: usize,
    /// The partition to submit to [default: the cluster's].
    #[arg(long, value_name = "NAME", requires = "slurm")]
    pub partition: Option<String>,
    /// Run search trial I alone and save it in RUN/trials/ (what array task I runs).
    #[arg(long, value_name = "I", requires = "search", conflicts_with_all = ["slurm", "view"],
          value_parser = numbers::count(0_usize, 9_999))]
    pub trial: Option<usize>,
}

/// Where results and progress go.
#[derive(Debug, Args)]
#[command(next_help_heading = "Output")]
pub struct OutputArgs {
    /// The output folder: created, or continued when it holds the same run; results
    /// are never overwritten.
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    pub out: Option<PathBuf>,
    /// Standard output as JSON instead of text: one line per event, the summary last.
    #[arg(long, conflicts_with = "view")]
    pub json: bool,
    /// Train in the application's Train view (loss curves as they come, `c` cancels);
    /// the reward target only.
    #[arg(long)]
    pub view: bool,
}

/// What the mapping learns from.
#[derive(Debug, Args)]
#[command(next_help_heading = "Data")]
pub struct DataArgs {
    /// Session folders or sessions folders (any number), grouped by participant.
    #[arg(long, value_name = "DIR", num_args = 1.., required_unless_present = "resume")]
    pub sessions: Vec<PathBuf>,
    /// Pool every S raw OpenFace rows into one model frame.
    #[arg(long, value_name = "S", default_value_t = Stride::DEFAULT.rows(),
          value_parser = numbers::count(1_usize, 1000))]
    pub stride: usize,
    /// What to predict: the reward class of each event (the paper's mapping), or a task
    /// statistic of every step (Appx. J, preliminary: the paper found them to overfit).
    #[arg(long, value_enum, default_value_t = TargetArg::Reward)]
    pub target: TargetArg,
    /// Monte Carlo rollouts per task-statistic value.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_ROLLOUTS,
          value_parser = numbers::count(1_usize, 10_000))]
    pub rollouts: usize,
    /// Steps per rollout (discount 0.95).
    #[arg(long, value_name = "STEPS", default_value_t = DEFAULT_HORIZON,
          value_parser = numbers::count(1_usize, 10_000))]
    pub horizon: usize,
    /// Train on aborted and never-finalised sessions too (each is flagged in `run.json`
    /// and the summary); by default only whole sessions are.
    #[arg(long)]
    pub include_aborted: bool,
    /// Which reaction rows to train on: `live`, as received during the session (what
    /// the agent saw), or `final`, OpenFace's own file after its -aus rewrite (AU values
    /// renormalised; sessions without one are left out). Recorded in `run.json`.
    #[arg(long, value_enum, default_value_t = ReactionsArg::Live)]
    pub reactions: ReactionsArg,
}

/// The `--reactions` choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReactionsArg {
    Live,
    Final,
}

impl From<ReactionsArg> for ReactionRows {
    fn from(arg: ReactionsArg) -> Self {
        match arg {
            ReactionsArg::Live => Self::Live,
            ReactionsArg::Final => Self::Final,
        }
    }
}

/// How models are chosen and trained.
#[derive(Debug, Args)]
#[command(next_help_heading = "Protocol")]
pub struct ProtocolArgs {
    /// Random search over N hyper-parameter sets (per-participant folds) before the
    /// final models; without it, the paper's best set.
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 10_000))]
    pub search: Option<usize>,
    /// Seed of the holdout, the splits, every initialisation, the search and the rollouts.
    #[arg(long, value_name = "S", default_value_t = 0, value_parser = numbers::seed)]
    pub seed: u64,
    /// Final models, each with its own test half and seed.
    #[arg(long, value_name = "R", default_value_t = 4, value_parser = numbers::count(1_usize, 100))]
    pub repetitions: usize,
    /// Most epochs per model [default: 100].
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 10_000))]
    pub epochs: Option<usize>,
    /// Stop after N epochs (1 or more) without a lower test loss, an option: the
    /// authors trained every epoch, as the default does.
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 10_000))]
    pub patience: Option<usize>,
    /// Train an ablation of Appx. F.3 of the paper's set (not with --search).
    #[arg(long, value_enum, conflicts_with = "search")]
    pub ablation: Option<AblationArg>,
}

/// The ablations of Appx. F.3 on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AblationArg {
    /// No auxiliary annotation loss (lambda2 = 0).
    NoAux,
    /// Facial action units only (no head motion).
    FauOnly,
    /// Head motion only (no facial action units).
    HeadOnly,
}

impl From<AblationArg> for Ablation {
    fn from(arg: AblationArg) -> Self {
        match arg {
            AblationArg::NoAux => Self::NoAuxiliaryLoss,
            AblationArg::FauOnly => Self::FauOnly,
            AblationArg::HeadOnly => Self::HeadOnly,
        }
    }
}

/// The targets on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TargetArg {
    /// Reward class of each non-zero reward (-5, -1, +6).
    Reward,
    /// Q*(s, a) of every step.
    QStar,
    /// Whether every step's action was optimal.
    Optimality,
    /// Q of the behaviour policy.
    QBehaviour,
    /// Advantage under the optimal policy.
    AdvantageStar,
    /// Advantage under the behaviour policy.
    AdvantageBehaviour,
    /// Q of the behaviour policy minus Q*.
    Surprise,
}

impl From<TargetArg> for Target {
    fn from(arg: TargetArg) -> Self {
        match arg {
            TargetArg::Reward => Self::Reward,
            TargetArg::QStar => Self::Statistic(TaskStatistic::QStar),
            TargetArg::Optimality => Self::Statistic(TaskStatistic::Optimality),
            TargetArg::QBehaviour => Self::Statistic(TaskStatistic::QBehaviour),
            TargetArg::AdvantageStar => Self::Statistic(TaskStatistic::AdvantageStar),
            TargetArg::AdvantageBehaviour => Self::Statistic(TaskStatistic::AdvantageBehaviour),
            TargetArg::Surprise => Self::Statistic(TaskStatistic::Surprise),
        }
    }
}

/// A run's cohort and identity, its output folder prepared.
pub(super) struct OpenRun {
    pub cohort: Cohort,
    pub spec: RunSpec,
    pub out: PathBuf,
    pub prepared: Prepared,
    /// Set by SIGINT, SIGTERM or SIGHUP: training stops at the next epoch.
    pub cancel: Arc<AtomicBool>,
}

impl OpenRun {
    pub fn open(args: &TrainArgs) -> anyhow::Result<Self> {
        let TrainArgs { data, protocol, output, .. } = args;
        let out = output.out.clone().context("--out DIR is needed")?;
        let target = Target::from(data.target);
        let settings = run_settings(protocol, target);
        let stride = Stride::new(data.stride)?;
        let rollouts =
            RolloutSettings { rollouts: data.rollouts, horizon: data.horizon, seed: protocol.seed };
        let (mut cohort, mut left_out) = load_cohort(data, stride, target, &rollouts)?;
        let mut notes = Vec::new();
        let fitted = fit_cohort(&mut cohort, &settings, &mut notes);
        left_out.extend(notes);
        if let Err(error) = fitted {
            let details = error.details();
            return Err(left_out.under(error, details));
        }
        let spec = RunSpec::new(&cohort, settings);
        // Registered only now: until here nothing is written, so a signal may simply end it.
        let cancel = Arc::new(AtomicBool::new(false));
        for signal in
            [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP]
        {
            signal_hook::flag::register(signal, Arc::clone(&cancel))
                .context("installing the signal handlers")?;
        }
        let prepared = prepare(&out, &spec)
            .with_context(|| format!("preparing the output folder {}", out.display()))?;
        left_out.say();
        let participants: BTreeSet<&String> = spec.episodes.iter().map(|k| &k.subject).collect();
        note(&format!(
            "training on {} of {}: {}",
            crate::report::counted(spec.episodes.len(), "session", "sessions"),
            crate::report::counted(participants.len(), "participant", "participants"),
            cohort.provenance.statement()
        ));
        Ok(Self { cohort, spec, out, prepared, cancel })
    }

    /// The search and the final models, continuing what the folder holds.
    pub fn train(&self, json: bool) -> anyhow::Result<ExitCode> {
        let out = &self.out;
        match &self.prepared {
            Prepared::Finished(summary) => {
                note(&format!("{} holds this run, finished already", out.display()));
                report(summary, out, json);
                return Ok(ExitCode::SUCCESS);
            }
            Prepared::Continued => note(&format!("continuing the run in {}", out.display())),
            Prepared::Fresh => {}
        }
        let progress = Progress::new(&self.spec, json);
        let sink = |event: TrainEvent| progress.event(&event);
        let monitor = Monitor::new(&sink, Some(&self.cancel));
        let outcome = execute(&self.cohort, &self.spec, out, &monitor);
        progress.finish();
        match outcome {
            Ok(summary) => {
                report(&summary, out, json);
                Ok(ExitCode::SUCCESS)
            }
            Err(MappingError::Cancelled) => Ok(cancelled(out)),
            Err(error) => Err(error).with_context(|| format!("training into {}", out.display())),
        }
    }
}

/// Says what a cancelled run kept; the exit status of a run stopped by a signal.
pub(super) fn cancelled(out: &std::path::Path) -> ExitCode {
    note(&format!(
        "cancelled: finished trials and models are saved in {}; run the same command again \
         to continue",
        out.display()
    ));
    ExitCode::from(CANCELLED)
}

/// Opens the application on the Train view, training the run at once.
pub(super) fn train_in_view(
    data: &DataArgs,
    settings: RunSettings,
    stride: Stride,
    out: PathBuf,
    view: &crate::cli::args::ViewArgs,
) -> anyhow::Result<ExitCode> {
    if settings.target != Target::Reward {
        bail!("--view trains the reward target only; leave out --view for task statistics");
    }
    if data.include_aborted {
        bail!("--view trains whole sessions only; leave out --view for --include-aborted");
    }
    if data.reactions != ReactionsArg::Live {
        bail!("--view trains on the live rows only; leave out --view for --reactions final");
    }
    let plan =
        TrainPlan { sessions: data.sessions.clone(), stride, settings, out: OutFolder::Given(out) };
    let mut app = crate::cli::app::start()?;
    let search_trials =
        plan.settings.search_trials.unwrap_or(crate::app::train::VIEW_SEARCH_TRIALS);
    app.views.train = TrainState::new(plan.clone(), search_trials);
    app.views.train.begin(plan);
    let (app, ending) = crate::cli::app::open(app, ViewId::Train, view)?;
    if let Some(dir) = app.views.train.finished_run() {
        note(&format!("saved in {}", dir.display()));
    }
    Ok(ending.exit_code())
}

pub(super) fn run_settings(protocol: &ProtocolArgs, target: Target) -> RunSettings {
    let paper = RunSettings::paper(target, protocol.seed);
    RunSettings {
        search_trials: protocol.search,
        repetitions: protocol.repetitions,
        max_epochs: protocol.epochs.unwrap_or(paper.max_epochs),
        patience: protocol.patience.or(paper.patience),
        ablation: protocol.ablation.map(Ablation::from),
        ..paper
    }
}

/// Reads the sessions and builds the cohort for `target`, with what was left out.
fn load_cohort(
    data: &DataArgs,
    stride: Stride,
    target: Target,
    rollouts: &RolloutSettings,
) -> anyhow::Result<(Cohort, LeftOut)> {
    let paths = &data.sessions;
    let mut set = SessionSet::open(paths).context("reading the sessions")?;
    if set.sessions.is_empty() && set.unusable.is_empty() {
        let given: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        bail!(
            "no sessions found in {} (a session is a folder holding session.json; a sessions \
             folder holds such folders)",
            given.join(", ")
        );
    }
    set.include_incomplete = data.include_aborted;
    set.use_reactions(data.reactions.into());
    let (cohort, skipped) = if target.statistic().is_some() {
        let spinner = spinner(&format!(
            "task statistics: {} rollouts of {} steps per value",
            rollouts.rollouts, rollouts.horizon
        ));
        let built = set.statistics_cohort(stride, target, rollouts);
        spinner.finish_and_clear();
        built
    } else {
        set.mapping_cohort(stride)
    };
    if cohort.episodes.is_empty() {
        // The error first, then each session with why: the one line that matters is not
        // buried under a hundred others.
        bail!(
            "no session is usable for training ({} left out, each below with why):\n  {}",
            skipped.len(),
            skipped.join("\n  ")
        );
    }
    let mut left_out = LeftOut::new(skipped.iter().map(|r| format!("left out: {r}")).collect());
    left_out.extend(cohort.provenance.sources.iter().filter_map(|source| {
        let reason = source.incomplete.as_ref()?;
        Some(format!("included (--include-aborted): session {}: {reason}", source.session))
    }));
    Ok((cohort, left_out))
}

/// A message for the person running the command (standard error).
pub(super) fn note(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{text}");
}

fn spinner(message: &str) -> ProgressBar {
    let spinner = ProgressBar::with_draw_target(None, draw_target());
    spinner.set_message(message.to_owned());
    spinner.enable_steady_tick(Duration::from_millis(120));
    spinner
}

/// A bar on standard error when it is a terminal, nothing otherwise.
fn draw_target() -> ProgressDrawTarget {
    if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    }
}

static BAR_STYLE: LazyLock<ProgressStyle> = LazyLock::new(|| {
    ProgressStyle::with_template(
        "[{elapsed_precise}] {bar:30} {pos}/{len} epochs (eta {eta}) {msg}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
});

/// Where the events go: a progress bar of epochs, a line per finished model, and with
/// `--json` every event as a JSON line on standard output.
struct Progress {
    bar: ProgressBar,
    json: bool,
    max_epochs: u64,
    /// Subjects: a search trial trains one model per subject.
    folds: u64,
    /// The last epoch seen of each model still training.
    running: Mutex<Vec<(JobId, usize)>>,
}

impl Progress {
    fn new(spec: &RunSpec, json: bool) -> Self {
        let max_epochs = spec.settings.max_epochs as u64;
        let mut subjects: Vec<&str> = spec.episodes.iter().map(|k| k.subject.as_str()).collect();
        subjects.dedup();
        let folds = subjects.len() as u64;
        let models = spec.settings.search_trials.unwrap_or(0) as u64 * folds
            + spec.settings.repetitions as u64;
        let bar = ProgressBar::with_draw_target(Some(models * max_epochs), draw_target());
        bar.set_style(BAR_STYLE.clone());
        Self { bar, json, max_epochs, folds, running: Mutex::new(Vec::new()) }
    }

    fn event(&self, event: &TrainEvent) {
        if self.json {
            if let Ok(line) = serde_json::to_string(event) {
                let mut out = std::io::stdout().lock();
                let _ = writeln!(out, "{line}");
                let _ = out.flush();
            }
        }
        match event {
            TrainEvent::Epoch { job, losses, .. } => {
                self.bar.inc(u64::from(losses.train.is_some()));
                self.bar.set_message(format!(
                    "{} epoch {}: {}",
                    job_name(job),
                    losses.epoch,
                    losses_text(job, losses)
                ));
                if let Ok(mut running) = self.running.lock() {
                    match running.iter_mut().find(|(j, _)| j == job) {
                        Some(entry) => entry.1 = losses.epoch,
                        None => running.push((job.clone(), losses.epoch)),
                    }
                }
            }
            TrainEvent::ModelDone { job, best, baseline, .. } => {
                let last = self.running.lock().ok().and_then(|mut running| {
                    let at = running.iter().position(|(j, _)| j == job)?;
                    Some(running.swap_remove(at).1)
                });
                self.bar.inc(self.max_epochs.saturating_sub(last.unwrap_or(0) as u64));
                let baseline =
                    baseline.map_or_else(String::new, |b| format!(" (label baseline {b:.4})"));
                self.line(&format!(
                    "{}: kept epoch {}: {}{baseline}",
                    job_name(job),
                    best.epoch,
                    losses_text(job, best)
                ));
            }
            TrainEvent::TrialDone(trial) => self.line(&format!(
                "trial {}: mean validation {:.4}",
                trial.trial, trial.mean_validation
            )),
            TrainEvent::Resumed { done } => {
                self.bar.inc(done.len() as u64 * self.folds * self.max_epochs);
                self.line(&format!("search trials already done: {done:?}"));
            }
            TrainEvent::RepetitionsResumed { done } => {
                self.bar.inc(done.len() as u64 * self.max_epochs);
                self.line(&format!("final models already saved: {done:?}"));
            }
        }
    }

    /// A line above the bar, or on standard error when there is no bar.
    fn line(&self, text: &str) {
        if self.bar.is_hidden() {
            note(text);
        } else {
            self.bar.println(text);
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn job_name(job: &JobId) -> String {
    match (job.trial, &job.fold, job.repetition) {
        (Some(trial), Some(fold), _) => format!("trial {trial} fold {fold}"),
        (Some(trial), None, _) => format!("trial {trial}"),
        (None, _, Some(repetition)) => format!("final model {repetition}"),
        _ => "model".to_owned(),
    }
}

/// An epoch's losses; a final model's validation set is the holdout.
fn losses_text(job: &JobId, losses: &EpochLosses) -> String {
    let set = if job.repetition.is_some() { "holdout" } else { "validation" };
    let validation = losses.validation.map_or_else(String::new, |v| format!(" {set} {v:.4}"));
    let train = losses.train.map_or_else(|| "untrained".to_owned(), |t| format!("train {t:.4}"));
    let test = losses.test.map_or_else(String::new, |t| format!(" test {t:.4}"));
    format!("{train}{test}{validation}")
}

/// Prints the summary: JSON with `--json`, readable lines otherwise.
fn report(summary: &RunSummary, out: &std::path::Path, json: bool) {
    let mut stdout = std::io::stdout().lock();
    if json {
        let line = serde_json::json!({ "event": "summary", "summary": summary });
        let _ = writeln!(stdout, "{line}");
        return;
    }
    let _ = writeln!(stdout, "{}", summary_text(summary, out));
}

/// The summary as text.
fn summary_text(summary: &RunSummary, out: &std::path::Path) -> String {
    let number = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4}"));
    let mut lines = vec![format!("data: {}", summary.data_statement)];
    if !summary.loss_statement.is_empty() {
        lines.push(format!("loss trained: {}", summary.loss_statement));
    }
    lines.extend(summary.warnings.iter().map(|warning| format!("warning: {warning}")));
    lines.push(format!("target: {} ({}, lower is better)", summary.target.name(), summary.score));
    lines.push(format!("training: {}", summary.hyper_params.training_statement()));
    lines.push(format!("inputs and loss: {}", summary.hyper_params.ablation()));
    if let Some(search) = &summary.search {
        lines.push(format!(
            "search: {} trials; best trial {}: mean validation {:.4} (label baseline {})",
            search.trials,
            search.best_trial,
            search.best_mean_validation,
            number(search.best_mean_baseline)
        ));
    }
    lines.push(
        "final models (holdout kept out; epoch chosen on the test half of an episode per \
         participant):"
            .to_owned(),
    );
    for model in &summary.final_models {
        lines.push(format!(
            "  {}: epoch {} of {}, test {:.4} (baseline {}), holdout {} (baseline {})",
            model.checkpoint,
            model.best_epoch,
            model.epochs,
            model.test,
            number(model.test_baseline),
            number(model.holdout),
            number(model.holdout_baseline)
        ));
    }
    lines.push(format!(
        "mean over {} models: holdout {} against the label baseline {}",
        summary.final_models.len(),
        number(summary.mean_holdout),
        number(summary.mean_holdout_baseline)
    ));
    if let Some(caveat) = &summary.caveat {
        lines.push(format!("note: {caveat}"));
    }
    lines.push(format!(
        "saved in {}: run.json, summary.json, curves.csv, final_R.safetensors + .json{}",
        out.display(),
        if summary.search.is_some() { ", search.jsonl" } else { "" }
    ));
    lines.join("\n")
}
