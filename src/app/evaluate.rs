//! The Evaluate view's state: the paper's experiments on one trained run, computed in
//! the background by [`super::jobs::evaluation`] and taken in part by part as
//! [`EvaluateMessage`]s: H1 (per-subject tau, the Wilcoxon test, tau
//! against events), the prior-robustness curves of Appx. I, H3 (robot trajectories
//! ranked by reactions) and H2's online-learning traces.

use super::action::Action;
use super::jobs::evaluation::{EvaluateMessage, EvaluatePlan, EvaluationStart, OnlineTraces, Part};
use super::keymap::{self, Binding, EVALUATE};
use super::view::{Outcome, View};
use super::work::Effect;
use crate::experiments::robot::RobotEvaluation;
use crate::experiments::{PriorCurve, RankingOutcome};

/// Simulated persons of the robot cohort H3 is computed on when none is given.
pub const ROBOT_SUBJECTS: usize = 4;
/// Online-learning trials (simulated persons, one episode each).
pub const ONLINE_TRIALS: usize = 3;
/// Repetitions of each prior's event draws (the paper: 100).
pub const PRIOR_REPETITIONS: usize = 100;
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
#[derive(Debug)]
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

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;
    use crate::app::jobs::evaluation::RobotSessions;
    use crate::inference::UpdateRule;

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
        let effects = state.take_effects();
        assert!(matches!(effects.as_slice(), [Effect::Evaluate(asked)] if *asked == plan()));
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
