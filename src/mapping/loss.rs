//! The training objective (Sec. 5): `CE(z, y) + lambda1 * CE(z_bin, y_bin) + lambda2 * ||a - o||_2`
//! for the reward classes; for the task statistics of Appx. J, cross-entropy (optimality)
//! or mean squared error (values) plus the same auxiliary term, as the paper did.

use candle_core::{D, Tensor};
use serde::{Deserialize, Serialize};

use super::MappingError;
use super::config::Target;
use super::dataset::Sample;

/// Index of the +6 class, the only positive one.
const POSITIVE: u32 = 2;

/// The labels of a batch.
#[derive(Debug, Clone)]
pub enum Labels {
    /// `(batch,)` u32 class indices (reward: 0 for -5, 1 for -1, 2 for +6; optimality:
    /// 0 not optimal, 1 optimal).
    Classes(Tensor),
    /// `(batch,)` f32 values of a task statistic.
    Values(Tensor),
}

/// Targets of a batch.
#[derive(Debug, Clone)]
pub struct Targets {
    pub labels: Labels,
    /// `(batch, 10 x frames)` annotation bits and a `(batch,)` mask of the samples that
    /// have annotations (1) or not (0); `None` when no sample of the batch has any.
    pub annotations: Option<(Tensor, Tensor)>,
}

/// The loss of a batch and its main term alone: the cross-entropy or the mean squared
/// error (the score of test and validation sets).
#[derive(Debug, Clone)]
pub struct Loss {
    pub total: Tensor,
    pub score: Tensor,
}

/// The objective's weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWeights {
    pub lambda1: f64,
    pub lambda2: f64,
}

/// The objective a model was really trained with: the set's weights as its training data
/// lets them act. Without annotations the auxiliary term is off (the paper's
/// no-auxiliary ablation); `lambda1` weighs only the reward's sign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossUsed {
    pub lambda1: f64,
    pub lambda2: f64,
    /// Training samples with annotations, of all training samples.
    pub annotated_samples: usize,
    pub samples: usize,
}

impl LossUsed {
    /// What `weights` amount to for `target` on the training samples `train`.
    pub fn of(weights: LossWeights, target: Target, train: &[&Sample]) -> Self {
        let annotated_samples = train.iter().filter(|s| s.annotations.is_some()).count();
        Self {
            lambda1: if target == Target::Reward { weights.lambda1 } else { 0.0 },
            lambda2: if annotated_samples > 0 { weights.lambda2 } else { 0.0 },
            annotated_samples,
            samples: train.len(),
        }
    }

    /// What differs from the set's `weights`, said plainly; `None` when nothing does
    /// (`lambda1` for another target than the reward is not an override: it has no term).
    pub fn overrides(&self, weights: LossWeights) -> Option<String> {
        let switched_off = weights.lambda2 > 0.0 && self.lambda2 == 0.0;
        switched_off.then(|| {
            format!(
                "lambda2 = {} switched off: no training sample is annotated, so the auxiliary \
                 term was not trained (the paper's no-auxiliary ablation)",
                weights.lambda2
            )
        })
    }
}

impl std::fmt::Display for LossUsed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "main term")?;
        if self.lambda1 > 0.0 {
            write!(f, " + {} * binary CE", self.lambda1)?;
        }
        if self.lambda2 > 0.0 {
            write!(
                f,
                " + {} * L2(aux) (annotations on {} of {} training samples)",
                self.lambda2, self.annotated_samples, self.samples
            )?;
        } else {
            write!(f, ", no auxiliary term")?;
        }
        Ok(())
    }
}

/// Computes the loss of the network's outputs `logits` and `aux` against `targets`.
///
/// For the reward target the binary prediction is `z_bin = [logsumexp(z_-5, z_-1), z_+6]`,
/// so its log-softmax is `[logsumexp(z_-5, z_-1) - logsumexp(z), z_+6 - logsumexp(z)]`;
/// the sign term is the reward's, so `lambda1` weighs nothing for other targets. The
/// auxiliary term is the L2 norm of `a - o` per sample, averaged over the batch; samples
/// without annotations contribute 0 (with none at all the term is off, as in the
/// paper's ablation).
pub fn loss(
    logits: &Tensor,
    aux: &Tensor,
    targets: &Targets,
    weights: LossWeights,
    target: Target,
) -> Result<Loss, MappingError> {
    let (score, mut total) = match &targets.labels {
        Labels::Classes(classes) => {
            let log_probs = candle_nn::ops::log_softmax(logits, D::Minus1)?;
            let cross_entropy = candle_nn::loss::nll(&log_probs, classes)?;
            let mut total = cross_entropy.clone();
            if target == Target::Reward && weights.lambda1 > 0.0 {
                let negative = log_probs.narrow(1, 0, 2)?.log_sum_exp(D::Minus1)?;
                let positive = log_probs.narrow(1, 2, 1)?.squeeze(1)?;
                let is_positive = classes.eq(POSITIVE)?;
                let picked = is_positive.where_cond(&positive, &negative)?;
                let binary = (picked.mean_all()? * -1.0)?;
                total = (total + (binary * weights.lambda1)?)?;
            }
            (cross_entropy, total)
        }
        Labels::Values(values) => {
            let mse = (logits.squeeze(1)? - values)?.sqr()?.mean_all()?;
            (mse.clone(), mse)
        }
    };
    if let (Some((annotations, mask)), true) = (&targets.annotations, weights.lambda2 > 0.0) {
        let norms = (annotations - aux)?.sqr()?.sum(D::Minus1)?.sqrt()?;
        let aux_term = (norms * mask)?.mean_all()?;
        total = (total + (aux_term * weights.lambda2)?)?;
    }
    Ok(Loss { total, score })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::statistics::TaskStatistic;
    use candle_core::Device;

    fn scalar(t: &Tensor) -> f32 {
        t.to_scalar::<f32>().unwrap()
    }

    /// Hand derivation: logits [0, ln 2, ln 3] give softmax [1/6, 2/6, 3/6].
    #[test]
    fn terms_match_a_hand_computation() {
        let dev = Device::Cpu;
        let logits =
            Tensor::new(&[[0.0f32, 2f32.ln(), 3f32.ln()], [0.0, 2f32.ln(), 3f32.ln()]], &dev)
                .unwrap();
        let aux = Tensor::new(&[[0.0f32, 0.0], [1.0, 1.0]], &dev).unwrap();
        let targets = Targets {
            labels: Labels::Classes(Tensor::new(&[0u32, 2], &dev).unwrap()),
            annotations: Some((
                Tensor::new(&[[3.0f32, 4.0], [1.0, 1.0]], &dev).unwrap(),
                Tensor::new(&[1.0f32, 0.0], &dev).unwrap(),
            )),
        };
        let weights = LossWeights { lambda1: 2.0, lambda2: 1.0 };
        let got = loss(&logits, &aux, &targets, weights, Target::Reward).unwrap();
        let ce = (-(1f32 / 6.0).ln() - (0.5f32).ln()) / 2.0;
        // Binary: sample 0 is negative, P = 1/6 + 2/6; sample 1 positive, P = 1/2.
        let binary = -(0.5f32.ln() + 0.5f32.ln()) / 2.0;
        // Aux: |(3, 4)| = 5 for the annotated sample, the other masked out.
        let aux_term = 5.0 / 2.0;
        assert!((scalar(&got.score) - ce).abs() < 1e-6);
        assert!((scalar(&got.total) - (ce + 2.0 * binary + aux_term)).abs() < 1e-5);
        let no_aux = Targets { annotations: None, ..targets.clone() };
        let got = loss(&logits, &aux, &no_aux, weights, Target::Reward).unwrap();
        assert!((scalar(&got.total) - (ce + 2.0 * binary)).abs() < 1e-5);
        // Optimality: the sign term belongs to the reward and is left out.
        let two = logits.narrow(1, 1, 2).unwrap();
        let optimal = Targets {
            labels: Labels::Classes(Tensor::new(&[1u32, 0], &dev).unwrap()),
            ..targets.clone()
        };
        let got = loss(&two, &aux, &optimal, weights, Target::Statistic(TaskStatistic::Optimality))
            .unwrap();
        // Softmax of [ln 2, ln 3]: [2/5, 3/5].
        let ce = (-(0.6f32).ln() - (0.4f32).ln()) / 2.0;
        assert!((scalar(&got.score) - ce).abs() < 1e-6);
        assert!((scalar(&got.total) - (ce + aux_term)).abs() < 1e-5);
    }

    /// Values: the mean squared error plus the auxiliary term.
    #[test]
    fn value_targets_take_the_mean_squared_error() {
        let dev = Device::Cpu;
        let predicted = Tensor::new(&[[1.0f32], [-2.0]], &dev).unwrap();
        let aux = Tensor::new(&[[0.0f32, 0.0], [0.0, 0.0]], &dev).unwrap();
        let targets = Targets {
            labels: Labels::Values(Tensor::new(&[4.0f32, -1.0], &dev).unwrap()),
            annotations: Some((
                Tensor::new(&[[0.0f32, 2.0], [0.0, 0.0]], &dev).unwrap(),
                Tensor::new(&[1.0f32, 1.0], &dev).unwrap(),
            )),
        };
        let weights = LossWeights { lambda1: 2.0, lambda2: 0.5 };
        let got =
            loss(&predicted, &aux, &targets, weights, Target::Statistic(TaskStatistic::Surprise))
                .unwrap();
        // ((1 - 4)^2 + (-2 + 1)^2) / 2 = 5; aux (2 + 0) / 2 = 1, weighted 0.5.
        assert!((scalar(&got.score) - 5.0).abs() < 1e-6);
        assert!((scalar(&got.total) - 5.5).abs() < 1e-6);
    }
}
