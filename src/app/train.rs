//! The Train view's state: a mapping trained (or searched for) in the background by
//! [`super::jobs::training`], its progress taken in as [`TrainMessage`]s.

use std::path::Path;

use super::action::Action;
use super::jobs::training::{RunStart, TrainMessage, TrainPlan, model_count, participants};
use super::keymap::{self, Binding, TRAIN};
use super::view::{Outcome, View};
use super::work::Effect;
use crate::mapping::run::{FinishedRun, RunSummary};
use crate::mapping::search::TrialResult;
use crate::mapping::train::{EpochLosses, JobId, TrainEvent};

/// Epochs of a training started from the view by default: a few, so it ends in seconds.
pub const VIEW_EPOCHS: usize = 5;
/// Trials of a random search started from the view.
pub const VIEW_SEARCH_TRIALS: usize = 4;

/// One model's losses so far.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCurves {
    pub job: JobId,
    pub max_epochs: usize,
    pub curves: Vec<EpochLosses>,
    /// The kept epoch once the model is done.
    pub kept: Option<EpochLosses>,
}

impl ModelCurves {
    /// "final 0", "trial 3 · fold sim-01".
    pub fn name(&self) -> String {
        job_name(&self.job)
    }

    /// The epoch whose weights are kept: announced when done, else the lowest test loss
    /// so far (the training loop's rule).
    pub fn best_epoch(&self) -> Option<usize> {
        self.kept.map(|kept| kept.epoch).or_else(|| {
            self.curves
                .iter()
                .filter_map(|losses| Some((losses.epoch, losses.test?)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(epoch, _)| epoch)
        })
    }

    /// Epochs trained, all of them once done (an early stop leaves none to wait for).
    fn epochs_done(&self) -> usize {
        if self.kept.is_some() {
            self.max_epochs
        } else {
            self.curves.last().map_or(0, |losses| losses.epoch)
        }
    }
}

/// How a model of a run is named.
pub fn job_name(job: &JobId) -> String {
    match (&job.trial, &job.fold, &job.repetition) {
        (Some(trial), Some(fold), _) => format!("trial {trial} · fold {fold}"),
        (Some(trial), None, _) => format!("trial {trial}"),
        (None, _, Some(repetition)) => format!("final {repetition}"),
        (None, Some(fold), None) => format!("fold {fold}"),
        (None, None, None) => "model".to_owned(),
    }
}

/// Where the training stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Phase {
    /// Nothing started yet.
    Ready,
    /// Asked for; the cohort is being built.
    Starting,
    Running {
        cancelling: bool,
    },
    Finished,
    Cancelled,
    Failed(String),
}

/// The Train view's state.
#[derive(Debug)]
pub struct TrainState {
    plan: TrainPlan,
    search_trials: usize,
    phase: Phase,
    start: Option<RunStart>,
    models: Vec<ModelCurves>,
    /// The model on screen (the one that last reported, unless chosen with the keys).
    shown: usize,
    chosen: bool,
    trials: Vec<TrialResult>,
    /// Models a resumed run found already done (their epochs are not reported again).
    resumed: usize,
    summary: Option<RunSummary>,
    effects: Vec<Effect>,
}

impl TrainState {
    /// Ready to train `plan` (Enter), or search `search_trials` sets first (`r`).
    pub fn new(plan: TrainPlan, search_trials: usize) -> Self {
        Self {
            plan,
            search_trials,
            phase: Phase::Ready,
            start: None,
            models: Vec::new(),
            shown: 0,
            chosen: false,
            trials: Vec::new(),
            resumed: 0,
            summary: None,
            effects: Vec::new(),
        }
    }

    /// The view as it showed the finished `run` in `out` at its end or, `after` an
    /// epoch, as it stood then: every model's curves cut after that epoch, a model's kept
    /// epoch announced once it had trained its last, and the run finished once all had.
    pub fn of_finished(
        plan: TrainPlan,
        search_trials: usize,
        out: &Path,
        run: &FinishedRun,
        after: Option<usize>,
    ) -> Self {
        let reached = |epoch: usize| after.is_none_or(|after| epoch <= after);
        let settings = &run.spec.settings;
        let participants = participants(&run.spec);
        let mut state = Self { phase: Phase::Starting, ..Self::new(plan, search_trials) };
        state.receive(TrainMessage::Started(Box::new(RunStart {
            out: out.to_owned(),
            data: run.spec.data.statement(),
            simulated: run.spec.data.simulated(),
            sessions: run.spec.episodes.len(),
            participants,
            settings: settings.clone(),
            hyper_params: settings
                .search_trials
                .is_none()
                .then(|| run.summary.hyper_params.clone()),
            models: model_count(settings, participants),
            notes: Vec::new(),
        })));
        for row in run.curves.iter().filter(|row| reached(row.losses.epoch)) {
            let job = row.job.clone();
            let max_epochs = settings.max_epochs;
            state.receive(TrainMessage::Progress(TrainEvent::Epoch {
                job,
                max_epochs,
                losses: row.losses,
            }));
        }
        let mut all_done = true;
        for row in run.curves.iter().filter(|row| row.kept) {
            let last = run
                .curves
                .iter()
                .filter(|other| other.job == row.job)
                .map(|r| r.losses.epoch)
                .max();
            if last.is_some_and(reached) {
                let job = row.job.clone();
                let done = TrainEvent::ModelDone {
                    job,
                    best: row.losses,
                    baseline: None,
                    test_baseline: None,
                };
                state.receive(TrainMessage::Progress(done));
            } else {
                all_done = false;
            }
        }
        for trial in &run.trials {
            let last = trial
                .folds
                .iter()
                .filter_map(|fold| fold.record.curves.last())
                .map(|l| l.epoch)
                .max();
            if last.is_some_and(reached) {
                state.receive(TrainMessage::Progress(TrainEvent::TrialDone(trial.clone())));
            }
        }
        if all_done {
            state.receive(TrainMessage::Finished(Box::new(run.summary.clone())));
        }
        state
    }

    pub fn plan(&self) -> &TrainPlan {
        &self.plan
    }

    pub fn search_trials(&self) -> usize {
        self.search_trials
    }

    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    pub fn start(&self) -> Option<&RunStart> {
        self.start.as_ref()
    }

    pub fn models(&self) -> &[ModelCurves] {
        &self.models
    }

    /// The model whose curves are on screen.
    pub fn shown(&self) -> Option<&ModelCurves> {
        self.models.get(self.shown)
    }

    /// Finished trials in the order they finished.
    pub fn trials(&self) -> &[TrialResult] {
        &self.trials
    }

    pub fn summary(&self) -> Option<&RunSummary> {
        self.summary.as_ref()
    }

    /// The run folder of a finished run (to evaluate).
    pub fn finished_run(&self) -> Option<&Path> {
        match self.phase {
            Phase::Finished => self.start.as_ref().map(|start| start.out.as_path()),
            _ => None,
        }
    }

    /// Epochs trained and epochs the run trains (`None` until it has started); the
    /// models a resumed run found done count whole.
    pub fn progress(&self) -> Option<(usize, usize)> {
        let start = self.start.as_ref()?;
        let total = start.models * start.settings.max_epochs;
        let done = self.models.iter().map(ModelCurves::epochs_done).sum::<usize>()
            + self.resumed * start.settings.max_epochs;
        Some((done.min(total), total))
    }

    /// Models done: trained to their end, or found done by a resumed run.
    pub fn models_done(&self) -> usize {
        self.models.iter().filter(|m| m.kept.is_some()).count() + self.resumed
    }

    fn running(&self) -> bool {
        matches!(self.phase, Phase::Starting | Phase::Running { .. })
    }

    /// Starts `plan`, forgetting the last run's curves.
    pub fn begin(&mut self, plan: TrainPlan) {
        *self = Self::new(self.plan.clone(), self.search_trials);
        self.phase = Phase::Starting;
        self.effects.push(Effect::Train(plan));
    }

    /// Takes in what the background training reported.
    pub fn receive(&mut self, message: TrainMessage) {
        match message {
            TrainMessage::Started(start) => {
                self.start = Some(*start);
                if self.phase == Phase::Starting {
                    self.phase = Phase::Running { cancelling: false };
                }
            }
            TrainMessage::Progress(event) => self.progress_event(event),
            TrainMessage::Finished(summary) => {
                self.summary = Some(*summary);
                self.phase = Phase::Finished;
            }
            TrainMessage::Cancelled => self.phase = Phase::Cancelled,
            TrainMessage::Failed(error) => self.phase = Phase::Failed(error),
        }
    }

    fn progress_event(&mut self, event: TrainEvent) {
        match event {
            TrainEvent::Epoch { job, max_epochs, losses } => {
                let index = self.model_index(job, max_epochs);
                self.models[index].curves.push(losses);
                if !self.chosen {
                    self.shown = index;
                }
            }
            TrainEvent::ModelDone { job, best, .. } => {
                let max_epochs = self.start.as_ref().map_or(0, |s| s.settings.max_epochs);
                let index = self.model_index(job, max_epochs);
                self.models[index].kept = Some(best);
            }
            TrainEvent::TrialDone(trial) => self.trials.push(trial),
            // A trial trains one model per participant's fold.
            TrainEvent::Resumed { done } => {
                let folds = self.start.as_ref().map_or(0, |start| start.participants);
                self.resumed += done.len() * folds;
            }
            TrainEvent::RepetitionsResumed { done } => self.resumed += done.len(),
        }
    }

    fn model_index(&mut self, job: JobId, max_epochs: usize) -> usize {
        if let Some(index) = self.models.iter().position(|m| m.job == job) {
            return index;
        }
        self.models.push(ModelCurves { job, max_epochs, curves: Vec::new(), kept: None });
        self.models.len() - 1
    }

    fn choose(&mut self, forward: bool) {
        let count = self.models.len();
        if count == 0 {
            return;
        }
        self.chosen = true;
        self.shown =
            if forward { (self.shown + 1) % count } else { (self.shown + count - 1) % count };
    }

    fn can(&self, action: Action) -> bool {
        match action {
            Action::Start | Action::StartSearch => !self.running(),
            Action::Cancel => matches!(self.phase, Phase::Running { cancelling: false }),
            Action::OpenInEvaluate => self.finished_run().is_some(),
            Action::SelectNext | Action::SelectPrevious => self.models.len() > 1,
            _ => false,
        }
    }
}

impl View for TrainState {
    fn keys(&self) -> Vec<Binding> {
        keymap::enabled_by(TRAIN, |action| self.can(action))
    }

    fn update(&mut self, action: Action) -> Outcome {
        if !self.can(action) {
            return Outcome::Ignored;
        }
        match action {
            Action::Start => self.begin(self.plan.clone()),
            Action::StartSearch => self.begin(self.plan.with_search(self.search_trials)),
            Action::Cancel => {
                self.phase = Phase::Running { cancelling: true };
                self.effects.push(Effect::CancelTraining);
            }
            Action::SelectNext => self.choose(true),
            Action::SelectPrevious => self.choose(false),
            // The application opens the Evaluate view on the run.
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
    use std::path::PathBuf;

    use super::*;
    use crate::app::jobs::training::OutFolder;
    use crate::mapping::config::{HyperParams, Target};
    use crate::mapping::run::RunSettings;
    use crate::reactions::features::Stride;

    fn plan() -> TrainPlan {
        TrainPlan {
            sessions: vec![PathBuf::from("sessions")],
            stride: Stride::DEFAULT,
            settings: RunSettings {
                repetitions: 1,
                max_epochs: 4,
                ..RunSettings::paper(Target::Reward, 0)
            },
            out: OutFolder::FirstFreeIn(PathBuf::from("runs")),
        }
    }

    fn epoch(job: &JobId, epoch: usize, test: f64) -> TrainMessage {
        let losses = EpochLosses {
            epoch,
            train: (epoch > 0).then_some(1.0),
            test: Some(test),
            validation: None,
        };
        TrainMessage::Progress(TrainEvent::Epoch { job: job.clone(), max_epochs: 4, losses })
    }

    fn start() -> RunStart {
        RunStart {
            out: PathBuf::from("runs/train-1"),
            data: "simulated".to_owned(),
            simulated: true,
            sessions: 9,
            participants: 3,
            settings: plan().settings,
            hyper_params: Some(HyperParams::paper()),
            models: 1,
            notes: Vec::new(),
        }
    }

    fn started(state: &mut TrainState) {
        state.receive(TrainMessage::Started(Box::new(start())));
    }

    #[test]
    fn enter_asks_for_the_training_and_cancel_only_while_it_runs() {
        let mut state = TrainState::new(plan(), 3);
        assert_eq!(state.update(Action::Cancel), Outcome::Ignored);
        assert_eq!(state.update(Action::Start), Outcome::Used);
        let effects = state.take_effects();
        assert!(matches!(effects.as_slice(), [Effect::Train(asked)] if *asked == plan()));
        assert_eq!(state.update(Action::Start), Outcome::Ignored, "one run at a time");
        started(&mut state);
        assert_eq!(state.update(Action::Cancel), Outcome::Used);
        assert!(matches!(state.take_effects().as_slice(), [Effect::CancelTraining]));
        state.receive(TrainMessage::Cancelled);
        assert_eq!(state.phase(), &Phase::Cancelled);
        assert!(state.finished_run().is_none());
    }

    #[test]
    fn a_search_asks_for_the_same_plan_with_trials() {
        let mut state = TrainState::new(plan(), 3);
        state.update(Action::StartSearch);
        let effects = state.take_effects();
        let [Effect::Train(asked)] = effects.as_slice() else { panic!("{effects:?}") };
        assert_eq!(asked.settings.search_trials, Some(3));
        assert_eq!(asked.sessions, plan().sessions);
    }

    #[test]
    fn epochs_make_curves_and_progress_and_the_best_epoch_is_the_lowest_test_loss() {
        let mut state = TrainState::new(plan(), 3);
        state.update(Action::Start);
        started(&mut state);
        let job = JobId { repetition: Some(0), ..JobId::default() };
        for (e, test) in [(0, 1.2), (1, 0.9), (2, 1.0)] {
            state.receive(epoch(&job, e, test));
        }
        let shown = state.shown().unwrap();
        assert_eq!((shown.curves.len(), shown.best_epoch()), (3, Some(1)));
        assert_eq!(state.progress(), Some((2, 4)));
        let best = shown.curves[1];
        state.receive(TrainMessage::Progress(TrainEvent::ModelDone {
            job,
            best,
            baseline: None,
            test_baseline: None,
        }));
        assert_eq!(state.progress(), Some((4, 4)), "an early stop leaves nothing to wait for");
    }

    #[test]
    fn models_a_resumed_run_found_done_count_in_its_progress() {
        let mut state = TrainState::new(plan(), 3);
        state.update(Action::Start);
        state.receive(TrainMessage::Started(Box::new(RunStart {
            settings: RunSettings { search_trials: Some(2), ..plan().settings },
            models: 2 * 3 + 1,
            ..start()
        })));
        // The search's first trial (3 folds) was done before the cancel.
        state.receive(TrainMessage::Progress(TrainEvent::Resumed { done: vec![0] }));
        assert_eq!((state.progress(), state.models_done()), (Some((12, 28)), 3));
        state.receive(TrainMessage::Progress(TrainEvent::RepetitionsResumed { done: vec![0] }));
        assert_eq!((state.progress(), state.models_done()), (Some((16, 28)), 4));
    }
}
