//! The paper's experiments on trained mappings and recorded sessions (spec:
//! INFERENCE.md): H1 (reward ranking from holdout reactions), the prior-robustness curves
//! of Appx. I, the human-proxy scores, the null control, H2 (online learning from novel
//! simulated observers) and H3 ([`robot`]: robot sorting trajectories ranked by the
//! positivity of reactions). Each computes a result the command line prints and writes
//! as a Markdown report.
//!
//! One file per experiment: `ranking` (H1, on the `holdout` evidence), `priors`, `proxy`,
//! `null`, `online` (H2), [`robot`] (H3) and [`paper`] (all of them on simulated
//! cohorts); `report` writes the Markdown with the `figure`s it links.

mod figure;
mod holdout;
mod null;
mod online;
pub mod paper;
mod priors;
mod proxy;
mod ranking;
mod report;
pub mod robot;

use std::path::{Path, PathBuf};

pub use holdout::{Evidence, HoldoutEvidence, holdout_evidence};
pub use null::{NULL_ALPHA, NullSettings, null_control, null_verdict};
pub use online::{
    AgentOutcome, Observers, OnlineEvaluation, OnlineSpec, PAPER_ONLINE, PaperOnline,
    novel_observers, online_experiment, online_report, trial_csv,
};
pub use priors::{
    CurvePoint, Prior, PriorCurve, PriorSettings, curves_csv, paper_priors, prior_curves,
    soft_truth,
};
pub use proxy::{Masking, ProxyOutcome, ProxyScore, answer_ranking, answer_tau, score_proxies};
pub use ranking::{RankingOutcome, SubjectTau, TauAtEvents, rank_holdouts};
pub use report::{RankingReport, Report, priors_report, proxy_report, rank_run, ranking_report};

use crate::inference::InferenceError;
use crate::mapping::MappingError;
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::dataset::EpisodeKey;
use crate::mapping::run::{RUN_FILE, RunSpec};
use crate::mapping::search::final_path;
use crate::session::SessionError;

/// Why an experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("final model {repetition}: {message}")]
    Model { repetition: usize, message: String },
    #[error(
        "subject {}'s holdout episode {} is not among the sessions given (pass the sessions \
         the run was trained on)",
        .0.subject, .0.episode
    )]
    MissingEpisode(EpisodeKey),
    #[error("no holdout episode has an event to infer from")]
    NoEvidence,
    #[error("{path}: {message}")]
    Run { path: PathBuf, message: String },
    #[error("drawing the figure `{title}`: {message}")]
    Figure { title: String, message: String },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error(transparent)]
    Mapping(#[from] MappingError),
    #[error(transparent)]
    Inference(#[from] InferenceError),
    #[error(transparent)]
    Session(#[from] SessionError),
    #[error(transparent)]
    Robot(#[from] robot::RobotError),
    #[error("the observers: {0}")]
    Observers(String),
    #[error(transparent)]
    Online(#[from] crate::online::OnlineError),
}

/// A finished `train` output folder: what it trained on and its final models.
pub struct TrainedRun {
    pub dir: PathBuf,
    pub spec: RunSpec,
    /// Repetition r at index r.
    pub models: Vec<Checkpoint>,
}

impl TrainedRun {
    /// Reads `run.json` and every final model of `dir`.
    pub fn open(dir: &Path) -> Result<Self, ExperimentError> {
        let run_file = dir.join(RUN_FILE);
        let run_error = |message: String| ExperimentError::Run { path: run_file.clone(), message };
        let text = std::fs::read_to_string(&run_file).map_err(|e| {
            run_error(format!("cannot read it ({e}); --model takes a `train` output folder"))
        })?;
        let spec: RunSpec = serde_json::from_str(&text)
            .map_err(|e| run_error(format!("not a training run: {e}")))?;
        let models = (0..spec.settings.repetitions)
            .map(|repetition| {
                let path = final_path(dir, repetition);
                if !path.exists() {
                    return Err(ExperimentError::Run {
                        path,
                        message: "this final model is not trained yet: finish the run first \
                                  (run the same `train` command again)"
                            .to_owned(),
                    });
                }
                Ok(Checkpoint::load(&path)?)
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { dir: dir.to_owned(), spec, models })
    }
}
