//! Runs of the protocol: the random search over hyper-parameters (per-subject folds,
//! trials in parallel, results streamed to a JSON Lines file and resumable from it) and
//! the final models (holdout kept out, repeated with different seeds).

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::MappingError;
use super::checkpoint::{Checkpoint, CheckpointMeta, FORMAT_VERSION};
use super::config::{HyperParams, Inputs, RawHyperParams, Schedule, Target, WindowSpec};
use super::dataset::{Cohort, EpisodeKey, Provenance};
use super::protocol::{Split, draw_holdout, final_split, search_folds};
use super::train::{JobId, Monitor, TrainEvent, Trained, TrainingRecord, train};

/// Reactions start up to 2.8 s before an event and end up to 3.6 s after it (Appx. D).
const REACTION_BEFORE_S: f64 = 2.8;
const REACTION_AFTER_S: f64 = 3.6;

/// Independent random streams of one seed, so each draw is the same whatever runs first.
#[derive(Debug, Clone, Copy)]
enum Stream {
    /// Holdout and folds.
    Protocol,
    /// A search trial's hyper-parameters and training seeds.
    Trial(usize),
    /// A final model's split and training seed.
    Repetition(usize),
}

fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(match stream {
        Stream::Protocol => 0,
        Stream::Trial(i) => 2 * i as u64 + 1,
        Stream::Repetition(r) => 2 * r as u64 + 2,
    });
    rng
}

/// Where the random search draws hyper-parameters from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSpace {
    /// Most pooled frames before the anchor (`k` is drawn from 0 to this).
    pub max_before: usize,
    /// Most pooled frames after the anchor (`l` is drawn from 0 to this).
    pub max_after: usize,
    /// Log-uniform range of the learning rate.
    pub learning_rate: (f64, f64),
    /// Uniform range of the dropout probability.
    pub dropout: (f64, f64),
    pub lambda1: Vec<f64>,
    pub lambda2: Vec<f64>,
    /// Inclusive range of the number of hidden blocks.
    pub depth: (usize, usize),
    /// Candidate widths; a draw's widths never increase with depth.
    pub widths: Vec<usize>,
    pub fau_embed: Vec<usize>,
    pub head_embed: Vec<usize>,
    pub batch_size: Vec<usize>,
    pub max_epochs: usize,
    pub patience: Option<usize>,
    /// What every drawn set predicts (not searched over).
    #[serde(default)]
    pub target: Target,
}

impl SearchSpace {
    /// The space around the paper's best set, with windows covering the reaction timing
    /// (2.8 s before to 3.6 s after an event) at `fps / stride` pooled frames per second.
    pub fn for_stride(stride: usize, fps: f64) -> Self {
        let pooled_hz = fps / stride.max(1) as f64;
        Self {
            max_before: (REACTION_BEFORE_S * pooled_hz).ceil() as usize,
            max_after: (REACTION_AFTER_S * pooled_hz).ceil() as usize,
            learning_rate: (1e-4, 1e-2),
            dropout: (0.0, 0.7),
            lambda1: vec![0.0, 0.5, 1.0, 2.0, 4.0],
            lambda2: vec![0.0, 0.5, 1.0, 2.0],
            depth: (1, 4),
            widths: vec![8, 16, 32, 64, 128, 256],
            fau_embed: vec![16, 32, 64, 128],
            head_embed: vec![16, 32, 64],
            batch_size: vec![8, 16, 32],
            max_epochs: 100,
            patience: Some(20),
            target: Target::Reward,
        }
    }

    /// Draws one set and checks it (a space whose lists are empty is an error).
    pub fn draw(&self, rng: &mut ChaCha8Rng) -> Result<HyperParams, MappingError> {
        let pick_usize = |rng: &mut ChaCha8Rng, list: &[usize], name: &str| {
            list.choose(rng).copied().ok_or_else(|| empty_list(name))
        };
        let pick_f64 = |rng: &mut ChaCha8Rng, list: &[f64], name: &str| {
            list.choose(rng).copied().ok_or_else(|| empty_list(name))
        };
        let window = WindowSpec {
            before: rng.random_range(0..=self.max_before),
            after: rng.random_range(0..=self.max_after),
        };
        let (lo, hi) = self.learning_rate;
        let learning_rate = if lo < hi { (rng.random_range(lo.ln()..hi.ln())).exp() } else { lo };
        let (lo, hi) = self.dropout;
        let dropout = if lo < hi { rng.random_range(lo..hi) } else { lo };
        let (shallow, deep) = self.depth;
        let depth = rng.random_range(shallow.min(deep)..=deep.max(shallow));
        let mut widths = (0..depth)
            .map(|_| pick_usize(rng, &self.widths, "widths"))
            .collect::<Result<Vec<_>, _>>()?;
        widths.sort_unstable_by(|a, b| b.cmp(a));
        RawHyperParams {
            window,
            fau_embed: pick_usize(rng, &self.fau_embed, "fau_embed")?,
            head_embed: pick_usize(rng, &self.head_embed, "head_embed")?,
            widths,
            dropout,
            lambda1: pick_f64(rng, &self.lambda1, "lambda1")?,
            lambda2: pick_f64(rng, &self.lambda2, "lambda2")?,
            learning_rate,
            batch_size: pick_usize(rng, &self.batch_size, "batch_size")?,
            max_epochs: self.max_epochs,
            patience: self.patience,
            schedule: Schedule::authors(),
            inputs: Inputs::Both,
            target: self.target,
        }
        .check()
    }
}

fn empty_list(name: &str) -> MappingError {
    MappingError::Protocol(format!("search space `{name}` has no candidates"))
}

/// The first line of a results file: what the search is, so a resume can check it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchHeader {
    pub format_version: u32,
    pub seed: u64,
    pub stride: usize,
    pub space: SearchSpace,
    pub holdout: Vec<EpisodeKey>,
    pub folds: Vec<Split>,
    /// Where the cohort's data came from (simulated reactions say so).
    #[serde(default)]
    pub data: Provenance,
}

/// One fold of a trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoldResult {
    /// Validation cross-entropy of the early-stopped model.
    pub validation: f64,
    pub record: TrainingRecord,
}

/// A finished trial: its set, every fold's curves, and its score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    pub trial: usize,
    pub hyper_params: HyperParams,
    pub folds: Vec<FoldResult>,
    /// Mean validation loss over the folds: the score (lower is better).
    pub mean_validation: f64,
}

/// What a search found.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOutcome {
    pub header: SearchHeader,
    /// Every trial, by trial number.
    pub trials: Vec<TrialResult>,
    /// Position in `trials` of the lowest mean validation loss (ties: lowest trial number).
    pub best: usize,
}

impl SearchOutcome {
    pub fn best_trial(&self) -> Option<&TrialResult> {
        self.trials.get(self.best)
    }
}

/// Settings of a random search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    pub trials: usize,
    pub seed: u64,
    pub space: SearchSpace,
}

/// Runs (or resumes) a random search, appending each finished trial to `results`.
///
/// Trials run in parallel on rayon's pool; each trial trains one model per subject fold,
/// the folds in parallel too.
/// A `results` file that already exists must belong to the same search (seed, stride,
/// space, holdout and folds); its finished trials are kept and skipped.
pub fn search(
    cohort: &Cohort,
    settings: &SearchSettings,
    results: &Path,
    monitor: &Monitor<'_>,
) -> Result<SearchOutcome, MappingError> {
    let header = search_header(cohort, settings)?;
    let done = finished_trials(results, &header, settings)?;
    if !done.is_empty() {
        monitor.send(TrainEvent::Resumed { done: done.iter().map(|r| r.trial).collect() });
    }
    let writer = Mutex::new(open_results(results, &header)?);
    let pending: Vec<usize> =
        (0..settings.trials).filter(|i| done.iter().all(|r| r.trial != *i)).collect();
    let fresh: Vec<TrialResult> = pending
        .par_iter()
        .map(|&trial| {
            let result = run_trial(cohort, &header, settings, trial, monitor)?;
            append(&writer, results, &result)?;
            monitor.send(TrainEvent::TrialDone(result.clone()));
            Ok(result)
        })
        .collect::<Result<_, MappingError>>()?;
    let mut trials = done;
    trials.extend(fresh);
    trials.sort_by_key(|r| r.trial);
    let best = trials
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| a.mean_validation.total_cmp(&b.mean_validation))
        .map(|(i, _)| i)
        .ok_or_else(|| MappingError::Protocol("the search ran no trial".to_owned()))?;
    Ok(SearchOutcome { header, trials, best })
}

/// What a search of `settings` on `cohort` is: its holdout and folds, drawn from its seed.
pub fn search_header(
    cohort: &Cohort,
    settings: &SearchSettings,
) -> Result<SearchHeader, MappingError> {
    let keys = cohort.keys();
    let mut protocol = stream_rng(settings.seed, Stream::Protocol);
    let holdout = draw_holdout(&keys, &mut protocol)?;
    let folds = search_folds(&keys, &holdout, &mut protocol)?;
    Ok(SearchHeader {
        format_version: FORMAT_VERSION,
        seed: settings.seed,
        stride: cohort.stride,
        space: settings.space.clone(),
        holdout,
        folds,
        data: cohort.provenance.clone(),
    })
}

/// The trials of `results` that belong to this search, by trial number; a trial run with
/// other hyper-parameters than the search draws is an error.
fn finished_trials(
    results: &Path,
    header: &SearchHeader,
    settings: &SearchSettings,
) -> Result<Vec<TrialResult>, MappingError> {
    let mut done = read_results(results, header)?;
    done.retain(|result| result.trial < settings.trials);
    done.sort_by_key(|result| result.trial);
    for result in &done {
        check_drawn(settings, result).map_err(|message| results_error(results, message))?;
    }
    Ok(done)
}

fn check_drawn(settings: &SearchSettings, result: &TrialResult) -> Result<(), String> {
    let drawn = settings
        .space
        .draw(&mut stream_rng(settings.seed, Stream::Trial(result.trial)))
        .map_err(|err| err.to_string())?;
    if drawn == result.hyper_params {
        Ok(())
    } else {
        Err(format!(
            "trial {} was run with other hyper-parameters than this search draws",
            result.trial
        ))
    }
}

/// Where a job-array task saves trial `trial` in the folder `dir`.
pub fn trial_path(dir: &Path, trial: usize) -> PathBuf {
    dir.join(format!("trial-{trial:04}.json"))
}

/// One trial saved by itself, with the search it belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct TrialFile {
    header: SearchHeader,
    result: TrialResult,
}

/// Runs trial `trial` of the search alone, as one task of a job array does, and saves it
/// in `dir` (see [`trial_path`]) through a temporary file and a rename, so a task killed
/// half-way leaves nothing a merge could take for a result. A trial already saved there
/// for this search is returned as it is.
pub fn run_single_trial(
    cohort: &Cohort,
    settings: &SearchSettings,
    trial: usize,
    dir: &Path,
    monitor: &Monitor<'_>,
) -> Result<TrialResult, MappingError> {
    if trial >= settings.trials {
        return Err(MappingError::Protocol(format!(
            "trial {trial} is not in a search of {} trials (0 to {})",
            settings.trials,
            settings.trials.saturating_sub(1)
        )));
    }
    let header = search_header(cohort, settings)?;
    let path = trial_path(dir, trial);
    if let Some(saved) = read_trial_file(&path, &header, settings)? {
        return Ok(saved);
    }
    let result = run_trial(cohort, &header, settings, trial, monitor)?;
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let file = TrialFile { header, result };
    let text = serde_json::to_string(&file).map_err(|err| results_error(&path, err.to_string()))?;
    write_atomically(&path, text.as_bytes())?;
    Ok(file.result)
}

/// The trial saved at `path`, `None` when there is no file; a file of another search, or
/// one that cannot be read, is an error naming it.
fn read_trial_file(
    path: &Path,
    header: &SearchHeader,
    settings: &SearchSettings,
) -> Result<Option<TrialResult>, MappingError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(err) => return Err(io_error(path)(err)),
    };
    let file: TrialFile = serde_json::from_str(&text)
        .map_err(|err| results_error(path, format!("not a saved search trial: {err}")))?;
    if file.header != *header {
        return Err(results_error(
            path,
            "this trial belongs to another search (seed, stride, space or cohort differ)"
                .to_owned(),
        ));
    }
    check_drawn(settings, &file.result).map_err(|message| results_error(path, message))?;
    Ok(Some(file.result))
}

/// Writes `bytes` to `path` through a temporary file of this process and a rename.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), MappingError> {
    let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let temporary = path.with_file_name(format!(".{name}.{}.partial", std::process::id()));
    let mut file = File::create(&temporary).map_err(io_error(&temporary))?;
    file.write_all(bytes).map_err(io_error(&temporary))?;
    file.sync_all().map_err(io_error(&temporary))?;
    std::fs::rename(&temporary, path).map_err(io_error(path))
}

/// What merging a job array's trial files found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Merged {
    /// Trials taken from their files into the results file now.
    pub merged: Vec<usize>,
    /// Trials neither in the results file nor saved by a task.
    pub missing: Vec<usize>,
}

/// Appends the trials that job-array tasks saved in `dir` to the results file `results`
/// (in trial order, each once), so the search continues from them as from its own.
pub fn merge_trials(
    cohort: &Cohort,
    settings: &SearchSettings,
    results: &Path,
    dir: &Path,
) -> Result<Merged, MappingError> {
    let header = search_header(cohort, settings)?;
    let done = finished_trials(results, &header, settings)?;
    let writer = Mutex::new(open_results(results, &header)?);
    let mut merged = Vec::new();
    let mut missing = Vec::new();
    for trial in (0..settings.trials).filter(|i| done.iter().all(|r| r.trial != *i)) {
        match read_trial_file(&trial_path(dir, trial), &header, settings)? {
            Some(result) => {
                append(&writer, results, &result)?;
                merged.push(trial);
            }
            None => missing.push(trial),
        }
    }
    Ok(Merged { merged, missing })
}

fn run_trial(
    cohort: &Cohort,
    header: &SearchHeader,
    settings: &SearchSettings,
    trial: usize,
    monitor: &Monitor<'_>,
) -> Result<TrialResult, MappingError> {
    let mut rng = stream_rng(settings.seed, Stream::Trial(trial));
    let hp = settings.space.draw(&mut rng)?;
    let set = cohort.samples(hp.window());
    // Seeds drawn in fold order before any fold runs, so the folds may run in any order
    // (in parallel, filling a core a shorter trial left idle) with the same results.
    let seeds: Vec<u64> = header.folds.iter().map(|_| rng.random()).collect();
    let folds = header
        .folds
        .par_iter()
        .zip(seeds)
        .map(|(split, seed)| {
            let data = split.apply(&set)?;
            let job = JobId { trial: Some(trial), fold: split.target.clone(), repetition: None };
            let trained = train(&hp, &data, split.clone(), seed, job, monitor)?;
            let validation =
                trained.record.best().and_then(|best| best.validation).unwrap_or(f64::NAN);
            Ok(FoldResult { validation, record: trained.record })
        })
        .collect::<Result<Vec<_>, MappingError>>()?;
    let mean_validation =
        folds.iter().map(|f| f.validation).sum::<f64>() / folds.len().max(1) as f64;
    Ok(TrialResult { trial, hyper_params: hp, folds, mean_validation })
}

fn results_error(path: &Path, message: String) -> MappingError {
    MappingError::File { path: path.to_owned(), message }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> MappingError + '_ {
    move |source| MappingError::Io { path: path.to_owned(), source }
}

/// The finished trials of an existing results file (none if it does not exist). A torn
/// last line (an interrupted write) is dropped; any other bad line is an error.
fn read_results(path: &Path, header: &SearchHeader) -> Result<Vec<TrialResult>, MappingError> {
    let lines = results_lines(path)?;
    let Some(first) = lines.first() else {
        return Ok(Vec::new());
    };
    let found: SearchHeader = serde_json::from_str(first)
        .map_err(|err| results_error(path, format!("line 1: not a search header: {err}")))?;
    if found != *header {
        return Err(results_error(path, "line 1: the file belongs to another search (seed, stride, space or cohort differ); choose another --out".to_owned()));
    }
    trials_after_header(path, &lines)
}

/// The finished trials a run's results file records, read as [`read_results`] reads
/// them but for showing the run, so its header is not checked against a search.
pub fn recorded_trials(path: &Path) -> Result<Vec<TrialResult>, MappingError> {
    trials_after_header(path, &results_lines(path)?)
}

/// The lines of a results file, none if it does not exist.
fn results_lines(path: &Path) -> Result<Vec<String>, MappingError> {
    match File::open(path) {
        Ok(file) => BufReader::new(file).lines().collect::<Result<_, _>>().map_err(io_error(path)),
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(err) => Err(io_error(path)(err)),
    }
}

/// The trials on the lines after the header; a torn last line is dropped.
fn trials_after_header(path: &Path, lines: &[String]) -> Result<Vec<TrialResult>, MappingError> {
    let mut trials = Vec::new();
    for (index, line) in lines.iter().enumerate().skip(1) {
        match serde_json::from_str::<TrialResult>(line) {
            Ok(result) => trials.push(result),
            Err(_) if index + 1 == lines.len() => {}
            Err(err) => return Err(results_error(path, format!("line {}: {err}", index + 1))),
        }
    }
    Ok(trials)
}

/// Opens `path` for appending, writing the header into a new file, and drops a torn
/// last line so the next record starts on its own line.
fn open_results(path: &Path, header: &SearchHeader) -> Result<File, MappingError> {
    let existing = std::fs::read_to_string(path).unwrap_or_default();
    let mut text = String::new();
    if existing.is_empty() {
        text = serde_json::to_string(header).map_err(|err| results_error(path, err.to_string()))?
            + "\n";
    } else {
        for line in existing.lines() {
            if serde_json::from_str::<serde_json::Value>(line).is_ok() {
                text.push_str(line);
                text.push('\n');
            }
        }
    }
    if text != existing {
        std::fs::write(path, &text).map_err(io_error(path))?;
    }
    OpenOptions::new().append(true).open(path).map_err(io_error(path))
}

/// Appends one result and syncs it, so an interrupt loses at most the trials running.
fn append(writer: &Mutex<File>, path: &Path, result: &TrialResult) -> Result<(), MappingError> {
    let line =
        serde_json::to_string(result).map_err(|err| results_error(path, err.to_string()))? + "\n";
    let mut file = writer.lock().map_err(|_| MappingError::Poisoned)?;
    file.write_all(line.as_bytes()).map_err(io_error(path))?;
    file.sync_data().map_err(io_error(path))
}

/// A final model of the protocol: the checkpoint and where it was saved.
#[derive(Debug, Clone)]
pub struct FinalModel {
    pub checkpoint: Checkpoint,
    pub path: PathBuf,
}

/// Where repetition `repetition`'s checkpoint is saved in `out`.
pub fn final_path(out: &Path, repetition: usize) -> PathBuf {
    out.join(format!("final_{repetition}.safetensors"))
}

/// Trains `repetitions` final models in parallel: the holdout drawn from `seed` as the
/// search with that seed draws it, half an episode per subject as test set for early
/// stopping (drawn per repetition), the rest for training. The holdout is scored every
/// epoch for the curves (the paper's final-model profile), never to choose the epoch.
/// Each is saved in `out` as `final_R.safetensors` with its sidecar.
///
/// Resumable per repetition: a repetition whose sidecar (written last) exists is loaded
/// instead of trained, if it was trained with these settings on this cohort; a checkpoint
/// of anything else is an error, never overwritten.
pub fn train_final(
    cohort: &Cohort,
    hp: &HyperParams,
    seed: u64,
    repetitions: usize,
    out: &Path,
    monitor: &Monitor<'_>,
) -> Result<Vec<FinalModel>, MappingError> {
    let keys = cohort.keys();
    let holdout = draw_holdout(&keys, &mut stream_rng(seed, Stream::Protocol))?;
    let set = cohort.samples(hp.window());
    let plans = (0..repetitions)
        .map(|repetition| {
            let mut rng = stream_rng(seed, Stream::Repetition(repetition));
            let split = final_split(&keys, &holdout, &mut rng)?;
            let seed: u64 = rng.random();
            let path = final_path(out, repetition);
            let saved = saved_repetition(&path, hp, cohort, &split, seed)?;
            Ok(Repetition { index: repetition, split, seed, path, saved })
        })
        .collect::<Result<Vec<_>, MappingError>>()?;
    let done: Vec<usize> =
        plans.iter().filter(|plan| plan.saved.is_some()).map(|plan| plan.index).collect();
    if !done.is_empty() {
        monitor.send(TrainEvent::RepetitionsResumed { done });
    }
    plans
        .into_par_iter()
        .map(|plan| {
            let Repetition { index, split, seed, path, saved } = plan;
            if let Some(checkpoint) = saved {
                return Ok(FinalModel { checkpoint, path });
            }
            let mut data = split.apply(&set)?;
            data.validation = std::mem::take(&mut data.holdout);
            let job = JobId { trial: None, fold: None, repetition: Some(index) };
            let trained = train(hp, &data, split.clone(), seed, job, monitor)?;
            let checkpoint = checkpoint_of(trained, hp, cohort);
            checkpoint.save(&path)?;
            Ok(FinalModel { checkpoint, path })
        })
        .collect()
}

/// One final model to train, or found saved.
struct Repetition {
    index: usize,
    split: Split,
    /// The training seed.
    seed: u64,
    path: PathBuf,
    saved: Option<Checkpoint>,
}

/// The checkpoint already saved at `path` for this repetition, `None` if there is none.
fn saved_repetition(
    path: &Path,
    hp: &HyperParams,
    cohort: &Cohort,
    split: &Split,
    seed: u64,
) -> Result<Option<Checkpoint>, MappingError> {
    if !super::checkpoint::sidecar_path(path).exists() {
        return Ok(None);
    }
    let checkpoint = Checkpoint::load(path)?;
    let meta = &checkpoint.meta;
    let same_run = meta.hyper_params == *hp
        && meta.feature_stride == Some(cohort.stride)
        && meta.data.as_ref() == Some(&cohort.provenance)
        && meta.training.as_ref().is_some_and(|t| t.seed == seed && t.split == *split);
    if !same_run {
        return Err(results_error(
            path,
            "a model of another run (hyper-parameters, seed, stride or cohort differ) is \
             saved here; it is never overwritten: choose another output folder"
                .to_owned(),
        ));
    }
    Ok(Some(checkpoint))
}

/// The checkpoint of a model trained on `cohort`.
pub fn checkpoint_of(trained: Trained, hp: &HyperParams, cohort: &Cohort) -> Checkpoint {
    Checkpoint {
        meta: CheckpointMeta {
            format_version: FORMAT_VERSION,
            tool_version: env!("CARGO_PKG_VERSION").to_owned(),
            hyper_params: hp.clone(),
            feature_stride: Some(cohort.stride),
            origin: "trained by empathic".to_owned(),
            training: Some(trained.record),
            data: Some(cohort.provenance.clone()),
        },
        varmap: trained.varmap,
    }
}
