//! Training a reaction mapping in the background: what is trained ([`TrainPlan`]), what
//! the work reports ([`TrainMessage`]), and [`run_training`], the work itself, which
//! writes a normal run folder (`mapping::run`) and reports every epoch.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::mapping::MappingError;
use crate::mapping::config::HyperParams;
use crate::mapping::run::{
    Prepared, RunSettings, RunSpec, RunSummary, execute, fit_cohort, paper_hyper_params, prepare,
};
use crate::mapping::train::{Monitor, TrainEvent};
use crate::reactions::features::Stride;
use crate::session::SessionSet;

/// Where a run is written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutFolder {
    /// This folder (continued when it holds the same run, as `empathic train` does).
    Given(PathBuf),
    /// The first of `DIR/train-1`, `DIR/train-2`, ... that does not exist yet.
    FirstFreeIn(PathBuf),
}

/// What a training run trains on and how.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainPlan {
    /// Session folders or sessions folders.
    pub sessions: Vec<PathBuf>,
    pub stride: Stride,
    pub settings: RunSettings,
    pub out: OutFolder,
}

impl TrainPlan {
    /// The same plan as a random search over `trials` sets first.
    pub fn with_search(&self, trials: usize) -> Self {
        let mut plan = self.clone();
        plan.settings.search_trials = Some(trials);
        plan.settings.ablation = None;
        plan
    }
}

/// What the background training reports.
#[derive(Debug, Clone)]
pub enum TrainMessage {
    /// The cohort is built and the run folder prepared.
    Started(Box<RunStart>),
    /// An epoch, a model or a trial finished.
    Progress(TrainEvent),
    Finished(Box<RunSummary>),
    /// Stopped by the cancel key; what finished is saved in the folder.
    Cancelled,
    Failed(String),
}

/// A run as it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStart {
    pub out: PathBuf,
    /// What the data is (simulated reactions say so).
    pub data: String,
    pub simulated: bool,
    pub sessions: usize,
    pub participants: usize,
    pub settings: RunSettings,
    /// The set the final models train with; `None` while a search chooses it.
    pub hyper_params: Option<HyperParams>,
    /// Models the run trains: a model per trial and participant fold, then the finals.
    pub models: usize,
    /// Lines about sessions and participants left out.
    pub notes: Vec<String>,
}

/// Trains `plan` as `empathic train` does, reporting to `send`: the cohort from the
/// sessions (participants short of sessions left out, each said), the run folder
/// prepared (a finished one of the same run is reported as it is), every epoch, model
/// and trial, then the summary; `cancel` stops it at the next epoch.
pub fn run_training(plan: &TrainPlan, send: &(dyn Fn(TrainMessage) + Sync), cancel: &AtomicBool) {
    let message = match train_plan(plan, send, cancel) {
        Ok(summary) => TrainMessage::Finished(Box::new(summary)),
        Err(MappingError::Cancelled) => TrainMessage::Cancelled,
        Err(error) => TrainMessage::Failed(crate::report::one_line(&error)),
    };
    send(message);
}

fn train_plan(
    plan: &TrainPlan,
    send: &(dyn Fn(TrainMessage) + Sync),
    cancel: &AtomicBool,
) -> Result<RunSummary, MappingError> {
    let set = SessionSet::open(&plan.sessions)
        .map_err(|error| MappingError::Protocol(crate::report::one_line(&error)))?;
    let (mut cohort, skipped) = set.mapping_cohort(plan.stride);
    let mut notes: Vec<String> =
        skipped.iter().map(|reason| format!("left out: {reason}")).collect();
    if cohort.episodes.is_empty() {
        return Err(MappingError::Protocol(format!(
            "no session in {} is usable for training",
            paths_text(&plan.sessions)
        )));
    }
    fit_cohort(&mut cohort, &plan.settings, &mut notes)?;
    let spec = RunSpec::new(&cohort, plan.settings.clone());
    let out = match &plan.out {
        OutFolder::Given(dir) => dir.clone(),
        OutFolder::FirstFreeIn(dir) => first_free(dir),
    };
    let prepared = prepare(&out, &spec)?;
    let participants = participants(&spec);
    let settings = &spec.settings;
    let hyper_params =
        if settings.search_trials.is_some() { None } else { Some(paper_hyper_params(settings)?) };
    send(TrainMessage::Started(Box::new(RunStart {
        out: out.clone(),
        data: cohort.provenance.statement(),
        simulated: cohort.provenance.simulated(),
        sessions: spec.episodes.len(),
        participants,
        settings: settings.clone(),
        hyper_params,
        models: model_count(settings, participants),
        notes,
    })));
    if let Prepared::Finished(summary) = prepared {
        return Ok(*summary);
    }
    let sink = |event: TrainEvent| send(TrainMessage::Progress(event));
    let monitor = Monitor::new(&sink, Some(cancel));
    execute(&cohort, &spec, &out, &monitor)
}

/// The participants a run's sessions come from.
pub fn participants(spec: &RunSpec) -> usize {
    let subjects: std::collections::BTreeSet<&str> =
        spec.episodes.iter().map(|key| key.subject.as_str()).collect();
    subjects.len()
}

/// Models a run trains: a model per trial and participant fold, then the finals.
pub fn model_count(settings: &RunSettings, participants: usize) -> usize {
    settings.search_trials.unwrap_or(0) * participants + settings.repetitions
}

/// `dir/train-N` for the first N from 1 that is not taken.
fn first_free(dir: &Path) -> PathBuf {
    (1..usize::MAX)
        .map(|n| dir.join(format!("train-{n}")))
        .find(|candidate| !candidate.exists())
        .unwrap_or_else(|| dir.join("train"))
}

fn paths_text(paths: &[PathBuf]) -> String {
    paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
}
