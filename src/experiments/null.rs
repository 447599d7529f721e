//! The null control: the H1 pipeline on simulated persons whose reactions are
//! independent of events. Its tau must be indistinguishable from 0; a significant tau
//! would mean labels leak into the features.

use std::path::Path;

use super::ranking::RankingOutcome;
use super::{ExperimentError, TrainedRun};
use crate::mapping::dataset::Cohort;
use crate::mapping::run::{Prepared, RunSettings, RunSpec, execute, prepare};
use crate::mapping::train::Monitor;
use crate::reactions::features::Stride;
use crate::reactions::observer::{Difficulty, Population};
use crate::robotaxi::episode::STUDY_STEPS_PER_SECOND;
use crate::session::SessionSet;
use crate::session::simulated::{CohortSpec, EPISODES_PER_PERSON, EpisodeChoice, generate};

/// The significance level below which the null control fails.
pub const NULL_ALPHA: f64 = 0.05;

/// What the null cohort is and how its mappings are trained.
#[derive(Debug, Clone, PartialEq)]
pub struct NullSettings {
    pub subjects: usize,
    /// Fresh episodes of the study agent the persons watch (3 each, cyclically).
    pub episodes: usize,
    /// Steps per episode.
    pub steps: u32,
    /// Seeds the population, the episodes and the training run.
    pub seed: u64,
    pub stride: Stride,
    pub training: RunSettings,
}

/// Whether a null cohort's H1 outcome shows no signal: one-sided Wilcoxon p at least
/// [`NULL_ALPHA`].
pub fn null_verdict(outcome: &RankingOutcome) -> String {
    match outcome.wilcoxon_p {
        Some(p) if p < NULL_ALPHA => format!(
            "FAILED: mean tau {:.3} is significantly above 0 (one-sided Wilcoxon p = {p:.4} < \
             {NULL_ALPHA}) on reactions independent of events: labels may leak into the features",
            outcome.mean_tau
        ),
        Some(p) => format!(
            "passed: mean tau {:.3} is indistinguishable from 0 (one-sided Wilcoxon p = {p:.4} \
             >= {NULL_ALPHA})",
            outcome.mean_tau
        ),
        None => "passed: every subject's tau is exactly 0".to_owned(),
    }
}

/// Generates the null cohort into `out/sessions` (kept if already there), trains into
/// `out/run` (continuing an interrupted run), and returns the run with its cohort.
pub fn null_control(
    settings: &NullSettings,
    out: &Path,
    monitor: &Monitor<'_>,
) -> Result<(TrainedRun, Cohort), ExperimentError> {
    let spec = CohortSpec {
        subjects: settings.subjects,
        episodes: EpisodeChoice::Played {
            count: settings.episodes,
            seed: settings.seed,
            steps: settings.steps,
        },
        per_person: EPISODES_PER_PERSON,
        population: Population::new(settings.seed, Difficulty::Null),
        steps_per_second: STUDY_STEPS_PER_SECOND,
    };
    simulate_and_train(&spec, settings.stride, &settings.training, out, monitor)
}

/// Generates the simulated cohort `spec` into `out/sessions` (kept if already there),
/// trains `training` on it into `out/run` (continuing an interrupted run), and returns
/// the run with its cohort.
pub fn simulate_and_train(
    spec: &CohortSpec,
    stride: Stride,
    training: &RunSettings,
    out: &Path,
    monitor: &Monitor<'_>,
) -> Result<(TrainedRun, Cohort), ExperimentError> {
    let cohort = simulate_cohort(spec, stride, out)?;
    let run_dir = out.join("run");
    let spec = RunSpec::new(&cohort, training.clone());
    if !matches!(prepare(&run_dir, &spec)?, Prepared::Finished(_)) {
        execute(&cohort, &spec, &run_dir, monitor)?;
    }
    Ok((TrainedRun::open(&run_dir)?, cohort))
}

/// The simulated cohort `spec` in `out/sessions`, generated first when not there. It is
/// generated beside and renamed into place, so an interrupted generation (a killed
/// cluster task) never leaves a partial cohort that a later run would train on.
pub fn simulate_cohort(
    spec: &CohortSpec,
    stride: Stride,
    out: &Path,
) -> Result<Cohort, ExperimentError> {
    let sessions = out.join("sessions");
    if !sessions.exists() {
        let partial = out.join("sessions.partial");
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| ExperimentError::Io { path, source }
        };
        if partial.exists() {
            std::fs::remove_dir_all(&partial).map_err(io(&partial))?;
        }
        generate(spec, &partial)?;
        std::fs::rename(&partial, &sessions).map_err(io(&sessions))?;
    }
    Ok(SessionSet::open(&[sessions])?.mapping_cohort(stride).0)
}
