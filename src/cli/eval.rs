//! `empathic eval <experiment>`: the paper's experiments. Each subcommand parses its
//! arguments, runs the experiment in [`crate::experiments`], prints the result (one JSON
//! object with `--json`) and writes its Markdown report.

mod online;
mod paper;
mod robot;
mod slurm;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};

use super::say;
use crate::experiments::{
    self, NullSettings, PriorSettings, RankingReport, TrainedRun, holdout_evidence, prior_curves,
    priors_report, proxy_report, ranking_report, score_proxies,
};
use crate::inference::UpdateRule;
use crate::mapping::config::Target;
use crate::mapping::dataset::Cohort;
use crate::mapping::run::RunSettings;
use crate::mapping::train::Monitor;
use crate::reactions::features::Stride;
use crate::session::{Session, SessionSet};

/// Arguments of `empathic eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(subcommand)]
    pub command: EvalCommand,
}

#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// H1: the reward ranking inferred from each subject's holdout reactions, Kendall tau
    /// against the truth, Wilcoxon test, tau against events (Fig. 5).
    Ranking(RankingArgs),
    /// Appx. I: MAP tau and KL(soft truth || belief) against events from 7 priors.
    Priors(PriorsArgs),
    /// Sec. 5's human proxies: Kendall tau of the stored proxy.jsonl answers.
    Proxy(ProxyArgs),
    /// The null control: H1 on simulated persons whose reactions ignore events; its tau
    /// must be indistinguishable from 0.
    Null(NullArgs),
    /// H3: rank robot sorting trajectories by the positivity of the reactions to them.
    Robot(robot::RobotArgs),
    /// Every experiment on SIMULATED cohorts shaped like the study (17 persons, 3 study
    /// episodes each; 14 robot observers; the null control), one report beside the
    /// paper's numbers.
    Paper(paper::PaperArgs),
    /// H2: novel simulated observers watch the belief-driven agent learn online, one
    /// episode each on a simulated clock, beside the random policy; the paper's counts.
    Online(online::OnlineArgs),
}

/// A trained run and the sessions it was trained on.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// A `train` output folder: its final models and the holdout episodes in run.json.
    #[arg(long, value_name = "RUN_DIR")]
    pub model: PathBuf,
    /// The sessions (or sessions folders) the run was trained on.
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub sessions: Vec<PathBuf>,
}

/// How the belief is updated.
#[derive(Debug, Args)]
#[command(next_help_heading = "Inference")]
pub struct BeliefArgs {
    /// Tempering exponent: P(m) ∝ P(m) · P(m(q) | x)^beta [default: 1, the Bayesian update].
    #[arg(long, value_name = "B", conflicts_with = "rule")]
    pub beta: Option<f64>,
    /// One of the authors' rules instead of --beta.
    #[arg(long, value_enum)]
    pub rule: Option<RuleArg>,
    /// Seed of the MAP tie-breaks (and of the draws, where there are any).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
}

/// The authors' update rules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RuleArg {
    /// `test_facs.py`: log-likelihoods / 100, i.e. beta = 0.01.
    AuthorsOffline,
    /// `reward_learning_agent.py`: belief x exp(P).
    AuthorsOnline,
}

impl BeliefArgs {
    fn rule(&self) -> Result<UpdateRule> {
        Ok(match (self.rule, self.beta) {
            (Some(RuleArg::AuthorsOffline), _) => UpdateRule::AUTHORS_OFFLINE,
            (Some(RuleArg::AuthorsOnline), _) => UpdateRule::AuthorsOnline,
            (None, Some(beta)) => UpdateRule::tempered(beta).context("--beta")?,
            (None, None) => UpdateRule::BAYES,
        })
    }
}

/// Where the report goes and how the result is printed.
#[derive(Debug, Args)]
#[command(next_help_heading = "Output")]
pub struct ReportArgs {
    /// Folder for report.md and its figures (created; existing reports are never
    /// overwritten).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `empathic eval ranking`.
#[derive(Debug, Args)]
pub struct RankingArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub belief: BeliefArgs,
    #[command(flatten)]
    pub report: ReportArgs,
}

/// Arguments of `empathic eval priors`.
#[derive(Debug, Args)]
pub struct PriorsArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub belief: BeliefArgs,
    /// lambda of the soft truth exp(lambda * tau(m)) / Z.
    #[arg(long, value_name = "L", default_value_t = 1.0)]
    pub lambda: f64,
    /// Repetitions of each prior's draws (the paper: 100).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub repetitions: usize,
    /// Most events drawn per repetition [default: the whole pool].
    #[arg(long, value_name = "N")]
    pub max_events: Option<usize>,
    #[command(flatten)]
    pub report: ReportArgs,
}

/// Arguments of `empathic eval proxy`.
#[derive(Debug, Args)]
pub struct ProxyArgs {
    /// Sessions (or sessions folders) holding proxy.jsonl answers.
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub sessions: Vec<PathBuf>,
    #[command(flatten)]
    pub report: ReportArgs,
}

/// Arguments of `empathic eval null`.
#[derive(Debug, Args)]
pub struct NullArgs {
    /// Simulated persons (each watches 3 episodes, as in the study).
    #[arg(long, value_name = "N", default_value_t = 17)]
    pub subjects: usize,
    /// Fresh study-agent episodes the persons watch (person i: episodes i, i+1, i+2).
    #[arg(long, value_name = "E", default_value_t = 6)]
    pub episodes: usize,
    /// Steps per episode.
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub steps: u32,
    /// Epochs per model [default: 100, the authors' schedule].
    #[arg(long, value_name = "N")]
    pub epochs: Option<usize>,
    /// Final models.
    #[arg(long, value_name = "R", default_value_t = 4)]
    pub repetitions: usize,
    /// Raw OpenFace rows per pooled frame.
    #[arg(long, value_name = "ROWS", default_value_t = Stride::DEFAULT.rows())]
    pub stride: usize,
    #[command(flatten)]
    pub belief: BeliefArgs,
    /// Folder for the sessions (`sessions/`), the run (`run/`) and report.md; an
    /// interrupted run there is continued.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: EvalArgs) -> Result<ExitCode> {
    match args.command {
        EvalCommand::Ranking(args) => ranking(&args),
        EvalCommand::Priors(args) => priors(&args),
        EvalCommand::Proxy(args) => proxy(&args),
        EvalCommand::Null(args) => null(&args),
        EvalCommand::Robot(args) => robot::run(&args),
        EvalCommand::Paper(args) => paper::run(&args),
        EvalCommand::Online(args) => online::run(&args),
    }
}

fn ranking(args: &RankingArgs) -> Result<ExitCode> {
    let rule = args.belief.rule()?;
    let (run, cohort) = open_run(&args.model)?;
    let report = experiments::rank_run(&run, &cohort, rule, args.belief.seed)?;
    let title = "H1: reward ranking on holdout episodes";
    write_ranking(&report, title, &args.report.out, args.report.json)
}

fn priors(args: &PriorsArgs) -> Result<ExitCode> {
    let rule = args.belief.rule()?;
    if !args.lambda.is_finite() {
        bail!("--lambda must be a finite number, got {}", args.lambda);
    }
    if args.repetitions == 0 {
        bail!("--repetitions 0 draws nothing; the paper repeats 100 times");
    }
    let (run, cohort) = open_run(&args.model)?;
    let evidence = holdout_evidence(&run.models, &cohort).context("running the final models")?;
    let pool: Vec<experiments::Evidence> =
        evidence.iter().flat_map(|episode| episode.events.iter().copied()).collect();
    let settings = PriorSettings {
        rule,
        lambda: args.lambda,
        repetitions: args.repetitions,
        max_events: args.max_events.unwrap_or(pool.len()).min(pool.len()),
        seed: args.belief.seed,
    };
    let curves = prior_curves(&pool, &settings)?;
    let data = cohort.provenance.statement();
    let report = priors_report(&curves, &settings, &data, pool.len())?;
    let path = report.write(&args.report.out)?;
    if args.report.json {
        let json = serde_json::json!({
            "curves": curves, "settings": settings, "beta": rule.beta(), "rule": rule.to_string(),
            "pool": pool.len(), "simulated": cohort.provenance.simulated(), "data": data,
            "report": path,
        });
        say(&json.to_string());
    } else {
        eprintln!("{data}");
        for curve in &curves {
            if let Some(last) = curve.points.last() {
                say(&format!(
                    "{}: after {} events mean tau {:.3}, KL {:.3}",
                    curve.prior.name, last.events, last.mean_tau, last.mean_kl
                ));
            }
        }
        say(&format!("report: {}", path.display()));
    }
    Ok(ExitCode::SUCCESS)
}

fn proxy(args: &ProxyArgs) -> Result<ExitCode> {
    let set = SessionSet::open(&args.sessions).context("reading the sessions")?;
    for unusable in &set.unusable {
        eprintln!(
            "left out: {}: {}",
            unusable.dir.display(),
            crate::report::one_line(&unusable.error)
        );
    }
    let sessions: Vec<&Session> = set.sessions.iter().collect();
    let outcome = score_proxies(sessions.iter().flat_map(|s| &s.proxy_answers));
    if outcome.answers == 0 {
        bail!("none of the {} sessions holds proxy answers (proxy.jsonl)", sessions.len());
    }
    let path = proxy_report(&outcome, sessions.len()).write(&args.report.out)?;
    if args.report.json {
        say(&serde_json::json!({ "proxies": outcome.proxies, "mean_tau": outcome.mean_tau, "answers": outcome.answers, "report": path }).to_string());
    } else {
        for proxy in &outcome.proxies {
            say(&format!(
                "{}: {} answers, mean tau {:.3}",
                proxy.proxy,
                proxy.taus.len(),
                proxy.mean_tau
            ));
        }
        say(&format!("mean over proxies: {:.3}\nreport: {}", outcome.mean_tau, path.display()));
    }
    Ok(ExitCode::SUCCESS)
}

fn null(args: &NullArgs) -> Result<ExitCode> {
    let rule = args.belief.rule()?;
    if args.subjects == 0 || args.episodes == 0 || args.repetitions == 0 {
        bail!("--subjects, --episodes and --repetitions must each be at least 1");
    }
    let mut training = RunSettings::paper(Target::Reward, args.belief.seed);
    training.repetitions = args.repetitions;
    if let Some(epochs) = args.epochs {
        training.max_epochs = epochs;
    }
    let settings = NullSettings {
        subjects: args.subjects,
        episodes: args.episodes,
        steps: args.steps,
        seed: args.belief.seed,
        stride: Stride::new(args.stride)?,
        training,
    };
    let quiet = |_| {};
    let monitor = Monitor::new(&quiet, None);
    eprintln!(
        "null control: training on a null-difficulty simulated cohort in {}",
        args.out.display()
    );
    let (run, cohort) = experiments::null_control(&settings, &args.out, &monitor)
        .with_context(|| format!("running the null control in {}", args.out.display()))?;
    let mut report = experiments::rank_run(&run, &cohort, rule, args.belief.seed)?;
    report.conclusion = Some(experiments::null_verdict(&report.outcome));
    let title = "Null control: H1 on reactions independent of events";
    write_ranking(&report, title, &args.out, args.json)
}

/// Opens the run and rebuilds its cohort from the sessions, at the run's stride.
fn open_run(args: &ModelArgs) -> Result<(TrainedRun, Cohort)> {
    let run = TrainedRun::open(&args.model)?;
    let stride = Stride::new(run.spec.stride)
        .with_context(|| format!("{}: the run's stride", args.model.display()))?;
    let set = SessionSet::open(&args.sessions).context("reading the sessions")?;
    let (cohort, skipped) = set.mapping_cohort(stride);
    for reason in &skipped {
        eprintln!("left out: {reason}");
    }
    Ok((run, cohort))
}

fn write_ranking(report: &RankingReport, title: &str, out: &Path, json: bool) -> Result<ExitCode> {
    let path = ranking_report(report, title)?.write(out)?;
    if json {
        let mut value = serde_json::to_value(report).context("writing the result as JSON")?;
        value["report"] = serde_json::json!(path);
        say(&value.to_string());
        return Ok(ExitCode::SUCCESS);
    }
    eprintln!("{}", report.data);
    for subject in &report.outcome.subjects {
        say(&format!("{}: tau {:.3}", subject.id, subject.tau));
    }
    let p = report
        .outcome
        .wilcoxon_p
        .map_or_else(|| "not computable".to_owned(), |p| format!("{p:.4}"));
    say(&format!(
        "mean tau {:.3}, Wilcoxon p (one-sided) {p}; {}",
        report.outcome.mean_tau, report.rule
    ));
    if let Some(conclusion) = &report.conclusion {
        say(conclusion);
    }
    say(&format!("report: {}", path.display()));
    Ok(ExitCode::SUCCESS)
}
