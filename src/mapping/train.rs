//! The training loop: Adam on the Sec. 5 objective over class-balanced resampled batches
//! (plain shuffled epochs for value targets), early stopping at the epoch of lowest test
//! score (cross-entropy, or mean squared error for values), progress sent as events.

use std::sync::atomic::{AtomicBool, Ordering};

use candle_nn::VarMap;
use rand::SeedableRng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::MappingError;
use super::config::{HyperParams, Target};
#[cfg(test)]
use super::dataset::Label;
use super::dataset::{RewardClass, Sample};
use super::loss::{Labels, LossUsed, LossWeights, main_term_sum};
use super::model::{NetInput, ReactionNet, Workspace, init_varmap};
use super::optim::{Adam, AdamConfig};
use super::protocol::{Split, SplitData};

/// Windows per forward pass when scoring a set (no gradients, so larger than a batch).
const EVAL_CHUNK: usize = 512;

/// The losses once some epochs are trained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochLosses {
    /// Epochs trained so far (0: the initialised network).
    pub epoch: usize,
    /// Mean training objective over the last epoch's batches (all terms, training
    /// mode); none before training.
    pub train: Option<f64>,
    /// Score on the test set (eval mode; cross-entropy, or mean squared error for a
    /// value target), when the schedule scores it before the next epoch: the criterion
    /// of the weights kept.
    pub test: Option<f64>,
    /// The same score on the validation set (for a final model: the holdout), when
    /// there is one and the test set was scored; it never chooses the weights kept.
    pub validation: Option<f64>,
}

/// How a model was trained: enough to trace any result to what produced it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    pub seed: u64,
    pub split: Split,
    pub curves: Vec<EpochLosses>,
    /// The epochs trained when the weights kept were scored (lowest test loss).
    pub best_epoch: usize,
    /// Validation (final models: holdout) score of always predicting the training set's
    /// class frequencies, or its mean value for a value target: what a mapping must beat.
    #[serde(alias = "class_prior_baseline")]
    pub baseline: Option<f64>,
    /// The same baseline on the test set.
    #[serde(default)]
    pub test_baseline: Option<f64>,
    /// The objective really trained (the data can switch a term off).
    #[serde(default)]
    pub loss: Option<LossUsed>,
    /// Classes of the test or validation (holdout) set that the training set has no
    /// sample of: the model never saw them, so its scores there mean little and the
    /// baselines leave those samples out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unseen_classes: Vec<String>,
}

impl TrainingRecord {
    /// The losses of the kept epoch.
    pub fn best(&self) -> Option<&EpochLosses> {
        self.curves.iter().find(|losses| losses.epoch == self.best_epoch)
    }
}

/// Which model of a run an event is about.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct JobId {
    /// Random-search trial number.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trial: Option<usize>,
    /// Target subject of a cross-validation fold.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fold: Option<String>,
    /// Repetition of the final model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub repetition: Option<usize>,
}

/// Progress of training and search, one stream for the TUI and `--json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TrainEvent {
    /// An epoch finished.
    Epoch { job: JobId, max_epochs: usize, losses: EpochLosses },
    /// A model finished training (early-stopped or out of epochs).
    ModelDone { job: JobId, best: EpochLosses, baseline: Option<f64>, test_baseline: Option<f64> },
    /// A random-search trial finished all its folds.
    TrialDone(super::search::TrialResult),
    /// A resumed search found these trials already done.
    Resumed { done: Vec<usize> },
    /// A resumed final-model run found these repetitions already saved.
    RepetitionsResumed { done: Vec<usize> },
}

/// Where progress goes and how a run is cancelled.
#[derive(Clone, Copy)]
pub struct Monitor<'a> {
    sink: &'a (dyn Fn(TrainEvent) + Sync),
    cancel: Option<&'a AtomicBool>,
}

impl<'a> Monitor<'a> {
    /// Sends every event to `sink`; `cancel`, once set, stops training at the next epoch.
    pub fn new(sink: &'a (dyn Fn(TrainEvent) + Sync), cancel: Option<&'a AtomicBool>) -> Self {
        Self { sink, cancel }
    }

    pub fn send(&self, event: TrainEvent) {
        (self.sink)(event);
    }

    /// An error if the run was cancelled.
    pub fn check_cancel(&self) -> Result<(), MappingError> {
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(MappingError::Cancelled),
            _ => Ok(()),
        }
    }
}

/// A trained model: its tensors, the network over them, and how it was made.
pub struct Trained {
    pub varmap: VarMap,
    pub net: ReactionNet,
    pub record: TrainingRecord,
}

/// Trains one model on `data` (drawn by `split`) from `seed`: initialisation, resampling,
/// shuffling and dropout all draw from one `ChaCha8Rng` seeded with it, so the same seed
/// gives the same curves.
pub fn train(
    hp: &HyperParams,
    data: &SplitData<'_>,
    split: Split,
    seed: u64,
    job: JobId,
    monitor: &Monitor<'_>,
) -> Result<Trained, MappingError> {
    if data.train.len() < 2 || data.test.is_empty() {
        return Err(MappingError::Protocol(format!(
            "split {} has {} training and {} test samples; training needs at least 2 and 1",
            split.target.as_deref().unwrap_or("final"),
            data.train.len(),
            data.test.len()
        )));
    }
    let mut trainer = Trainer::new(hp, seed)?;
    if hp.target.classes().is_none() {
        trainer.start_at_mean(&data.train);
    }
    let schedule = &hp.schedule;
    let mut curves = Vec::new();
    let mut best: Option<(EpochLosses, f64, ReactionNet)> = None;
    for trained in 0..=hp.max_epochs {
        let train = if trained == 0 {
            None
        } else {
            monitor.check_cancel()?;
            trainer.set_rate_factor(schedule.rate_factor(trained));
            Some(trainer.epoch(&data.train)?)
        };
        let net = &trainer.net;
        let (test, validation) = if schedule.scores_after(trained, hp.max_epochs) {
            let validation =
                (!data.validation.is_empty()).then(|| score(net, &data.validation)).transpose()?;
            (Some(score(net, &data.test)?), validation)
        } else {
            (None, None)
        };
        let losses = EpochLosses { epoch: trained, train, test, validation };
        curves.push(losses);
        monitor.send(TrainEvent::Epoch { job: job.clone(), max_epochs: hp.max_epochs, losses });
        if let Some(test) = test
            && best.as_ref().is_none_or(|(_, kept, _)| test < *kept)
        {
            best = Some((losses, test, trainer.net.clone()));
        }
        let since_best = best.as_ref().map_or(0, |(kept, _, _)| trained - kept.epoch);
        if hp.patience.is_some_and(|patience| since_best >= patience) {
            break;
        }
    }
    let (kept, _, net) = best.expect("the untrained network is always scored");
    let target = hp.target;
    let baseline = (!data.validation.is_empty())
        .then(|| label_baseline(target, &data.train, &data.validation))
        .flatten();
    let test_baseline = label_baseline(target, &data.train, &data.test);
    monitor.send(TrainEvent::ModelDone { job, best: kept, baseline, test_baseline });
    let weights = LossWeights { lambda1: hp.lambda1, lambda2: hp.lambda2 };
    let record = TrainingRecord {
        seed,
        split,
        curves,
        best_epoch: kept.epoch,
        baseline,
        test_baseline,
        loss: Some(LossUsed::of(weights, target, &data.train)),
        unseen_classes: unseen_classes(target, &data.train, &[&data.test, &data.validation]),
    };
    Ok(Trained { varmap: net.to_varmap()?, net, record })
}

/// A network with its optimiser, random stream and training buffers: one Adam step per
/// batch.
pub struct Trainer {
    net: ReactionNet,
    optimizer: Adam,
    work: Workspace,
    weights: LossWeights,
    batch_size: usize,
    target: Target,
    base_rate: f64,
    rng: ChaCha8Rng,
}

impl Trainer {
    /// A freshly initialised network (weights drawn from `seed`) and Adam at the set's
    /// learning rate.
    pub fn new(hp: &HyperParams, seed: u64) -> Result<Self, MappingError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = ReactionNet::from_varmap(hp, &init_varmap(hp, &mut rng)?)?;
        let optimizer = Adam::new(net.parameter_count(), AdamConfig::with_lr(hp.learning_rate));
        let weights = LossWeights { lambda1: hp.lambda1, lambda2: hp.lambda2 };
        Ok(Self {
            net,
            optimizer,
            work: Workspace::default(),
            weights,
            batch_size: hp.batch_size,
            target: hp.target,
            base_rate: hp.learning_rate,
            rng,
        })
    }

    /// Sets the learning rate to the set's rate times `factor` (the schedule's decay).
    pub fn set_rate_factor(&mut self, factor: f64) {
        self.optimizer.set_learning_rate(self.base_rate * factor);
    }

    /// One optimisation step on `batch` (two or more samples); returns its loss.
    pub fn step(&mut self, batch: &[&Sample]) -> Result<f32, MappingError> {
        self.net.train_step(batch, self.weights, &mut self.rng, &mut self.optimizer, &mut self.work)
    }

    /// One pass over a balanced resample of `samples` (each once, shuffled, for a value
    /// target); returns the mean objective.
    pub fn epoch(&mut self, samples: &[&Sample]) -> Result<f64, MappingError> {
        let order = if let Some(classes) = self.target.classes() {
            balanced_order(samples, classes, &mut self.rng)
        } else {
            let mut order: Vec<usize> = (0..samples.len()).collect();
            order.shuffle(&mut self.rng);
            order
        };
        let (mut sum, mut count) = (0.0, 0usize);
        // The authors drop the last incomplete batch; a set smaller than one batch is
        // one batch, unless it is a lone sample, which BatchNorm cannot normalise.
        let full = order.len() / self.batch_size * self.batch_size;
        let used = if full == 0 { order.len() } else { full };
        let mut batch = Vec::with_capacity(self.batch_size);
        for chunk in order[..used].chunks(self.batch_size).filter(|chunk| chunk.len() >= 2) {
            batch.clear();
            batch.extend(chunk.iter().filter_map(|&i| samples.get(i).copied()));
            sum += f64::from(self.step(&batch)?) * batch.len() as f64;
            count += batch.len();
        }
        Ok(sum / count.max(1) as f64)
    }

    pub fn net(&self) -> &ReactionNet {
        &self.net
    }

    /// Sets the value head's bias to the mean label of `samples`, so a value target starts
    /// at the label-mean baseline: its values can sit far from 0 (a mean surprise of -15),
    /// which Adam's small steps would take hundreds of epochs to reach, and the curves are
    /// meant to show whether the reactions tell more than the mean.
    pub fn start_at_mean(&mut self, samples: &[&Sample]) {
        let values: Vec<f64> =
            samples.iter().filter_map(|s| s.label.value()).map(f64::from).collect();
        let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
        self.net.set_output_bias(mean as f32);
    }
}

/// Indices of one epoch's samples: as many as the training set, each drawn by picking a
/// class uniformly among those present and then a sample of it (balancing by resampling).
fn balanced_order(samples: &[&Sample], classes: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut by_class: Vec<Vec<usize>> = vec![Vec::new(); classes];
    for (i, sample) in samples.iter().enumerate() {
        if let Some(members) = sample.label.class().and_then(|c| by_class.get_mut(c)) {
            members.push(i);
        }
    }
    let present: Vec<&Vec<usize>> = by_class.iter().filter(|members| !members.is_empty()).collect();
    let mut order: Vec<usize> = (0..samples.len())
        .filter_map(|_| present.choose(rng).and_then(|members| members.choose(rng)).copied())
        .collect();
    order.shuffle(rng);
    order
}

/// The network's mean score (eval mode) on `samples`: cross-entropy for a class
/// target, mean squared error for a value target.
pub fn score(net: &ReactionNet, samples: &[&Sample]) -> Result<f64, MappingError> {
    let mut sum = 0.0;
    for chunk in samples.chunks(EVAL_CHUNK) {
        let output = net.classify(&NetInput::from_samples(chunk, net.window())?)?;
        sum += main_term_sum(&output.logits, &Labels::of(chunk, net.target())?);
    }
    Ok(sum / samples.len().max(1) as f64)
}

/// The classes of `evaluated` sets that `train` has no sample of, named by their labels
/// (`+6`, or `optimal` / `not optimal`).
fn unseen_classes(target: Target, train: &[&Sample], evaluated: &[&Vec<&Sample>]) -> Vec<String> {
    let Some(classes) = target.classes() else {
        return Vec::new();
    };
    let trained = class_counts(classes, train);
    let mut unseen: Vec<usize> = evaluated
        .iter()
        .flat_map(|set| set.iter().filter_map(|s| s.label.class()))
        .filter(|&class| trained.get(class).copied().unwrap_or(0) == 0)
        .collect();
    unseen.sort_unstable();
    unseen.dedup();
    unseen.into_iter().map(|class| class_name(target, class)).collect()
}

fn class_name(target: Target, class: usize) -> String {
    if target == Target::Reward {
        RewardClass::ALL
            .get(class)
            .map_or_else(|| class.to_string(), |c| format!("{:+}", c.reward()))
    } else if class == 1 {
        "optimal".to_owned()
    } else {
        "not optimal".to_owned()
    }
}

fn class_counts(classes: usize, samples: &[&Sample]) -> Vec<usize> {
    let mut counts = vec![0usize; classes];
    for class in samples.iter().filter_map(|s| s.label.class()) {
        if let Some(slot) = counts.get_mut(class) {
            *slot += 1;
        }
    }
    counts
}

/// The score on `evaluated` of a mapping that ignores its input: it predicts the class
/// frequencies of `train` (cross-entropy), or the mean value of `train` (squared error).
/// For classes it is taken only over the samples of classes `train` has (a class it
/// lacks would cost an unbounded loss; [`TrainingRecord::unseen_classes`] flags them);
/// `None` when no sample is left to score.
pub fn label_baseline(target: Target, train: &[&Sample], evaluated: &[&Sample]) -> Option<f64> {
    let Some(classes) = target.classes() else {
        let values = |set: &[&Sample]| -> Vec<f64> {
            set.iter().filter_map(|s| s.label.value()).map(f64::from).collect()
        };
        let train = values(train);
        let evaluated = values(evaluated);
        if evaluated.is_empty() {
            return None;
        }
        let mean = train.iter().sum::<f64>() / train.len().max(1) as f64;
        let squares: f64 = evaluated.iter().map(|v| (v - mean).powi(2)).sum();
        return Some(squares / evaluated.len() as f64);
    };
    let counts = class_counts(classes, train);
    let total = train.len().max(1) as f64;
    let losses: Vec<f64> = evaluated
        .iter()
        .filter_map(|s| s.label.class())
        .filter_map(|class| {
            let count = counts.get(class).copied().filter(|&n| n > 0)?;
            Some(-(count as f64 / total).ln())
        })
        .collect();
    (!losses.is_empty()).then(|| losses.iter().sum::<f64>() / losses.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(class: RewardClass) -> Sample {
        Sample { fau: vec![], head: vec![], label: Label::Reward(class), annotations: None }
    }

    #[test]
    fn classes_the_training_set_lacks_are_named() {
        let samples = [RewardClass::Minus5, RewardClass::Minus1, RewardClass::Plus6].map(sample);
        let train: Vec<&Sample> = samples[..2].iter().collect();
        let test: Vec<&Sample> = samples[1..].iter().collect();
        let holdout: Vec<&Sample> = samples[..1].iter().collect();
        assert_eq!(unseen_classes(Target::Reward, &train, &[&test, &holdout]), ["+6"]);
        assert!(unseen_classes(Target::Reward, &test, &[&test]).is_empty());
    }

    #[test]
    fn the_loss_used_says_when_the_auxiliary_term_was_off() {
        let weights = LossWeights { lambda1: 2.0, lambda2: 1.0 };
        let plain = [sample(RewardClass::Plus6), sample(RewardClass::Minus1)];
        let train: Vec<&Sample> = plain.iter().collect();
        let used = LossUsed::of(weights, Target::Reward, &train);
        assert_eq!((used.lambda1, used.lambda2, used.annotated_samples), (2.0, 0.0, 0));
        assert!(used.overrides(weights).unwrap().contains("lambda2 = 1 switched off"));
        assert_eq!(used.to_string(), "main term + 2 * binary CE, no auxiliary term");
        let annotated = Sample { annotations: Some(vec![0.0; 10]), ..sample(RewardClass::Minus5) };
        let train: Vec<&Sample> = plain.iter().chain([&annotated]).collect();
        let used = LossUsed::of(weights, Target::Reward, &train);
        assert_eq!(used.overrides(weights), None);
        assert!(
            used.to_string().ends_with("+ 1 * L2(aux) (annotations on 1 of 3 training samples)")
        );
    }
}
