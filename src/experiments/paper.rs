//! `eval paper`: every experiment of the paper on simulated cohorts shaped like the
//! study (INFERENCE.md), in one report with each result beside the paper's number.
//!
//! Persons watch the study's own episodes (regenerated from the authors' seed); one
//! mapping run is trained on a `paper-like` cohort (H1, the Appx. I priors, and the
//! scorer of H3's robot observers, and the model novel observers watch learn online in
//! H2, beside the authors' online agent) and one on a `null` cohort of the same shape
//! (the null control). The two trainings are independent and run side by side on
//! rayon's pool. Everything here is SIMULATED and every output says so.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::null::{NULL_ALPHA, null_verdict, simulate_and_train, simulate_cohort};
use super::online::{OnlineSpec, PAPER_ONLINE, novel_observers, online_experiment, online_report};
use super::priors::{PAPER_STATEMENT, PriorCurve, PriorSettings, prior_curves, recoveries};
use super::report::{
    RankingReport, Report, priors_report, priors_tables, rank_run, ranking_report,
};
use super::robot::{self, PAPER_P, PAPER_TAU, RobotEvaluation, Scorer, evaluate};
use super::{Evidence, ExperimentError, TrainedRun, holdout_evidence};
use crate::inference::UpdateRule;
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::config::Target;
use crate::mapping::dataset::{Cohort, Provenance};
use crate::mapping::run::RunSettings;
use crate::mapping::train::Monitor;
use crate::online::{OnlineAgent, OnlineSummary};
use crate::reactions::features::Stride;
use crate::reactions::observer::{Difficulty, Population};
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::session::SessionSet;
use crate::session::simulated::{
    CohortSpec, EPISODES_PER_PERSON, EpisodeChoice, RobotCohortSpec, TRAJECTORIES_PER_PERSON,
    generate_robot,
};
use crate::sorting::table::Table;

/// The paper's one-sided Wilcoxon p of the holdout taus (n = 17, with the auxiliary task).
pub const PAPER_H1_P: f64 = 0.0024;
/// The band OBSERVER.md sets for a good mapping's mean holdout tau on a paper-like cohort.
pub const PAPER_LIKE_TAU_BAND: (f64, f64) = (0.2, 0.4);
/// Seconds of reactions kept after a robot trajectory ends, as a live recording keeps.
const ROBOT_TAIL_S: f64 = 4.0;

/// The shape and sizes of the simulated study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperSettings {
    /// Seeds the populations (H1: `seed`, null: `seed + 1`, robot: `seed + 2`, H2's
    /// novel observers: `seed + 3`), the training runs, the MAP tie-breaks, the prior
    /// draws and the online trials' fields.
    pub seed: u64,
    /// Persons of the Robotaxi cohorts, each watching 3 study episodes.
    pub subjects: usize,
    /// Study episodes `0..episodes` the persons watch (person i: i, i+1, i+2, cyclically).
    pub episodes: u32,
    /// Robot observers, each watching 7 of the 8 built-in trajectories.
    pub robot_subjects: usize,
    pub stride: Stride,
    pub training: RunSettings,
    /// Repetitions of each prior's draws (the paper: 100).
    pub prior_repetitions: usize,
    /// H2's trials per agent, one novel observer each (the paper: 10).
    pub online_trials: usize,
    #[serde(skip)]
    pub rule: UpdateRule,
}

/// Every result of the simulated study.
#[derive(Debug, Clone, Serialize)]
pub struct PaperOutcome {
    pub simulated: bool,
    pub settings: PaperSettings,
    pub rule: String,
    pub h1: RankingReport,
    /// Whether H1's mean tau lies in [`PAPER_LIKE_TAU_BAND`].
    pub h1_in_band: bool,
    pub null: RankingReport,
    pub priors: Vec<PriorCurve>,
    /// Pooled holdout events the prior curves draw from.
    pub prior_pool: usize,
    pub robot: RobotEvaluation,
    pub robot_data: String,
    /// Why there is no proxy result: simulated cohorts hold no human-proxy answers.
    pub proxy: String,
    /// Who H2's observers are.
    pub online_observers: String,
    /// H2's counts per agent (the principled loop, then the authors' online agent); the
    /// per-step traces and trial logs are in [`ONLINE_DIR`].
    pub online: Vec<OnlineCounts>,
}

/// One agent's H2 result.
#[derive(Debug, Clone, Serialize)]
pub struct OnlineCounts {
    pub agent: &'static str,
    /// How it learns and acts, in words.
    pub description: String,
    pub rule: String,
    pub summary: OnlineSummary,
}

/// Where each part goes inside the output folder.
pub const H1_DIR: &str = "h1";
pub const NULL_DIR: &str = "null";
pub const PRIORS_DIR: &str = "priors";
pub const ROBOT_DIR: &str = "robot";
pub const ONLINE_DIR: &str = "online";

/// The Robotaxi cohorts trained, independent of each other (a cluster runs one per
/// task): the paper-like one of H1 and the null control's, by their folders.
pub const COHORTS: [&str; 2] = [H1_DIR, NULL_DIR];

/// The simulated cohort [`COHORTS`]`[index]` (`None` past the last).
pub fn cohort_spec(settings: &PaperSettings, index: usize) -> Option<CohortSpec> {
    let (seed, difficulty) = match index {
        0 => (settings.seed, Difficulty::PaperLike),
        1 => (settings.seed + 1, Difficulty::Null),
        _ => return None,
    };
    Some(CohortSpec {
        subjects: settings.subjects,
        episodes: EpisodeChoice::Study { numbers: (0..settings.episodes).collect() },
        per_person: EPISODES_PER_PERSON,
        population: Population::new(seed, difficulty),
        steps_per_second: STUDY_STEPS_PER_SECOND,
    })
}

/// Simulates cohort `index` into `out/<COHORTS[index]>/sessions` (kept if there).
pub fn simulate_paper_cohort(
    settings: &PaperSettings,
    out: &Path,
    index: usize,
) -> Result<Cohort, ExperimentError> {
    simulate_cohort(
        &known_cohort(settings, out, index)?,
        settings.stride,
        &out.join(COHORTS[index]),
    )
}

/// Simulates and trains cohort `index` into `out/<COHORTS[index]>` (continuing an
/// interrupted run; a finished one is only opened).
pub fn train_paper_cohort(
    settings: &PaperSettings,
    out: &Path,
    index: usize,
    monitor: &Monitor<'_>,
) -> Result<(TrainedRun, Cohort), ExperimentError> {
    let spec = known_cohort(settings, out, index)?;
    simulate_and_train(
        &spec,
        settings.stride,
        &settings.training,
        &out.join(COHORTS[index]),
        monitor,
    )
}

fn known_cohort(
    settings: &PaperSettings,
    out: &Path,
    index: usize,
) -> Result<CohortSpec, ExperimentError> {
    cohort_spec(settings, index).ok_or_else(|| ExperimentError::Run {
        path: out.to_owned(),
        message: format!(
            "cohort {index} is not one of eval paper's {} (0 to {}: {})",
            COHORTS.len(),
            COHORTS.len() - 1,
            COHORTS.join(", ")
        ),
    })
}

/// Simulates, trains and evaluates everything into `out`: `out/h1` and `out/null`
/// (sessions, run, report), `out/priors`, `out/robot` (sessions, figures), `out/online`
/// (traces, trial logs). `stage` is
/// told what starts; `monitor` gets both trainings' events.
pub fn run_paper(
    settings: &PaperSettings,
    out: &Path,
    stage: &(dyn Fn(&str) + Sync),
    monitor: &Monitor<'_>,
) -> Result<PaperOutcome, ExperimentError> {
    stage("simulating and training the paper-like and null cohorts");
    let (paper_like, null) = rayon::join(
        || train_paper_cohort(settings, out, 0, monitor),
        || train_paper_cohort(settings, out, 1, monitor),
    );
    let ((run, cohort), (null_run, null_cohort)) = (paper_like?, null?);
    stage("H1 and the null control on the holdout episodes");
    let h1 = rank_run(&run, &cohort, settings.rule, settings.seed)?;
    let h1_report = ranking_report(&h1, "H1 (SIMULATED): reward ranking on holdout episodes")?;
    let mut null = rank_run(&null_run, &null_cohort, settings.rule, settings.seed)?;
    null.conclusion = Some(null_verdict(&null.outcome));
    let null_report =
        ranking_report(&null, "Null control (SIMULATED): H1 on reactions independent of events")?;
    stage("the prior-robustness curves");
    let (priors, prior_pool, priors_report) = priors(settings, &run, &cohort)?;
    stage("H3: the robot observers");
    let (robot, robot_data, robot_report) = robot_ranking(settings, &run, &out.join(ROBOT_DIR))?;
    stage("H2: novel observers watch the online agents learn");
    let (online, online_observers, online_report) = online_learning(settings, &run)?;
    // Written only once every part is computed, so an interrupted run leaves no report
    // behind and the same command continues it.
    for (dir, report) in [
        (H1_DIR, h1_report),
        (NULL_DIR, null_report),
        (PRIORS_DIR, priors_report),
        (ROBOT_DIR, robot_report),
        (ONLINE_DIR, online_report),
    ] {
        report.write(&out.join(dir))?;
    }
    let (low, high) = PAPER_LIKE_TAU_BAND;
    Ok(PaperOutcome {
        simulated: true,
        settings: settings.clone(),
        rule: settings.rule.to_string(),
        h1_in_band: (low..=high).contains(&h1.outcome.mean_tau),
        h1,
        null,
        priors,
        prior_pool,
        robot,
        robot_data,
        proxy: "none: the simulated cohorts hold no human-proxy answers (proxy.jsonl); \
                `eval proxy` scores real ones"
            .to_owned(),
        online_observers,
        online,
    })
}

/// H2: novel paper-like observers (a population no cohort here was drawn from) watch the
/// H1 run's first final model drive the principled loop and the authors' online agent,
/// on the same fields.
fn online_learning(
    settings: &PaperSettings,
    run: &TrainedRun,
) -> Result<(Vec<OnlineCounts>, String, Report), ExperimentError> {
    let checkpoint = run.models.first().ok_or(ExperimentError::Model {
        repetition: 0,
        message: "the H1 run has no final model".to_owned(),
    })?;
    let observers = novel_observers(
        checkpoint.meta.data.as_ref(),
        Some(settings.seed + 3),
        Some(Difficulty::PaperLike),
    )?;
    let statement = observers.statement.clone();
    let spec = OnlineSpec {
        agents: vec![OnlineAgent::Principled, OnlineAgent::Authors],
        rule: settings.rule,
        ..OnlineSpec::paper(settings.online_trials, settings.seed, observers)
    };
    let model = format!("the H1 run's first final model ({H1_DIR}/run)");
    let evaluation = online_experiment(checkpoint, settings.stride.rows(), &model, &spec)?;
    let report = online_report(&evaluation)?;
    let counts = evaluation
        .runs
        .into_iter()
        .map(|run| OnlineCounts {
            agent: run.agent,
            description: run.description,
            rule: run.rule,
            summary: run.summary,
        })
        .collect();
    Ok((counts, statement, report))
}

fn priors(
    settings: &PaperSettings,
    run: &TrainedRun,
    cohort: &Cohort,
) -> Result<(Vec<PriorCurve>, usize, Report), ExperimentError> {
    let evidence = holdout_evidence(&run.models, cohort)?;
    let pool: Vec<Evidence> = evidence.iter().flat_map(|e| e.events.iter().copied()).collect();
    let prior_settings = PriorSettings {
        rule: settings.rule,
        lambda: 1.0,
        repetitions: settings.prior_repetitions,
        max_events: pool.len(),
        seed: settings.seed,
    };
    let curves = prior_curves(&pool, &prior_settings)?;
    let data = cohort.provenance.statement();
    let report = priors_report(&curves, &prior_settings, &data, pool.len())?;
    Ok((curves, pool.len(), report))
}

/// H3: a paper-like population watches the built-in trajectories; the H1 run's final
/// models score them.
fn robot_ranking(
    settings: &PaperSettings,
    run: &TrainedRun,
    out: &Path,
) -> Result<(RobotEvaluation, String, Report), ExperimentError> {
    let sessions = out.join("sessions");
    if !sessions.exists() {
        let trajectories = crate::sorting::builtin::builtin_named()
            .map_err(|e| ExperimentError::Run { path: sessions.clone(), message: e.to_string() })?;
        let spec = RobotCohortSpec {
            subjects: settings.robot_subjects,
            trajectories,
            table: Table::standard(),
            per_person: TRAJECTORIES_PER_PERSON,
            population: Population::new(settings.seed + 2, Difficulty::PaperLike),
            tail_s: ROBOT_TAIL_S,
        };
        generate_robot(&spec, &sessions)?;
    }
    let set = SessionSet::open(&[sessions])?;
    let nets = run.models.iter().map(Checkpoint::net).collect::<Result<Vec<_>, _>>()?;
    let evaluation = evaluate(&Scorer { nets: &nets, stride: settings.stride }, &set.sessions)?;
    let report =
        Report { markdown: robot_markdown(&evaluation), files: robot::figures(&evaluation)? };
    let sources = set.sessions.iter().map(crate::session::cohort::session_source).collect();
    let data = Provenance::of(sources, Target::Reward, None);
    Ok((evaluation, data.statement(), report))
}

fn robot_markdown(evaluation: &RobotEvaluation) -> String {
    let mut md = String::from("# H3 (SIMULATED): robot trajectories ranked by reactions\n\n");
    md.push_str("| rank | trajectory | return | score |\n|---:|---|---:|---:|\n");
    for (rank, t) in evaluation.trajectories.iter().enumerate() {
        let _ = writeln!(md, "| {} | {} | {:+} | {:.4} |", rank + 1, t.name, t.total, t.score);
    }
    let _ = writeln!(
        md,
        "\ntau-b {:.3}, p {:.4} (two-sided); the paper: tau {PAPER_TAU}, p {PAPER_P}.\n",
        evaluation.tau, evaluation.p
    );
    let _ = writeln!(
        md,
        "![ranking]({})\n\n![subjects]({})",
        robot::RANKING_FIGURE,
        robot::SUBJECTS_FIGURE
    );
    md
}

/// The one report of `eval paper`: each result beside the paper's, with the settings,
/// the seeds and the command that made it.
pub fn paper_report(outcome: &PaperOutcome, command: &str) -> String {
    let s = &outcome.settings;
    let mut md = String::from("# The paper's experiments on SIMULATED cohorts\n\n");
    let _ = writeln!(
        md,
        "**SIMULATED: every reaction here comes from the simulated observer (OBSERVER.md); \
         these are not the paper's human results.**\n"
    );
    let _ = writeln!(md, "Made by `{command}`.\n");
    let _ = writeln!(md, "## Settings\n");
    let _ = writeln!(
        md,
        "- Robotaxi cohorts: {} persons, each watching 3 of the study's episodes 0..{} \
         (regenerated from the authors' seed), shown at {STUDY_STEPS_PER_SECOND} steps/s; \
         population seeds {} (paper-like) and {} (null)",
        s.subjects,
        s.episodes,
        s.seed,
        s.seed + 1
    );
    let _ = writeln!(
        md,
        "- Training (both cohorts): the paper's network and hyper-parameters, the authors' \
         protocol, {} final model(s) of {} epochs each (seed {}), stride {}",
        s.training.repetitions,
        s.training.max_epochs,
        s.training.seed,
        s.stride.rows()
    );
    let _ = writeln!(md, "- Belief update: {}; MAP ties broken with seed {}", outcome.rule, s.seed);
    let _ = writeln!(
        md,
        "- Robot observers: {} persons of population seed {} (paper-like), each watching 7 of \
         the 8 built-in trajectories\n",
        s.robot_subjects,
        s.seed + 2
    );
    md.push_str(
        "## Results beside the paper\n\n| experiment | SIMULATED result | paper |\n|---|---|---|\n",
    );
    let h1 = &outcome.h1.outcome;
    let (low, high) = PAPER_LIKE_TAU_BAND;
    let _ = writeln!(
        md,
        "| H1: holdout tau, {} subjects ([report]({H1_DIR}/report.md)) | mean tau {:.3} ({} the \
         band {low}-{high}), Wilcoxon p {} | p = {PAPER_H1_P} (n = 17, with the auxiliary task) |",
        h1.subjects.len(),
        h1.mean_tau,
        if outcome.h1_in_band { "inside" } else { "outside" },
        p_text(h1.wilcoxon_p)
    );
    let null = &outcome.null.outcome;
    let _ = writeln!(
        md,
        "| Null control ([report]({NULL_DIR}/report.md)) | mean tau {:.3}, Wilcoxon p {}: {} | \
         at chance (p >= {NULL_ALPHA}) |",
        null.mean_tau,
        p_text(null.wilcoxon_p),
        outcome.null.conclusion.as_deref().unwrap_or_default()
    );
    let (recovered, misleading, hardest) = recoveries(&outcome.priors);
    let _ = writeln!(
        md,
        "| Appx. I: {} priors, {} pooled events ([report]({PRIORS_DIR}/report.md), tables below) \
         | {recovered} of {misleading} misleading priors recover; the hardest is {} | \
         {PAPER_STATEMENT} |",
        outcome.priors.len(),
        outcome.prior_pool,
        hardest.map_or("none", |c| c.prior.name.as_str())
    );
    let r = &outcome.robot;
    let _ = writeln!(
        md,
        "| H3: robot trajectory ranking, {} observers ([report]({ROBOT_DIR}/report.md)) | tau-b \
         {:.3}, p {:.4} | tau = {PAPER_TAU}, p = {PAPER_P} |",
        r.subjects.len(),
        r.tau,
        r.p
    );
    let _ = writeln!(md, "| Human proxies | {} | 6 proxies, mean tau 0.209 |", outcome.proxy);
    for counts in &outcome.online {
        let _ = writeln!(
            md,
            "| H2: online learning, agent `{}` ([report]({ONLINE_DIR}/report.md)) | {} | {} |",
            counts.agent,
            online_text(&counts.summary),
            paper_online_text()
        );
    }
    let _ = writeln!(md, "\n## Appx. I: the prior curves\n\n{}", priors_tables(&outcome.priors));
    let _ = writeln!(
        md,
        "## Data\n\n- H1: {}\n- Null: {}\n- H3: {}\n- H2: {}",
        outcome.h1.data, outcome.null.data, outcome.robot_data, outcome.online_observers
    );
    md
}

fn online_text(s: &OnlineSummary) -> String {
    let n = s.trials;
    format!(
        "{}/{n} above random (sign test p {:.4}), {}/{n} positive, {}/{n} significantly above \
         random (p {:.4}), {}/{n} passenger-first highest, {}/{n} converged",
        s.beat_random,
        s.beat_random_p,
        s.positive_return,
        s.significantly_above_random,
        s.significantly_above_random_p,
        s.passenger_first_highest,
        s.converged
    )
}

fn paper_online_text() -> String {
    let p = PAPER_ONLINE;
    let n = p.trials;
    format!(
        "{}/{n} above random, {}/{n} positive, {}/{n} significantly (p = {}), {}/{n} \
         passenger-first highest, {}/{n} converged",
        p.beat_random,
        p.positive_return,
        p.significantly_above_random,
        p.p,
        p.passenger_first_highest,
        p.converged
    )
}

fn p_text(p: Option<f64>) -> String {
    p.map_or_else(|| "not computable (every tau is 0)".to_owned(), |p| format!("{p:.4}"))
}
