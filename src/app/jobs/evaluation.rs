//! The paper's experiments on one trained run, in the background: what is evaluated
//! ([`EvaluatePlan`]), what the work reports part by part ([`EvaluateMessage`]), and
//! [`run_evaluation`], the work itself, with `experiments` and `online`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::experiments::robot::{RobotEvaluation, Scorer, evaluate};
use crate::experiments::{
    Evidence, PriorCurve, PriorSettings, RankingOutcome, TrainedRun, holdout_evidence,
    prior_curves, rank_holdouts,
};
use crate::inference::UpdateRule;
use crate::mapping::model::ReactionNet;
use crate::online::{OnlineAgent, OnlineSettings, OnlineSummary, Trial, run_trials, summarise};
use crate::reactions::features::Stride;
use crate::reactions::observer::{Difficulty, Population};
use crate::report::one_line;
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::agents::REFERENCE_SAMPLE_SHARE;
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::session::SessionSet;
use crate::session::simulated::{RobotCohortSpec, TRAJECTORIES_PER_PERSON, generate_robot};
use crate::sorting::table::Table;

/// Random-policy episodes per online trial, to judge it against random.
const RANDOM_EPISODES: usize = 50;
/// Seconds of reactions still watched after the last step or sample.
const TAIL_S: f64 = 4.0;

/// Where the robot sorting sessions H3 ranks come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotSessions {
    /// Recorded (or earlier simulated) sessions.
    Given(Vec<PathBuf>),
    /// A SIMULATED cohort of the built-in trajectories, written once into this folder
    /// and read from it afterwards.
    Simulated { subjects: usize, dir: PathBuf },
}

/// What an evaluation evaluates.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluatePlan {
    /// A `train` output folder (its final models and holdout episodes).
    pub run: PathBuf,
    /// The sessions it was trained on.
    pub sessions: Vec<PathBuf>,
    pub rule: UpdateRule,
    /// Seeds the MAP tie-breaks, the prior draws and the simulated persons.
    pub seed: u64,
    pub prior_repetitions: usize,
    pub robot: RobotSessions,
    pub online_trials: usize,
    /// Steps of each online-learning episode.
    pub online_steps: u32,
}

impl EvaluatePlan {
    /// The same evaluation of another run trained on `sessions`.
    pub fn of_run(&self, run: &Path, sessions: &[PathBuf]) -> Self {
        Self { run: run.to_owned(), sessions: sessions.to_vec(), ..self.clone() }
    }
}

/// The online-learning trials and the counts H2 reports.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineTraces {
    pub trials: Vec<Trial>,
    pub summary: OnlineSummary,
}

/// A part of an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Ranking,
    Priors,
    Robot,
    Online,
}

impl Part {
    pub fn name(self) -> &'static str {
        match self {
            Self::Ranking => "H1",
            Self::Priors => "priors",
            Self::Robot => "H3",
            Self::Online => "online learning",
        }
    }
}

/// What the background evaluation reports, part by part.
#[derive(Debug, Clone)]
pub enum EvaluateMessage {
    Started(Box<EvaluationStart>),
    Ranking(Box<RankingOutcome>),
    Priors(Vec<PriorCurve>),
    Robot(Box<RobotEvaluation>),
    Online(Box<OnlineTraces>),
    /// One part could not be computed; the others go on.
    PartFailed {
        part: Part,
        error: String,
    },
    Finished,
    Cancelled,
    /// Nothing could be computed (the run or the sessions cannot be read).
    Failed(String),
}

/// An evaluation as it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluationStart {
    pub run: PathBuf,
    pub data: String,
    pub simulated: bool,
    pub rule: String,
    pub models: usize,
    /// Events pooled over the holdout episodes (the prior curves draw from them).
    pub pool: usize,
}

/// Runs the experiments of `plan`, reporting each part to `send` as it is done (a part
/// that fails says why and the others go on); `cancel` stops it between parts.
pub fn run_evaluation(
    plan: &EvaluatePlan,
    send: &(dyn Fn(EvaluateMessage) + Sync),
    cancel: &AtomicBool,
) {
    let message = match evaluate_plan(plan, send, cancel) {
        Ok(true) => EvaluateMessage::Finished,
        Ok(false) => EvaluateMessage::Cancelled,
        Err(error) => EvaluateMessage::Failed(error),
    };
    send(message);
}

/// `Ok(false)` when cancelled.
fn evaluate_plan(
    plan: &EvaluatePlan,
    send: &(dyn Fn(EvaluateMessage) + Sync),
    cancel: &AtomicBool,
) -> Result<bool, String> {
    let run = TrainedRun::open(&plan.run).map_err(|e| one_line(&e))?;
    let stride = Stride::new(run.spec.stride)
        .map_err(|e| format!("{}: the run's stride: {}", plan.run.display(), one_line(&e)))?;
    let set = SessionSet::open(&plan.sessions).map_err(|e| one_line(&e))?;
    let (cohort, _) = set.mapping_cohort(stride);
    let nets = run
        .models
        .iter()
        .map(crate::mapping::checkpoint::Checkpoint::net)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| one_line(&e))?;
    let evidence = holdout_evidence(&run.models, &cohort).map_err(|e| one_line(&e))?;
    let pool: Vec<Evidence> = evidence.iter().flat_map(|e| e.events.iter().copied()).collect();
    send(EvaluateMessage::Started(Box::new(EvaluationStart {
        run: plan.run.clone(),
        data: cohort.provenance.statement(),
        simulated: cohort.provenance.simulated(),
        rule: plan.rule.to_string(),
        models: run.models.len(),
        pool: pool.len(),
    })));
    let part = |part: Part, result: Result<EvaluateMessage, String>| {
        send(result.unwrap_or_else(|error| EvaluateMessage::PartFailed { part, error }));
    };
    part(
        Part::Ranking,
        rank_holdouts(&evidence, plan.rule, plan.seed)
            .map(|outcome| EvaluateMessage::Ranking(Box::new(outcome)))
            .map_err(|e| one_line(&e)),
    );
    let settings = PriorSettings {
        rule: plan.rule,
        lambda: 1.0,
        repetitions: plan.prior_repetitions,
        max_events: pool.len(),
        seed: plan.seed,
    };
    part(
        Part::Priors,
        prior_curves(&pool, &settings).map(EvaluateMessage::Priors).map_err(|e| one_line(&e)),
    );
    if cancel.load(Ordering::Relaxed) {
        return Ok(false);
    }
    part(Part::Robot, robot_part(plan, &nets, stride));
    if cancel.load(Ordering::Relaxed) {
        return Ok(false);
    }
    part(Part::Online, online_part(plan, &nets, stride));
    Ok(true)
}

fn robot_part(
    plan: &EvaluatePlan,
    nets: &[ReactionNet],
    stride: Stride,
) -> Result<EvaluateMessage, String> {
    let dirs = match &plan.robot {
        RobotSessions::Given(dirs) => dirs.clone(),
        RobotSessions::Simulated { subjects, dir } => {
            if !dir.exists() {
                let trajectories =
                    crate::sorting::builtin::builtin_named().map_err(|e| one_line(&e))?;
                let spec = RobotCohortSpec {
                    subjects: *subjects,
                    trajectories,
                    table: Table::standard(),
                    per_person: TRAJECTORIES_PER_PERSON,
                    population: Population::new(plan.seed, Difficulty::Easy),
                    tail_s: TAIL_S,
                };
                generate_robot(&spec, dir).map_err(|e| one_line(&e))?;
            }
            vec![dir.clone()]
        }
    };
    let set = SessionSet::open(&dirs).map_err(|e| one_line(&e))?;
    let scorer = Scorer { nets, stride };
    evaluate(&scorer, &set.sessions)
        .map(|evaluation| EvaluateMessage::Robot(Box::new(evaluation)))
        .map_err(|e| one_line(&e))
}

fn online_part(
    plan: &EvaluatePlan,
    nets: &[ReactionNet],
    stride: Stride,
) -> Result<EvaluateMessage, String> {
    let net = nets.first().ok_or("the run has no final model")?;
    let settings = OnlineSettings {
        agent: OnlineAgent::Principled,
        trials: plan.online_trials,
        seed: plan.seed,
        population: Population::new(plan.seed, Difficulty::Easy),
        steps_per_second: STUDY_STEPS_PER_SECOND,
        sample_share: REFERENCE_SAMPLE_SHARE,
        rule: plan.rule,
        stride: stride.rows(),
        config: EpisodeConfig { steps: plan.online_steps, ..EpisodeConfig::STUDY },
        random_episodes: RANDOM_EPISODES,
        tail_s: TAIL_S,
    };
    let trials = run_trials(net, &settings).map_err(|e| one_line(&e))?;
    let summary = summarise(&trials).map_err(|e| one_line(&e))?;
    Ok(EvaluateMessage::Online(Box::new(OnlineTraces { trials, summary })))
}
