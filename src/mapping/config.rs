//! Hyper-parameters of the reaction mapping: an unchecked form read from files or drawn
//! by the search, and the checked form that training and the network accept.

use serde::{Deserialize, Serialize};

use super::MappingError;
use crate::reactions::annotations;
use crate::reactions::features::{FAU_LEN, FRAME_LEN, HEAD_LEN};
use crate::robotaxi::statistics::TaskStatistic;

/// The pooled frames a window spans around its anchor (`k` before, `l` after).
pub use crate::reactions::windows::WindowSpec;

/// Reward classes, in the order -5, -1, +6.
pub const CLASSES: usize = 3;

/// What the mapping learns to predict: the reward class of an event (the paper's
/// mapping, Sec. 5), or a task statistic of every step (Appx. J, preliminary; the paper
/// found these overfit). Written by name: `reward`, `q_star`, `optimality`, ...
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Target {
    /// The class of each non-zero reward (-5, -1, +6): cross-entropy.
    #[default]
    Reward,
    /// A statistic of every step: two-class cross-entropy for optimality, mean squared
    /// error for the values.
    Statistic(TaskStatistic),
}

impl Target {
    /// The task statistic of a per-step target; `None` for the reward class.
    pub fn statistic(self) -> Option<TaskStatistic> {
        match self {
            Self::Reward => None,
            Self::Statistic(statistic) => Some(statistic),
        }
    }

    /// Classes of a classification target; `None` for a value (regression) target.
    pub fn classes(self) -> Option<usize> {
        match self {
            Self::Reward => Some(CLASSES),
            Self::Statistic(TaskStatistic::Optimality) => Some(2),
            Self::Statistic(_) => None,
        }
    }

    /// Width of the network's output layer (`out`): one logit per class, or the value.
    pub fn outputs(self) -> usize {
        self.classes().unwrap_or(1)
    }

    /// The name in files and on the command line.
    pub fn name(self) -> &'static str {
        self.statistic().map_or("reward", TaskStatistic::name)
    }

    /// What the test and validation losses measure.
    pub fn score_name(self) -> &'static str {
        if self.classes().is_some() { "cross-entropy" } else { "mean squared error" }
    }
}

impl From<Target> for String {
    fn from(target: Target) -> Self {
        target.name().to_owned()
    }
}

impl TryFrom<String> for Target {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        if name == "reward" {
            return Ok(Self::Reward);
        }
        TaskStatistic::ALL.into_iter().find(|s| s.name() == name).map(Self::Statistic).ok_or_else(
            || {
                let names: Vec<&str> = TaskStatistic::ALL.iter().map(|s| s.name()).collect();
                format!("unknown target `{name}`, expected reward, {}", names.join(", "))
            },
        )
    }
}

/// The network's input and output sizes for a window.
impl WindowSpec {
    /// Length of the FAU input vector.
    pub fn fau_inputs(self) -> usize {
        self.frames() * FAU_LEN
    }

    /// Length of the head-motion input vector.
    pub fn head_inputs(self) -> usize {
        self.frames() * HEAD_LEN
    }

    /// Length of the auxiliary output (annotation bits of every frame).
    pub fn aux_outputs(self) -> usize {
        self.frames() * annotations::CHANNELS
    }

    /// Values in one flattened window (`frames x 89`).
    pub fn values(self) -> usize {
        self.frames() * FRAME_LEN
    }
}

/// Which reaction features the network sees (the input ablations of Appx. F.3).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Inputs {
    /// Facial action units and head motion, as the paper's best model.
    #[default]
    Both,
    /// Facial action units only: the head-motion embedding is held at zero.
    FauOnly,
    /// Head motion only: the FAU embedding is held at zero.
    HeadOnly,
}

impl Inputs {
    pub const fn name(self) -> &'static str {
        match self {
            Self::Both => "FAU and head motion",
            Self::FauOnly => "FAU only",
            Self::HeadOnly => "head motion only",
        }
    }
}

/// The ablations of Appx. F.3, each a change to the paper's set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ablation {
    /// lambda2 = 0: no auxiliary annotation loss.
    NoAuxiliaryLoss,
    FauOnly,
    HeadOnly,
}

impl Ablation {
    /// These hyper-parameters with the ablation applied.
    pub fn apply(self, mut raw: RawHyperParams) -> RawHyperParams {
        match self {
            Self::NoAuxiliaryLoss => raw.lambda2 = 0.0,
            Self::FauOnly => raw.inputs = Inputs::FauOnly,
            Self::HeadOnly => raw.inputs = Inputs::HeadOnly,
        }
        raw
    }
}

/// The authors' learning-rate decay and test cadence (`train_mlp_net_facsall.py`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// Epochs (counted from 1) after which the learning rate is multiplied by `decay`.
    pub decay_after: Vec<usize>,
    pub decay: f64,
    /// The test set is scored before the epochs numbered 0, n, 2n, ... from 0 (so
    /// before any training, never after the last epoch); n = 1 scores before every one.
    pub test_every: usize,
}

impl Schedule {
    /// The authors': x0.8 after epochs 25, 50 and 75, scored before epochs 0, 2, ..., 98.
    pub fn authors() -> Self {
        Self { decay_after: vec![25, 50, 75], decay: 0.8, test_every: 2 }
    }

    /// A constant learning rate, scored before every epoch.
    pub fn constant() -> Self {
        Self { decay_after: Vec::new(), decay: 1.0, test_every: 1 }
    }

    /// The learning-rate factor for epoch `epoch` (counted from 1).
    pub fn rate_factor(&self, epoch: usize) -> f64 {
        let decays = self.decay_after.iter().filter(|&&after| after < epoch).count();
        self.decay.powi(decays as i32)
    }

    /// Whether the test set is scored once `trained` epochs are done (before the next).
    pub fn scores_after(&self, trained: usize, max_epochs: usize) -> bool {
        trained < max_epochs && trained % self.test_every == 0
    }
}

/// Hyper-parameters as written by a person or drawn by the search, not yet validated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHyperParams {
    pub window: WindowSpec,
    /// Width of the FAU encoder (`facs_input`).
    pub fau_embed: usize,
    /// Width of the head-motion encoder (`pose_input`).
    pub head_embed: usize,
    /// Widths of the hidden blocks (Linear, BatchNorm, LeakyReLU, Dropout); the depth is
    /// the number of widths.
    pub widths: Vec<usize>,
    pub dropout: f64,
    /// Weight of the binary (sign) cross-entropy.
    pub lambda1: f64,
    /// Weight of the auxiliary annotation loss.
    pub lambda2: f64,
    pub learning_rate: f64,
    pub batch_size: usize,
    /// Epochs trained; the model kept is the one of the lowest test loss.
    pub max_epochs: usize,
    /// Stop after this many epochs without a lower test loss (`None`: run all epochs,
    /// as the authors did).
    pub patience: Option<usize>,
    /// When the learning rate decays and the test set is scored. Sidecars written
    /// before the schedule existed read as a constant rate, scored every epoch.
    #[serde(default = "Schedule::constant")]
    pub schedule: Schedule,
    /// The features the network sees (input ablations).
    #[serde(default)]
    pub inputs: Inputs,
    /// What the network predicts; it sets the output layer and the loss.
    #[serde(default)]
    pub target: Target,
}

/// Hyper-parameters that passed [`RawHyperParams::check`]; the only form training takes.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct HyperParams(RawHyperParams);

impl HyperParams {
    /// The paper's best set (Appx. F.2): lr 0.001, batch 8, k 0, l 12, dropout 0.6314,
    /// lambda1 2, lambda2 1, widths [128, 128, 64, 8], embeddings 64 and 32.
    pub fn paper() -> Self {
        Self(RawHyperParams::paper())
    }

    /// The unchecked values, for editing or drawing variants.
    pub fn raw(&self) -> &RawHyperParams {
        &self.0
    }

    pub fn window(&self) -> WindowSpec {
        self.0.window
    }

    pub fn widths(&self) -> &[usize] {
        &self.0.widths
    }

    /// The inputs and loss terms, as the ablations of Appx. F.3 name them.
    pub fn ablation(&self) -> String {
        let loss = if self.0.lambda2 > 0.0 {
            "with the auxiliary loss"
        } else {
            "no auxiliary loss (lambda2 = 0)"
        };
        format!("{}, {loss}", self.0.inputs.name())
    }

    /// How training ran: epochs, learning-rate decay, test cadence, early stopping.
    pub fn training_statement(&self) -> String {
        let raw = &self.0;
        let schedule = &raw.schedule;
        let decay = if schedule.decay_after.is_empty() {
            "constant learning rate".to_owned()
        } else {
            format!("lr x{} after epochs {:?}", schedule.decay, schedule.decay_after)
        };
        let stopping = raw.patience.map_or_else(
            || "no early stopping".to_owned(),
            |patience| {
                format!(
                    "early stopping after {patience} epochs without a lower test loss (an \
                     option: the authors never stopped early)"
                )
            },
        );
        format!(
            "{} epochs, Adam lr {}, {decay}, test loss every {} epochs from epoch 0, lowest \
             kept, {stopping}",
            raw.max_epochs, raw.learning_rate, schedule.test_every
        )
    }

    /// Width of the first hidden block, whose BatchNorm output feeds the auxiliary head.
    pub fn first_width(&self) -> usize {
        self.0.widths.first().copied().expect("check() requires at least one hidden block")
    }
}

impl<'de> Deserialize<'de> for HyperParams {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        RawHyperParams::deserialize(deserializer)?.check().map_err(serde::de::Error::custom)
    }
}

impl RawHyperParams {
    /// The paper's best set, unchecked (see [`HyperParams::paper`]).
    pub fn paper() -> Self {
        Self {
            window: WindowSpec::REFERENCE,
            fau_embed: 64,
            head_embed: 32,
            widths: vec![128, 128, 64, 8],
            dropout: 0.6314,
            lambda1: 2.0,
            lambda2: 1.0,
            learning_rate: 0.001,
            batch_size: 8,
            max_epochs: 100,
            patience: None,
            schedule: Schedule::authors(),
            inputs: Inputs::Both,
            target: Target::Reward,
        }
    }

    /// Validates every field, naming the first one that is out of range.
    pub fn check(self) -> Result<HyperParams, MappingError> {
        let bad = |setting: &'static str, value: String, expected: &'static str| {
            Err(MappingError::BadSetting { setting, value, expected })
        };
        if self.fau_embed == 0 {
            return bad("fau_embed", self.fau_embed.to_string(), "at least 1");
        }
        if self.head_embed == 0 {
            return bad("head_embed", self.head_embed.to_string(), "at least 1");
        }
        if self.widths.is_empty() || self.widths.contains(&0) {
            return bad(
                "widths",
                format!("{:?}", self.widths),
                "one or more hidden widths, each at least 1",
            );
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad("dropout", self.dropout.to_string(), "a probability in [0, 1)");
        }
        for (setting, value) in [("lambda1", self.lambda1), ("lambda2", self.lambda2)] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(setting, value.to_string(), "a finite weight >= 0");
            }
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad("learning_rate", self.learning_rate.to_string(), "a finite rate > 0");
        }
        if self.batch_size < 2 {
            return bad(
                "batch_size",
                self.batch_size.to_string(),
                "at least 2 (BatchNorm needs two samples to estimate a variance)",
            );
        }
        if self.max_epochs == 0 {
            return bad("max_epochs", self.max_epochs.to_string(), "at least 1");
        }
        if self.patience == Some(0) {
            return bad("patience", "0".to_owned(), "at least 1, or absent");
        }
        if !(self.schedule.decay.is_finite() && self.schedule.decay > 0.0) {
            return bad("schedule.decay", self.schedule.decay.to_string(), "a finite factor > 0");
        }
        if self.schedule.test_every == 0 {
            return bad("schedule.test_every", "0".to_owned(), "at least 1");
        }
        Ok(HyperParams(self))
    }
}

impl std::ops::Deref for HyperParams {
    type Target = RawHyperParams;

    fn deref(&self) -> &RawHyperParams {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_set_checks_and_sizes_match_the_reference() {
        let hp = RawHyperParams::paper().check().unwrap();
        assert_eq!(hp.window().fau_inputs(), 455);
        assert_eq!(hp.window().head_inputs(), 702);
        assert_eq!(hp.window().aux_outputs(), 130);
        assert_eq!(hp.first_width(), 128);
    }

    #[test]
    fn the_authors_schedule_decays_three_times_and_scores_fifty_times() {
        let hp = HyperParams::paper();
        assert_eq!(hp.patience, None);
        let schedule = &hp.schedule;
        let factors: Vec<f64> =
            [1, 25, 26, 50, 51, 75, 76, 100].map(|e| schedule.rate_factor(e)).into();
        let want = [1.0, 1.0, 0.8, 0.8, 0.64, 0.64, 0.512, 0.512];
        for (got, want) in factors.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{factors:?}");
        }
        let scored: Vec<usize> =
            (0..=hp.max_epochs).filter(|&t| schedule.scores_after(t, hp.max_epochs)).collect();
        assert_eq!(scored, (0..=98).step_by(2).collect::<Vec<_>>());
    }

    #[test]
    fn ablations_change_only_their_setting_and_say_so() {
        let paper = HyperParams::paper();
        assert_eq!(paper.ablation(), "FAU and head motion, with the auxiliary loss");
        assert!(
            paper.training_statement().contains("no early stopping"),
            "{}",
            paper.training_statement()
        );
        let no_aux = Ablation::NoAuxiliaryLoss.apply(RawHyperParams::paper()).check().unwrap();
        assert_eq!(no_aux.ablation(), "FAU and head motion, no auxiliary loss (lambda2 = 0)");
        let fau = Ablation::FauOnly.apply(RawHyperParams::paper());
        assert_eq!(RawHyperParams { inputs: Inputs::Both, ..fau.clone() }, RawHyperParams::paper());
        assert_eq!(fau.check().unwrap().ablation(), "FAU only, with the auxiliary loss");
        let mut raw = RawHyperParams::paper();
        raw.patience = Some(20);
        assert!(raw.check().unwrap().training_statement().contains("an option"));
    }

    #[test]
    fn sidecars_without_a_schedule_read_as_a_constant_rate() {
        let mut json = serde_json::to_value(RawHyperParams::paper()).unwrap();
        json.as_object_mut().unwrap().remove("schedule");
        let hp: HyperParams = serde_json::from_value(json).unwrap();
        assert_eq!(hp.schedule, Schedule::constant());
        let mut raw = RawHyperParams::paper();
        raw.schedule.test_every = 0;
        assert!(raw.check().unwrap_err().to_string().contains("schedule.test_every"));
    }

    #[test]
    fn check_names_the_bad_setting() {
        let mut raw = RawHyperParams::paper();
        raw.dropout = 1.0;
        let err = raw.check().unwrap_err().to_string();
        assert!(err.contains("dropout"), "{err}");
        let mut raw = RawHyperParams::paper();
        raw.widths = vec![64, 0];
        let err = raw.check().unwrap_err().to_string();
        assert!(err.contains("widths") && err.contains("[64, 0]"), "{err}");
        let mut raw = RawHyperParams::paper();
        raw.batch_size = 1;
        assert!(raw.check().unwrap_err().to_string().contains("batch_size"));
    }

    #[test]
    fn targets_are_written_by_name_and_size_the_head() {
        let surprise = Target::Statistic(TaskStatistic::Surprise);
        assert_eq!(serde_json::to_string(&surprise).unwrap(), "\"surprise\"");
        let back: Target = serde_json::from_str("\"optimality\"").unwrap();
        assert_eq!(back, Target::Statistic(TaskStatistic::Optimality));
        assert_eq!((back.outputs(), surprise.outputs(), Target::Reward.outputs()), (2, 1, 3));
        let err = serde_json::from_str::<Target>("\"q\"").unwrap_err().to_string();
        assert!(err.contains("unknown target `q`, expected reward, q_star"), "{err}");
        // Sidecars written before targets existed are reward mappings.
        let mut json = serde_json::to_value(RawHyperParams::paper()).unwrap();
        json.as_object_mut().unwrap().remove("target");
        let hp: HyperParams = serde_json::from_value(json).unwrap();
        assert_eq!(hp.target, Target::Reward);
    }

    #[test]
    fn deserialising_checks_and_rejects_unknown_fields() {
        let mut json = serde_json::to_value(RawHyperParams::paper()).unwrap();
        json["learning_rate"] = serde_json::json!(-1.0);
        let err = serde_json::from_value::<HyperParams>(json.clone()).unwrap_err();
        assert!(err.to_string().contains("learning_rate"), "{err}");
        json["learning_rate"] = serde_json::json!(0.01);
        json["colour"] = serde_json::json!("red");
        let err = serde_json::from_value::<HyperParams>(json).unwrap_err();
        assert!(err.to_string().contains("colour"), "{err}");
    }
}
