//! The Evaluate view's state: the paper's experiments on one trained run, computed in
//! the background by [`run_evaluation`] with `experiments` and `online` and taken in
//! part by part as [`EvaluateMessage`]s: H1 (per-subject tau, the Wilcoxon test, tau
//! against events), the prior-robustness curves of Appx. I, H3 (robot trajectories
//! ranked by reactions) and H2's online-learning traces.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use super::action::Action;
use super::keymap::{self, Binding, EVALUATE};
use super::view::{Outcome, View};
use super::work::Effect;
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

/// Simulated persons of the robot cohort H3 is computed on when none is given.
pub const ROBOT_SUBJECTS: usize = 4;
/// Online-learning trials (simulated persons, one episode each).
pub const ONLINE_TRIALS: usize = 3;
/// Repetitions of each prior's event draws (the paper: 100).
pub const PRIOR_REPETITIONS: usize = 100;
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

/// Where the evaluation stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stage {
    Ready,
    Running { cancelling: bool },
    Finished,
    Cancelled,
    Failed(String),
}

/// The Evaluate view's state.
#[derive(Debug, Clone)]
pub struct EvaluateState {
    plan: EvaluatePlan,
    stage: Stage,
    start: Option<EvaluationStart>,
    ranking: Option<RankingOutcome>,
    priors: Vec<PriorCurve>,
    robot: Option<RobotEvaluation>,
    online: Option<OnlineTraces>,
    failures: Vec<(Part, String)>,
    effects: Vec<Effect>,
}

impl EvaluateState {
    /// Ready to evaluate `plan` (Enter).
    pub fn new(plan: EvaluatePlan) -> Self {
        Self {
            plan,
            stage: Stage::Ready,
            start: None,
            ranking: None,
            priors: Vec::new(),
            robot: None,
            online: None,
            failures: Vec::new(),
            effects: Vec::new(),
        }
    }

    pub fn plan(&self) -> &EvaluatePlan {
        &self.plan
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn start(&self) -> Option<&EvaluationStart> {
        self.start.as_ref()
    }

    pub fn ranking(&self) -> Option<&RankingOutcome> {
        self.ranking.as_ref()
    }

    pub fn priors(&self) -> &[PriorCurve] {
        &self.priors
    }

    pub fn robot(&self) -> Option<&RobotEvaluation> {
        self.robot.as_ref()
    }

    pub fn online(&self) -> Option<&OnlineTraces> {
        self.online.as_ref()
    }

    /// Why a part is missing, if it failed.
    pub fn failure(&self, part: Part) -> Option<&str> {
        self.failures.iter().find(|(p, _)| *p == part).map(|(_, error)| error.as_str())
    }

    /// Whether an evaluation is going (its messages still to come).
    pub fn is_running(&self) -> bool {
        matches!(self.stage, Stage::Running { .. })
    }

    /// Evaluates `plan` from scratch, which becomes what Enter evaluates.
    pub fn begin(&mut self, plan: EvaluatePlan) {
        *self = Self::new(plan.clone());
        self.stage = Stage::Running { cancelling: false };
        self.effects.push(Effect::Evaluate(plan));
    }

    /// Takes in what the background evaluation reported.
    pub fn receive(&mut self, message: EvaluateMessage) {
        match message {
            EvaluateMessage::Started(start) => self.start = Some(*start),
            EvaluateMessage::Ranking(outcome) => self.ranking = Some(*outcome),
            EvaluateMessage::Priors(curves) => self.priors = curves,
            EvaluateMessage::Robot(evaluation) => self.robot = Some(*evaluation),
            EvaluateMessage::Online(traces) => self.online = Some(*traces),
            EvaluateMessage::PartFailed { part, error } => self.failures.push((part, error)),
            EvaluateMessage::Finished => self.stage = Stage::Finished,
            EvaluateMessage::Cancelled => self.stage = Stage::Cancelled,
            EvaluateMessage::Failed(error) => self.stage = Stage::Failed(error),
        }
    }

    fn can(&self, action: Action) -> bool {
        match action {
            Action::Start => !self.is_running(),
            Action::Cancel => self.stage == Stage::Running { cancelling: false },
            _ => false,
        }
    }
}

impl View for EvaluateState {
    fn keys(&self) -> Vec<Binding> {
        keymap::enabled_by(EVALUATE, |action| self.can(action))
    }

    fn update(&mut self, action: Action) -> Outcome {
        if !self.can(action) {
            return Outcome::Ignored;
        }
        match action {
            Action::Start => self.begin(self.plan.clone()),
            Action::Cancel => {
                self.stage = Stage::Running { cancelling: true };
                self.effects.push(Effect::CancelEvaluation);
            }
            _ => return Outcome::Ignored,
        }
        Outcome::Used
    }

    fn animating(&self) -> bool {
        false
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> EvaluatePlan {
        EvaluatePlan {
            run: PathBuf::from("models/bundled-cohort"),
            sessions: vec![PathBuf::from("sessions")],
            rule: UpdateRule::BAYES,
            seed: 0,
            prior_repetitions: 10,
            robot: RobotSessions::Given(vec![PathBuf::from("robot")]),
            online_trials: 1,
            online_steps: 40,
        }
    }

    #[test]
    fn enter_asks_for_the_evaluation_and_a_failed_part_is_kept_with_its_reason() {
        let mut state = EvaluateState::new(plan());
        assert_eq!(state.update(Action::Cancel), Outcome::Ignored);
        state.update(Action::Start);
        assert_eq!(state.take_effects(), vec![Effect::Evaluate(plan())]);
        assert_eq!(state.update(Action::Start), Outcome::Ignored);
        state.receive(EvaluateMessage::PartFailed { part: Part::Robot, error: "none".into() });
        state.receive(EvaluateMessage::Finished);
        assert_eq!(state.failure(Part::Robot), Some("none"));
        assert_eq!(state.failure(Part::Online), None);
        assert_eq!(state.stage(), &Stage::Finished);
    }

    #[test]
    fn another_run_keeps_the_rest_of_the_plan() {
        let other = plan().of_run(Path::new("runs/train-2"), &[PathBuf::from("mine")]);
        assert_eq!(other.run, PathBuf::from("runs/train-2"));
        assert_eq!((other.prior_repetitions, other.online_trials), (10, 1));
    }
}
