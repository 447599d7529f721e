//! Training on small synthetic cohorts: it learns a separable signal, a seed reproduces
//! its curves, and the random search streams, uses the pool and resumes.

use std::sync::Mutex;

use empathic::mapping::config::{Inputs, RawHyperParams, Schedule, Target, WindowSpec};
use empathic::mapping::dataset::{
    Cohort, EpisodeFrames, EpisodeKey, Label, LabelledEvent, Provenance, RewardClass,
};
use empathic::mapping::protocol::{draw_holdout, search_folds};
use empathic::mapping::search::{SearchSettings, SearchSpace, search, train_final};
use empathic::mapping::train::{JobId, Monitor, TrainEvent, train};
use empathic::reactions::annotations::{Annotations, Channel, Interval};
use empathic::reactions::features::PooledFrame;
use empathic::robotaxi::statistics::TaskStatistic;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Pooled frames at 6 Hz with noise; after each event, frames 1..3 carry a class-specific
/// bump in AU intensities (index 18 + class) and head motion (index 40 + class), with a
/// smile-like distractor (index 20) at random; `signal` scales the bump (0: no signal).
/// Even-numbered subjects are annotated (the class's gesture channel during the bump).
fn cohort(subjects: usize, seed: u64, signal: f64) -> Cohort {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut episodes = Vec::new();
    for subject in 0..subjects {
        for episode in 0..3 {
            let n = 240;
            let mut frames: Vec<PooledFrame> = (0..n)
                .map(|i| PooledFrame {
                    frame: 5 * i as u64 + 1,
                    timestamp: i as f64 / 6.0,
                    values: std::array::from_fn(|_| rng.random_range(0.0..0.3)),
                })
                .collect();
            let mut events = Vec::new();
            let mut intervals = Vec::new();
            for slot in 0..(n / 8 - 1) {
                let anchor = slot * 8 + 2;
                let class = RewardClass::ALL[rng.random_range(0..3)];
                for offset in 1..=3 {
                    let values = &mut frames[anchor + offset].values;
                    values[18 + class.index()] += signal;
                    values[40 + class.index()] += signal;
                    if rng.random_bool(0.5) {
                        values[20] += 1.0;
                    }
                }
                events.push(LabelledEvent {
                    time_s: frames[anchor].timestamp - 0.05,
                    label: Label::Reward(class),
                });
                intervals.push(Interval {
                    channel: [Channel::EyebrowFrown, Channel::HeadShake, Channel::HeadNod]
                        [class.index()],
                    onset_s: frames[anchor].timestamp + 0.01,
                    offset_s: frames[anchor + 3].timestamp,
                });
            }
            episodes.push(EpisodeFrames {
                key: EpisodeKey { subject: format!("s{subject}"), episode: format!("e{episode}") },
                frames,
                events,
                annotations: (subject % 2 == 0).then(|| Annotations::new(intervals)),
            });
        }
    }
    Cohort { stride: 5, episodes, provenance: Provenance::default() }
}

fn small_params() -> RawHyperParams {
    RawHyperParams {
        window: WindowSpec { before: 0, after: 4 },
        fau_embed: 8,
        head_embed: 8,
        widths: vec![16, 8],
        dropout: 0.1,
        lambda1: 1.0,
        lambda2: 0.5,
        learning_rate: 0.01,
        batch_size: 8,
        max_epochs: 8,
        patience: None,
        schedule: Schedule::constant(),
        inputs: Inputs::Both,
        target: Target::Reward,
    }
}

fn quiet() -> impl Fn(TrainEvent) + Sync {
    |_| {}
}

/// Fold `fold` of the search protocol drawn with seed 4.
fn fold(cohort: &Cohort, fold: usize) -> empathic::mapping::protocol::Split {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let keys = cohort.keys();
    let holdout = draw_holdout(&keys, &mut rng).unwrap();
    search_folds(&keys, &holdout, &mut rng).unwrap().remove(fold)
}

#[test]
fn learns_a_separable_signal_and_a_seed_reproduces_its_curves() {
    let cohort = cohort(3, 1, 1.5);
    let hp = small_params().check().unwrap();
    let split = fold(&cohort, 0);
    let set = cohort.samples(hp.window());
    let data = split.apply(&set).unwrap();
    let sink = quiet();
    let monitor = Monitor::new(&sink, None);
    let first = train(&hp, &data, split.clone(), 11, JobId::default(), &monitor).unwrap();
    let record = &first.record;
    let best = record.best().unwrap();
    let baseline = record.baseline.unwrap();
    assert!(
        best.validation.unwrap() < 0.7 * baseline,
        "validation {:?} vs prior baseline {baseline}",
        best.validation
    );
    let again = train(&hp, &data, split.clone(), 11, JobId::default(), &monitor).unwrap();
    assert_eq!(record.curves, again.record.curves, "same seed, same curves bit for bit");
    let other = train(&hp, &data, split, 12, JobId::default(), &monitor).unwrap();
    assert_ne!(record.curves, other.record.curves, "another seed gives other curves");
}

#[test]
fn without_a_signal_validation_does_not_beat_the_prior() {
    let cohort = cohort(3, 2, 0.0);
    let hp = small_params().check().unwrap();
    let split = fold(&cohort, 1);
    let set = cohort.samples(hp.window());
    let data = split.apply(&set).unwrap();
    let sink = quiet();
    let trained =
        train(&hp, &data, split, 3, JobId::default(), &Monitor::new(&sink, None)).unwrap();
    let best = trained.record.best().unwrap().validation.unwrap();
    assert!(best > 0.9 * trained.record.baseline.unwrap(), "no signal, yet validation {best}");
}

fn tiny_space() -> SearchSpace {
    SearchSpace {
        max_before: 1,
        max_after: 4,
        learning_rate: (0.003, 0.03),
        dropout: (0.0, 0.3),
        lambda1: vec![0.0, 1.0],
        lambda2: vec![0.0, 1.0],
        depth: (1, 2),
        widths: vec![8, 16],
        fau_embed: vec![8],
        head_embed: vec![8],
        batch_size: vec![8, 16],
        max_epochs: 3,
        patience: None,
        target: Target::Reward,
    }
}

#[test]
fn search_streams_trials_and_a_resumed_search_skips_finished_ones() {
    let cohort = cohort(3, 3, 1.5);
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("search.jsonl");
    let events = Mutex::new(Vec::new());
    let sink = |event: TrainEvent| events.lock().unwrap().push(event);
    let monitor = Monitor::new(&sink, None);
    let settings = SearchSettings { trials: 2, seed: 9, space: tiny_space() };
    let partial = search(&cohort, &settings, &results, &monitor).unwrap();
    assert_eq!(partial.trials.len(), 2);
    let streamed =
        events.lock().unwrap().iter().filter(|e| matches!(e, TrainEvent::TrialDone(_))).count();
    assert_eq!(streamed, 2);
    // Simulate an interrupt mid-write: a torn line after the finished trials.
    let mut text = std::fs::read_to_string(&results).unwrap();
    text.push_str("{\"trial\":7,\"hyper_");
    std::fs::write(&results, text).unwrap();

    events.lock().unwrap().clear();
    let settings = SearchSettings { trials: 3, ..settings };
    let resumed = search(&cohort, &settings, &results, &monitor).unwrap();
    let log = std::mem::take(&mut *events.lock().unwrap());
    assert!(log.iter().any(|e| *e == TrainEvent::Resumed { done: vec![0, 1] }));
    let trained: Vec<usize> = log
        .iter()
        .filter_map(|e| match e {
            TrainEvent::TrialDone(r) => Some(r.trial),
            _ => None,
        })
        .collect();
    assert_eq!(trained, [2], "only the new trial runs");
    assert_eq!(resumed.trials[..2], partial.trials[..]);

    let fresh_path = dir.path().join("fresh.jsonl");
    let fresh = search(&cohort, &settings, &fresh_path, &monitor).unwrap();
    assert_eq!(fresh.trials, resumed.trials, "resumed and uninterrupted searches agree");
    assert_eq!(fresh.best, resumed.best);
    let best = &fresh.trials[fresh.best];
    assert!(fresh.trials.iter().all(|t| t.mean_validation >= best.mean_validation));
    assert_eq!(std::fs::read_to_string(&fresh_path).unwrap().lines().count(), 4);
}

#[test]
fn a_results_file_of_another_search_is_refused() {
    let cohort = cohort(3, 3, 1.5);
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("search.jsonl");
    let sink = quiet();
    let monitor = Monitor::new(&sink, None);
    let mut space = tiny_space();
    space.max_epochs = 1;
    search(
        &cohort,
        &SearchSettings { trials: 1, seed: 1, space: space.clone() },
        &results,
        &monitor,
    )
    .unwrap();
    let err = search(&cohort, &SearchSettings { trials: 1, seed: 2, space }, &results, &monitor)
        .unwrap_err()
        .to_string();
    assert!(err.contains("search.jsonl") && err.contains("another search"), "{err}");
}

#[test]
fn final_models_keep_the_holdout_out_and_save_checkpoints() {
    let cohort = cohort(3, 5, 1.5);
    let dir = tempfile::tempdir().unwrap();
    let mut raw = small_params();
    raw.max_epochs = 2;
    let hp = raw.check().unwrap();
    let sink = quiet();
    let models = train_final(&cohort, &hp, 5, 2, dir.path(), &Monitor::new(&sink, None)).unwrap();
    assert_eq!(models.len(), 2);
    for model in &models {
        let loaded = empathic::mapping::checkpoint::Checkpoint::load(&model.path).unwrap();
        let record = loaded.meta.training.unwrap();
        let holdouts = record
            .split
            .assignments
            .iter()
            .filter(|a| a.role == empathic::mapping::protocol::Role::Holdout)
            .count();
        assert_eq!(holdouts, 3);
        assert_eq!(record.curves.len(), 3, "the untrained network, then 2 epochs");
        assert_eq!(loaded.meta.feature_stride, Some(5));
    }
    assert_ne!(models[0].checkpoint.meta.training, models[1].checkpoint.meta.training);

    // Saved repetitions are kept when the run continues; another run's are refused.
    let events = Mutex::new(Vec::new());
    let sink = |event: TrainEvent| events.lock().unwrap().push(event);
    let more = train_final(&cohort, &hp, 5, 3, dir.path(), &Monitor::new(&sink, None)).unwrap();
    assert_eq!(more[1].checkpoint.meta.training, models[1].checkpoint.meta.training);
    let log = events.into_inner().unwrap();
    assert!(log.contains(&TrainEvent::RepetitionsResumed { done: vec![0, 1] }));
    let trained_again = log.iter().filter(|e| matches!(e, TrainEvent::ModelDone { .. })).count();
    assert_eq!(trained_again, 1, "only the new repetition trains");
    let err = train_final(&cohort, &hp, 6, 1, dir.path(), &Monitor::new(&quiet(), None))
        .unwrap_err()
        .to_string();
    assert!(err.contains("final_0.safetensors") && err.contains("another run"), "{err}");
}

#[test]
fn a_cancelled_run_stops_with_an_error() {
    let cohort = cohort(3, 6, 1.5);
    let hp = small_params().check().unwrap();
    let keys = cohort.keys();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let holdout = draw_holdout(&keys, &mut rng).unwrap();
    let split = search_folds(&keys, &holdout, &mut rng).unwrap().remove(0);
    let set = cohort.samples(hp.window());
    let data = split.apply(&set).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let epochs = Mutex::new(0);
    let sink = |event: TrainEvent| {
        if matches!(event, TrainEvent::Epoch { .. }) {
            *epochs.lock().unwrap() += 1;
            cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let monitor = Monitor::new(&sink, Some(&cancel));
    let err = train(&hp, &data, split, 1, JobId::default(), &monitor).err().unwrap();
    assert_eq!(err.to_string(), "training was cancelled");
    assert_eq!(*epochs.lock().unwrap(), 1, "it stops at the next epoch");
}

#[test]
fn baselines_predict_the_training_frequencies_or_mean() {
    use empathic::mapping::dataset::Sample;
    use empathic::mapping::train::label_baseline;
    let sample = |label| Sample { fau: vec![], head: vec![], label, annotations: None };
    let values: Vec<Sample> =
        [1.0, 2.0, 6.0].into_iter().map(|v| sample(Label::Value(v))).collect();
    let train: Vec<&Sample> = values.iter().collect();
    let evaluated = [sample(Label::Value(3.0)), sample(Label::Value(5.0))];
    let evaluated: Vec<&Sample> = evaluated.iter().collect();
    // Mean 3: squared errors 0 and 4.
    assert!(
        (label_baseline(Target::Statistic(TaskStatistic::QStar), &train, &evaluated).unwrap()
            - 2.0)
            .abs()
            < 1e-12
    );
    let classes: Vec<Sample> = [true, true, false, true].map(|o| sample(Label::Optimal(o))).into();
    let train: Vec<&Sample> = classes.iter().collect();
    let evaluated: Vec<&Sample> = classes[2..].iter().collect();
    // Frequencies 1/4 and 3/4: (ln 4 + ln 4/3) / 2.
    let expected = f64::midpoint(4f64.ln(), (4.0f64 / 3.0).ln());
    assert!(
        (label_baseline(Target::Statistic(TaskStatistic::Optimality), &train, &evaluated).unwrap()
            - expected)
            .abs()
            < 1e-12
    );
    // A class training lacks (+6) is left out of the baseline instead of costing
    // -ln(MIN_POSITIVE) = 708 a sample: only the -1 sample is scored, ln 2.
    let rewards: Vec<Sample> = [RewardClass::Minus5, RewardClass::Minus1, RewardClass::Plus6]
        .map(|class| sample(Label::Reward(class)))
        .into();
    let train: Vec<&Sample> = rewards[..2].iter().collect();
    let evaluated: Vec<&Sample> = rewards[1..].iter().collect();
    let baseline = label_baseline(Target::Reward, &train, &evaluated).unwrap();
    assert!((baseline - 2f64.ln()).abs() < 1e-12, "{baseline}");
    assert_eq!(label_baseline(Target::Reward, &train, &evaluated[1..]), None);
}
