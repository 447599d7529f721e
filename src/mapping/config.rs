//! Hyper-parameters of the reaction mapping: an unchecked form read from files or drawn
//! by the search, and the checked form that training and the network accept.

use serde::{Deserialize, Serialize};

use super::MappingError;
use crate::robotaxi::statistics::TaskStatistic;

pub use crate::reactions::annotations::CHANNELS as ANNOTATION_CHANNELS;
pub use crate::reactions::features::{
    FAU_LEN as FAU_FEATURES, FRAME_LEN as FRAME_FEATURES, HEAD_LEN as HEAD_FEATURES,
};
/// The pooled frames a window spans around its anchor (`k` before, `l` after).
pub use crate::reactions::windows::WindowSpec as Window;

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
impl Window {
    /// Length of the FAU input vector.
    pub fn fau_inputs(self) -> usize {
        self.frames() * FAU_FEATURES
    }

    /// Length of the head-motion input vector.
    pub fn head_inputs(self) -> usize {
        self.frames() * HEAD_FEATURES
    }

    /// Length of the auxiliary output (annotation bits of every frame).
    pub fn aux_outputs(self) -> usize {
        self.frames() * ANNOTATION_CHANNELS
    }

    /// Values in one flattened window (`frames x 89`).
    pub fn values(self) -> usize {
        self.frames() * FRAME_FEATURES
    }
}

/// Hyper-parameters as written by a person or drawn by the search, not yet validated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHyperParams {
    pub window: Window,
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
    /// Most epochs trained; the model kept is the one of the lowest test loss.
    pub max_epochs: usize,
    /// Stop after this many epochs without a lower test loss (`None`: run all epochs).
    pub patience: Option<usize>,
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

    pub fn window(&self) -> Window {
        self.0.window
    }

    pub fn widths(&self) -> &[usize] {
        &self.0.widths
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
            window: Window::REFERENCE,
            fau_embed: 64,
            head_embed: 32,
            widths: vec![128, 128, 64, 8],
            dropout: 0.6314,
            lambda1: 2.0,
            lambda2: 1.0,
            learning_rate: 0.001,
            batch_size: 8,
            max_epochs: 100,
            patience: Some(20),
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
