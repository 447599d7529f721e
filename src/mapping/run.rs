//! A whole training run into one output folder: the optional random search, the final
//! models, every model's loss curves and a summary. A run can be interrupted and
//! continued; results are never overwritten.
//!
//! ```text
//! OUT/run.json                      what the run is (checked when it is continued)
//! OUT/search.jsonl                  with a search: header, then one line per trial
//! OUT/trials/trial-NNNN.json        a trial run alone by a job-array task (`--trial`)
//! OUT/slurm/                        job scripts, the recorded command and logs (`--slurm`)
//! OUT/final_R.safetensors, .json    final model R and its sidecar
//! OUT/curves.csv                    every model's losses per epoch
//! OUT/summary.json                  written last: the run is finished
//! ```

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::MappingError;
use super::checkpoint::FORMAT_VERSION;
use super::config::{Ablation, HyperParams, RawHyperParams, Target};
use super::dataset::{Cohort, EpisodeKey, Provenance};
use super::loss::{LossUsed, LossWeights};
use super::search::{
    FinalModel, SearchOutcome, SearchSettings, SearchSpace, TrialResult, recorded_trials, search,
    train_final,
};
use super::train::{EpochLosses, JobId, Monitor, TrainingRecord};

pub const RUN_FILE: &str = "run.json";
pub const SEARCH_FILE: &str = "search.jsonl";
pub const CURVES_FILE: &str = "curves.csv";
pub const SUMMARY_FILE: &str = "summary.json";
/// Trials saved one per file by job-array tasks, before a merge takes them.
pub const TRIALS_DIR: &str = "trials";
/// Job scripts, the recorded command and the tasks' logs of a run spread over Slurm.
pub const SLURM_DIR: &str = "slurm";

/// What a run does; with the cohort's episodes and provenance, what `run.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSettings {
    pub target: Target,
    /// Seeds the holdout, the splits, every initialisation and the search's draws.
    pub seed: u64,
    /// Random-search trials before the final models; `None`: the paper's best set.
    pub search_trials: Option<usize>,
    /// Final models, each with its own test half and seed (the paper: 4).
    pub repetitions: usize,
    pub max_epochs: usize,
    pub patience: Option<usize>,
    /// An ablation of Appx. F.3 applied to the paper's set (runs without search only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ablation: Option<Ablation>,
}

impl RunSettings {
    /// The paper's protocol for `target`: no search, 4 repetitions, its epochs and patience.
    pub fn paper(target: Target, seed: u64) -> Self {
        let paper = RawHyperParams::paper();
        Self {
            target,
            seed,
            search_trials: None,
            repetitions: 4,
            max_epochs: paper.max_epochs,
            patience: paper.patience,
            ablation: None,
        }
    }
}

/// The identity of a run: a folder holding another run is never written to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub format_version: u32,
    pub tool_version: String,
    pub settings: RunSettings,
    pub stride: usize,
    pub episodes: Vec<EpisodeKey>,
    pub data: Provenance,
}

impl RunSpec {
    pub fn new(cohort: &Cohort, settings: RunSettings) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            tool_version: env!("CARGO_PKG_VERSION").to_owned(),
            settings,
            stride: cohort.stride,
            episodes: cohort.keys(),
            data: cohort.provenance.clone(),
        }
    }
}

/// The state an output folder was found in.
#[derive(Debug)]
pub enum Prepared {
    /// A new run (the folder was created or empty; `run.json` is now written).
    Fresh,
    /// The same run, interrupted: finished trials and models are kept.
    Continued,
    /// The same run, already finished.
    Finished(Box<RunSummary>),
}

/// One final model in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalSummary {
    pub repetition: usize,
    /// The checkpoint's file name in the output folder.
    pub checkpoint: String,
    pub seed: u64,
    /// The epoch kept (lowest test loss) and the epochs run.
    pub best_epoch: usize,
    pub epochs: usize,
    pub test: f64,
    pub test_baseline: Option<f64>,
    /// The score on the holdout episodes at the kept epoch.
    pub holdout: Option<f64>,
    pub holdout_baseline: Option<f64>,
    /// The objective really trained.
    #[serde(default)]
    pub loss: Option<LossUsed>,
    /// Classes of the test half or holdout that its training set lacks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unseen_classes: Vec<String>,
}

/// The search in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSummary {
    pub trials: usize,
    pub best_trial: usize,
    pub best_mean_validation: f64,
    /// Mean over the best trial's folds of the validation baselines.
    pub best_mean_baseline: Option<f64>,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub tool_version: String,
    /// What the data is; for simulated reactions it says so, with seed and difficulty.
    pub data_statement: String,
    pub data: Provenance,
    pub target: Target,
    /// What the losses measure (lower is better).
    pub score: String,
    /// For task-statistic targets: what the paper found, to read the numbers against.
    pub caveat: Option<String>,
    pub search: Option<SearchSummary>,
    /// The set the final models were trained with.
    pub hyper_params: HyperParams,
    pub final_models: Vec<FinalSummary>,
    pub mean_test: f64,
    pub mean_holdout: Option<f64>,
    pub mean_holdout_baseline: Option<f64>,
    /// The objective the final models really trained (first lines of the summary).
    #[serde(default)]
    pub loss_statement: String,
    /// What the numbers must be read with: settings the data overrode, classes missing
    /// from training, incomplete sessions trained on.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// What the paper reports for the task statistics (Appx. J).
pub const STATISTICS_CAVEAT: &str = "preliminary (paper Appx. J): the paper's models of \
    task statistics all overfit: test and validation losses rose as soon as the training \
    loss fell and never went below the baseline of predicting the label mean (time \
    aliasing: neighbouring steps have near-identical windows and different labels); \
    compare the holdout loss with its baseline";

fn file_error(path: &Path, message: impl Into<String>) -> MappingError {
    MappingError::File { path: path.to_owned(), message: message.into() }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> MappingError + '_ {
    move |source| MappingError::Io { path: path.to_owned(), source }
}

/// Writes `bytes` to a new file `path` through a temporary file and a rename, so a
/// reader never sees half of it; an existing `path` is an error.
fn write_new(path: &Path, bytes: &[u8]) -> Result<(), MappingError> {
    if path.exists() {
        return Err(file_error(path, "exists already; results are never overwritten"));
    }
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let temporary = path.with_file_name(format!(".{name}.partial"));
    let mut file = std::fs::File::create(&temporary).map_err(io_error(&temporary))?;
    file.write_all(bytes).map_err(io_error(&temporary))?;
    file.sync_all().map_err(io_error(&temporary))?;
    std::fs::rename(&temporary, path).map_err(io_error(path))
}

fn to_json<T: Serialize>(value: &T, path: &Path) -> Result<Vec<u8>, MappingError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| file_error(path, e.to_string()))?;
    Ok((text + "\n").into_bytes())
}

/// The path of the first field in which two JSON values differ (`settings.max_epochs`).
fn first_difference(found: &serde_json::Value, wanted: &serde_json::Value) -> Option<String> {
    if found == wanted {
        return None;
    }
    let (Some(found), Some(wanted)) = (found.as_object(), wanted.as_object()) else {
        return Some(String::new());
    };
    let keys = wanted.keys().chain(found.keys().filter(|key| !wanted.contains_key(*key)));
    for key in keys {
        let null = serde_json::Value::Null;
        let (a, b) = (found.get(key).unwrap_or(&null), wanted.get(key).unwrap_or(&null));
        if let Some(inner) = first_difference(a, b) {
            return Some(if inner.is_empty() { key.clone() } else { format!("{key}.{inner}") });
        }
    }
    Some(String::new())
}

/// Which session differs between the run found in `run.json` and `spec`: one whose
/// training data changed since the run began (a re-import, another clock offset), one
/// the run did not have, or one it had that is gone.
fn changed_session(found: &serde_json::Value, spec: &RunSpec) -> Option<String> {
    let before = found.get("data")?.get("sources")?.as_array()?;
    let field = |source: &serde_json::Value, name: &str| {
        source.get(name).and_then(serde_json::Value::as_str).unwrap_or_default().to_owned()
    };
    for source in &spec.data.sources {
        match before.iter().find(|old| field(old, "session") == source.session) {
            None => return Some(format!("session {} is not part of it", source.session)),
            Some(old) if field(old, "data_digest") != source.data_digest => {
                return Some(format!(
                    "session {} changed since the run began: its frames, events or annotations \
                     differ (re-imported, or another clock offset)",
                    source.session
                ));
            }
            Some(_) => {}
        }
    }
    before
        .iter()
        .map(|old| field(old, "session"))
        .find(|name| !spec.data.sources.iter().any(|source| source.session == *name))
        .map(|name| format!("its session {name} is not among the sessions given"))
}

/// Makes `out` ready for the run `spec`: creates it (or takes it empty) and writes
/// `run.json`, or finds the same run there to continue or already finished. A folder
/// holding anything else is refused.
pub fn prepare(out: &Path, spec: &RunSpec) -> Result<Prepared, MappingError> {
    let run_file = out.join(RUN_FILE);
    if run_file.exists() {
        let text = std::fs::read_to_string(&run_file).map_err(io_error(&run_file))?;
        let found: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| file_error(&run_file, e.to_string()))?;
        let wanted =
            serde_json::to_value(spec).map_err(|e| file_error(&run_file, e.to_string()))?;
        if found != wanted {
            let difference = changed_session(&found, spec).unwrap_or_else(|| {
                format!("`{}` differs", first_difference(&found, &wanted).unwrap_or_default())
            });
            return Err(file_error(
                &run_file,
                format!(
                    "this folder holds another run ({difference}); results are never \
                     overwritten: choose another output folder"
                ),
            ));
        }
        let summary_file = out.join(SUMMARY_FILE);
        if !summary_file.exists() {
            return Ok(Prepared::Continued);
        }
        let text = std::fs::read_to_string(&summary_file).map_err(io_error(&summary_file))?;
        let summary =
            serde_json::from_str(&text).map_err(|e| file_error(&summary_file, e.to_string()))?;
        return Ok(Prepared::Finished(Box::new(summary)));
    }
    if out.exists() {
        let mut entries = std::fs::read_dir(out).map_err(io_error(out))?;
        if entries.next().is_some() {
            return Err(file_error(
                out,
                "the folder exists and holds no training run (no run.json); results are \
                 never overwritten: choose another output folder",
            ));
        }
    } else {
        std::fs::create_dir_all(out).map_err(io_error(out))?;
    }
    write_new(&run_file, &to_json(spec, &run_file)?)?;
    Ok(Prepared::Fresh)
}

/// Checks the run's settings and fits the cohort to them, before anything is written:
/// leaves out the episodes too short for the run's largest window, then the participants
/// left with too few episodes for the protocol. `notes` gets a line for each left out,
/// saying why, also when what is left cannot be trained (they explain the error).
pub fn fit_cohort(
    cohort: &mut Cohort,
    settings: &RunSettings,
    notes: &mut Vec<String>,
) -> Result<(), MappingError> {
    if settings.repetitions == 0 {
        return Err(MappingError::BadSetting {
            setting: "repetitions",
            value: "0".to_owned(),
            expected: "at least 1",
        });
    }
    // The search draws sets with the same epochs and patience: this checks them too.
    let paper = paper_hyper_params(settings)?;
    let frames = match search_settings(cohort, settings) {
        Some(search) => {
            if search.trials == 0 {
                return Err(MappingError::BadSetting {
                    setting: "search_trials",
                    value: "0".to_owned(),
                    expected: "at least 1, or absent",
                });
            }
            search.space.max_before + search.space.max_after + 1
        }
        None => paper.window().frames(),
    };
    notes.extend(cohort.leave_out_shorter_than(frames));
    if cohort.episodes.is_empty() {
        return Err(MappingError::Protocol(format!(
            "no session has the {frames} pooled frames of a window at stride {}: use a smaller \
             --stride",
            cohort.stride
        )));
    }
    notes.extend(cohort.keep_complete_participants()?);
    Ok(())
}

/// The hyper-parameters of the paper's best set for these settings, ablated if asked.
pub fn paper_hyper_params(settings: &RunSettings) -> Result<HyperParams, MappingError> {
    let raw = RawHyperParams {
        max_epochs: settings.max_epochs,
        patience: settings.patience,
        target: settings.target,
        ..RawHyperParams::paper()
    };
    settings.ablation.map_or(raw.clone(), |ablation| ablation.apply(raw)).check()
}

/// The search space for a cohort: windows over the reaction timing at its frame rate.
pub fn search_space(cohort: &Cohort, settings: &RunSettings) -> SearchSpace {
    let pooled_hz = cohort.pooled_rate().unwrap_or(crate::reactions::observer::FPS);
    let fps = pooled_hz * cohort.stride.max(1) as f64;
    SearchSpace {
        max_epochs: settings.max_epochs,
        patience: settings.patience,
        target: settings.target,
        ..SearchSpace::for_stride(cohort.stride, fps)
    }
}

/// The run's random search, `None` when it trains the paper's set without one.
pub fn search_settings(cohort: &Cohort, settings: &RunSettings) -> Option<SearchSettings> {
    settings.search_trials.map(|trials| SearchSettings {
        trials,
        seed: settings.seed,
        space: search_space(cohort, settings),
    })
}

/// Runs (or continues) the run of `spec` in `out` (after [`prepare`]): the search if
/// asked, the final models with the best set (or the paper's), then `curves.csv` and
/// `summary.json`.
pub fn execute(
    cohort: &Cohort,
    spec: &RunSpec,
    out: &Path,
    monitor: &Monitor<'_>,
) -> Result<RunSummary, MappingError> {
    let settings = &spec.settings;
    let outcome = match search_settings(cohort, settings) {
        Some(search_settings) => {
            Some(search(cohort, &search_settings, &out.join(SEARCH_FILE), monitor)?)
        }
        None => None,
    };
    let hp = match outcome.as_ref().and_then(SearchOutcome::best_trial) {
        Some(best) => best.hyper_params.clone(),
        None => paper_hyper_params(settings)?,
    };
    let models = train_final(cohort, &hp, settings.seed, settings.repetitions, out, monitor)?;
    let curves = curves_csv(outcome.as_ref(), &models);
    let curves_path = out.join(CURVES_FILE);
    // Only a run stopped between this file and the summary leaves one behind; it is
    // derived from the saved results, so it is written again from them.
    if curves_path.exists() {
        std::fs::remove_file(&curves_path).map_err(io_error(&curves_path))?;
    }
    write_new(&curves_path, curves.as_bytes())?;
    let summary = summarise(cohort, settings, outcome.as_ref(), hp, &models);
    let summary_path = out.join(SUMMARY_FILE);
    write_new(&summary_path, &to_json(&summary, &summary_path)?)?;
    Ok(summary)
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, count) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (count > 0).then(|| sum / count as f64)
}

fn summarise(
    cohort: &Cohort,
    settings: &RunSettings,
    outcome: Option<&SearchOutcome>,
    hyper_params: HyperParams,
    models: &[FinalModel],
) -> RunSummary {
    let final_models: Vec<FinalSummary> = models
        .iter()
        .enumerate()
        .filter_map(|(repetition, model)| {
            let record = model.checkpoint.meta.training.as_ref()?;
            let best = record.best()?;
            Some(FinalSummary {
                repetition,
                checkpoint: file_name(&model.path),
                seed: record.seed,
                best_epoch: record.best_epoch,
                epochs: record.curves.last().map_or(0, |losses| losses.epoch),
                test: best.test.unwrap_or(f64::NAN),
                test_baseline: record.test_baseline,
                holdout: best.validation,
                holdout_baseline: record.baseline,
                loss: record.loss.clone(),
                unseen_classes: record.unseen_classes.clone(),
            })
        })
        .collect();
    let search = outcome.and_then(|outcome| {
        let best = outcome.best_trial()?;
        Some(SearchSummary {
            trials: outcome.trials.len(),
            best_trial: best.trial,
            best_mean_validation: best.mean_validation,
            best_mean_baseline: mean(best.folds.iter().filter_map(|f| f.record.baseline)),
        })
    });
    let weights = LossWeights { lambda1: hyper_params.lambda1, lambda2: hyper_params.lambda2 };
    let mut losses: Vec<String> =
        final_models.iter().filter_map(|m| m.loss.as_ref()).map(ToString::to_string).collect();
    losses.dedup();
    let loss_statement = match losses.as_slice() {
        [one] => one.clone(),
        _ => losses.join("; "),
    };
    let mut warnings: Vec<String> =
        final_models.iter().filter_map(|m| m.loss.as_ref()?.overrides(weights)).take(1).collect();
    for model in final_models.iter().filter(|m| !m.unseen_classes.is_empty()) {
        warnings.push(format!(
            "{}: its test half or holdout has {} events but its training set has none, so \
             those losses say little (the baselines leave them out)",
            model.checkpoint,
            model.unseen_classes.join(", ")
        ));
    }
    let test_every = hyper_params.schedule.test_every;
    for model in final_models.iter().filter(|m| m.best_epoch == 0) {
        let why = if hyper_params.max_epochs <= test_every {
            format!(
                "the schedule scores the test loss every {test_every} epochs from epoch 0, so \
                 of {} epochs only the untrained network was scored: train {} or more",
                hyper_params.max_epochs,
                test_every + 1
            )
        } else {
            "no trained epoch scored a lower test loss than the untrained network".to_owned()
        };
        warnings.push(format!("{}: kept epoch 0, the UNTRAINED network: {why}", model.checkpoint));
    }
    for source in &cohort.provenance.sources {
        if let Some(reason) = &source.incomplete {
            warnings.push(format!(
                "session {} was trained on though incomplete (--include-aborted): {reason}",
                source.session
            ));
        }
    }
    RunSummary {
        loss_statement,
        warnings,
        tool_version: env!("CARGO_PKG_VERSION").to_owned(),
        data_statement: cohort.provenance.statement(),
        data: cohort.provenance.clone(),
        target: settings.target,
        score: settings.target.score_name().to_owned(),
        caveat: settings.target.statistic().map(|_| STATISTICS_CAVEAT.to_owned()),
        search,
        hyper_params,
        mean_test: mean(final_models.iter().map(|m| m.test)).unwrap_or(f64::NAN),
        mean_holdout: mean(final_models.iter().filter_map(|m| m.holdout)),
        mean_holdout_baseline: mean(final_models.iter().filter_map(|m| m.holdout_baseline)),
        final_models,
    }
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into())
}

/// Header of `curves.csv`. `validation` is the validation episode for search folds and
/// the holdout for final models; `baseline` is the label baseline on that same set.
pub const CURVES_HEADER: &str =
    "phase,trial,fold,repetition,epoch,train,test,validation,baseline,test_baseline,kept";

/// Every model's losses per epoch: the search's folds, then the final models.
fn curves_csv(outcome: Option<&SearchOutcome>, models: &[FinalModel]) -> String {
    let mut out = String::from(CURVES_HEADER);
    out.push('\n');
    let number = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
    let mut rows = |phase: &str,
                    trial: Option<usize>,
                    fold: &str,
                    rep: Option<usize>,
                    record: &TrainingRecord| {
        for losses in &record.curves {
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "{phase},{},{fold},{},{},{},{},{},{},{},{}",
                trial.map_or_else(String::new, |t| t.to_string()),
                rep.map_or_else(String::new, |r| r.to_string()),
                losses.epoch,
                number(losses.train),
                number(losses.test),
                number(losses.validation),
                number(record.baseline),
                number(record.test_baseline),
                u8::from(losses.epoch == record.best_epoch),
            );
        }
    };
    for trial in outcome.map_or(&[][..], |o| &o.trials[..]) {
        for fold in &trial.folds {
            let subject = fold.record.split.target.as_deref().unwrap_or("");
            rows("search", Some(trial.trial), subject, None, &fold.record);
        }
    }
    for (repetition, model) in models.iter().enumerate() {
        if let Some(record) = &model.checkpoint.meta.training {
            rows("final", None, "", Some(repetition), record);
        }
    }
    out
}

/// One row of `curves.csv`: a model's losses after an epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveRow {
    pub job: JobId,
    pub losses: EpochLosses,
    /// Whether this epoch's weights are the ones kept.
    pub kept: bool,
}

/// A finished run as its folder holds it: what it is, every model's losses per epoch,
/// the search's trials (none without a search) and the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedRun {
    pub spec: RunSpec,
    pub curves: Vec<CurveRow>,
    pub trials: Vec<TrialResult>,
    pub summary: RunSummary,
}

impl FinishedRun {
    /// Reads the run in `out`; a folder without `run.json`, or without `summary.json` (a
    /// run not finished), is refused.
    pub fn read(out: &Path) -> Result<Self, MappingError> {
        let run_file = out.join(RUN_FILE);
        if !run_file.is_file() {
            return Err(file_error(out, "holds no training run (no run.json)"));
        }
        let summary_file = out.join(SUMMARY_FILE);
        if !summary_file.is_file() {
            return Err(file_error(out, "the run has not finished (no summary.json)"));
        }
        Ok(Self {
            spec: read_json(&run_file)?,
            curves: read_curves(&out.join(CURVES_FILE))?,
            trials: recorded_trials(&out.join(SEARCH_FILE))?,
            summary: read_json(&summary_file)?,
        })
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, MappingError> {
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    serde_json::from_str(&text).map_err(|e| file_error(path, e.to_string()))
}

/// The rows of a `curves.csv` as [`curves_csv`] writes them.
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>, MappingError> {
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    let mut lines = text.lines();
    if lines.next() != Some(CURVES_HEADER) {
        return Err(file_error(path, format!("line 1: the header is not `{CURVES_HEADER}`")));
    }
    lines
        .enumerate()
        .map(|(index, line)| {
            curve_row(line)
                .map_err(|message| file_error(path, format!("line {}: {message}", index + 2)))
        })
        .collect()
}

fn curve_row(line: &str) -> Result<CurveRow, String> {
    let fields: Vec<&str> = line.split(',').collect();
    let names: Vec<&str> = CURVES_HEADER.split(',').collect();
    let [phase, trial, fold, repetition, epoch, train, test, validation, _, _, kept] =
        fields.as_slice()
    else {
        return Err(format!("{} fields, not the header's {}", fields.len(), names.len()));
    };
    let whole = |name: &str, text: &str| {
        text.parse::<usize>().map_err(|_| format!("`{name}` {text:?} is not a whole number"))
    };
    let optional_whole =
        |name: &str, text: &str| (!text.is_empty()).then(|| whole(name, text)).transpose();
    let loss = |name: &str, text: &str| {
        (!text.is_empty())
            .then(|| text.parse::<f64>().map_err(|_| format!("`{name}` {text:?} is not a number")))
            .transpose()
    };
    let job = match *phase {
        "search" => JobId {
            trial: Some(whole("trial", trial)?),
            fold: (!fold.is_empty()).then(|| (*fold).to_owned()),
            repetition: None,
        },
        "final" => {
            JobId { trial: None, fold: None, repetition: optional_whole("repetition", repetition)? }
        }
        other => return Err(format!("`phase` {other:?} is neither search nor final")),
    };
    let kept = match *kept {
        "1" => true,
        "0" => false,
        other => return Err(format!("`kept` {other:?} is neither 0 nor 1")),
    };
    let losses = EpochLosses {
        epoch: whole("epoch", epoch)?,
        train: loss("train", train)?,
        test: loss("test", test)?,
        validation: loss("validation", validation)?,
    };
    Ok(CurveRow { job, losses, kept })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cohort_is_fitted_only_to_valid_settings() {
        let mut cohort =
            Cohort { stride: 5, episodes: Vec::new(), provenance: Provenance::default() };
        let paper = RunSettings::paper(Target::Reward, 0);
        for (settings, setting) in [
            (RunSettings { max_epochs: 0, ..paper.clone() }, "max_epochs"),
            (RunSettings { patience: Some(0), ..paper.clone() }, "patience"),
            (RunSettings { repetitions: 0, ..paper.clone() }, "repetitions"),
            (RunSettings { search_trials: Some(0), ..paper.clone() }, "search_trials"),
        ] {
            let error = fit_cohort(&mut cohort, &settings, &mut Vec::new()).unwrap_err();
            assert!(
                matches!(error, MappingError::BadSetting { setting: named, .. } if named == setting),
                "{error}"
            );
        }
        let error = fit_cohort(&mut cohort, &paper, &mut Vec::new()).unwrap_err().to_string();
        assert!(error.contains("no session has the 13 pooled frames of a window"), "{error}");
    }

    #[test]
    fn the_bundled_runs_curves_read_back_with_the_kept_epoch_of_its_summary() {
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bundled-cohort");
        let run = FinishedRun::read(&out).unwrap();
        assert_eq!(run.curves.len(), run.spec.settings.max_epochs + 1);
        let kept: Vec<usize> =
            run.curves.iter().filter(|row| row.kept).map(|row| row.losses.epoch).collect();
        assert_eq!(kept, [run.summary.final_models[0].best_epoch]);
        assert!(run.curves.iter().all(|row| row.job.repetition == Some(0)));
        assert!(run.trials.is_empty());
    }

    #[test]
    fn a_bad_curves_row_names_its_line_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(CURVES_FILE);
        let rows = format!("{CURVES_HEADER}\nfinal,,,0,0,,1.2,1.0,1.2,1.0,0\nfinal,,,0,x,,,,,,0\n");
        std::fs::write(&path, rows).unwrap();
        let error = read_curves(&path).unwrap_err().to_string();
        assert!(error.contains("curves.csv") && error.contains("line 3: `epoch` \"x\""), "{error}");
        std::fs::write(&path, "epoch,loss\n").unwrap();
        let error = read_curves(&path).unwrap_err().to_string();
        assert!(error.contains("line 1: the header"), "{error}");
        let error = FinishedRun::read(dir.path()).unwrap_err().to_string();
        assert!(error.contains("no run.json"), "{error}");
    }
}
