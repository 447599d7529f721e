//! The training objective (Sec. 5): `CE(z, y) + lambda1 * CE(z_bin, y_bin) + lambda2 * ||a - o||_2`
//! for the reward classes; for the task statistics of Appx. J, cross-entropy (optimality)
//! or mean squared error (values) plus the same auxiliary term, as the paper did. The
//! objective comes with its gradient with respect to the network's two outputs, derived
//! by hand below; the network carries it back through its layers.

use serde::{Deserialize, Serialize};

use super::MappingError;
use super::config::Target;
use super::dataset::Sample;

/// Index of the +6 class, the only positive one.
const POSITIVE: usize = 2;

/// The labels of a batch.
#[derive(Debug, Clone, PartialEq)]
pub enum Labels {
    /// Class indices (reward: 0 for -5, 1 for -1, 2 for +6; optimality: 0 not optimal,
    /// 1 optimal).
    Classes(Vec<usize>),
    /// Values of a task statistic.
    Values(Vec<f32>),
}

impl Labels {
    /// The labels of `samples` for `target`; a label the target cannot learn is an error
    /// (the samples were cut for another target).
    pub fn of(samples: &[&Sample], target: Target) -> Result<Self, MappingError> {
        if let Some(sample) = samples.iter().find(|s| !s.label.fits(target)) {
            return Err(MappingError::Protocol(format!(
                "a sample labelled {:?} cannot train a network for the target `{}`",
                sample.label,
                target.name()
            )));
        }
        Ok(if target.classes().is_some() {
            Self::Classes(samples.iter().filter_map(|s| s.label.class()).collect())
        } else {
            Self::Values(samples.iter().filter_map(|s| s.label.value()).collect())
        })
    }

    fn len(&self) -> usize {
        match self {
            Self::Classes(classes) => classes.len(),
            Self::Values(values) => values.len(),
        }
    }
}

/// Targets of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Targets {
    pub labels: Labels,
    /// `(batch, 10 x frames)` annotation bits, row-major, and a `(batch,)` mask of the
    /// samples that have annotations (1) or not (0); `None` when no sample of the batch
    /// has any.
    pub annotations: Option<(Vec<f32>, Vec<f32>)>,
}

impl Targets {
    /// The targets of `batch` for `target`, whose auxiliary head has `aux_width` outputs;
    /// annotations of another width are an error.
    pub fn of(batch: &[&Sample], target: Target, aux_width: usize) -> Result<Self, MappingError> {
        let labels = Labels::of(batch, target)?;
        if let Some(found) = batch.iter().find_map(|s| s.annotations.as_ref().map(Vec::len))
            && found != aux_width
        {
            return Err(MappingError::Protocol(format!(
                "a sample has {found} annotation values, the network's auxiliary head {aux_width}"
            )));
        }
        let annotated = batch.iter().any(|s| s.annotations.is_some());
        let annotations = annotated.then(|| {
            let mut bits = Vec::with_capacity(batch.len() * aux_width);
            let mut mask = Vec::with_capacity(batch.len());
            for sample in batch {
                match &sample.annotations {
                    Some(values) if values.len() == aux_width => {
                        bits.extend_from_slice(values);
                        mask.push(1.0f32);
                    }
                    _ => {
                        bits.extend(std::iter::repeat_n(0.0f32, aux_width));
                        mask.push(0.0);
                    }
                }
            }
            (bits, mask)
        });
        Ok(Self { labels, annotations })
    }
}

/// The objective of a batch, its main term alone, and its gradient.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    /// All terms.
    pub total: f32,
    /// The cross-entropy or the mean squared error (the score of test and validation sets).
    pub score: f32,
    /// `dtotal/dlogits`, `(batch, outputs)`.
    pub d_logits: Vec<f32>,
    /// `dtotal/daux`, `(batch, aux width)`; `None` when the auxiliary term is off, so the
    /// auxiliary head gets no gradient at all.
    pub d_aux: Option<Vec<f32>>,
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

/// `ln(sum(exp(values)))`, shifted by the largest value so nothing overflows.
fn log_sum_exp(values: &[f32]) -> f32 {
    let top = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    top + values.iter().map(|v| (v - top).exp()).sum::<f32>().ln()
}

/// The softmax of one row of logits.
pub fn softmax(logits: &[f32]) -> Vec<f32> {
    let lse = log_sum_exp(logits);
    logits.iter().map(|z| (z - lse).exp()).collect()
}

/// The main term summed over the batch (the objective and the scores take its mean):
/// cross-entropy of class logits, squared error of values (`logits` has one column).
pub fn main_term_sum(logits: &[f32], labels: &Labels) -> f64 {
    let outputs = logits.len() / labels.len().max(1);
    let rows = logits.chunks_exact(outputs.max(1));
    match labels {
        Labels::Classes(classes) => rows
            .zip(classes)
            .map(|(z, &y)| f64::from(log_sum_exp(z) - z.get(y).copied().unwrap_or(f32::NAN)))
            .sum(),
        Labels::Values(values) => rows.zip(values).map(|(z, &v)| f64::from(z[0] - v).powi(2)).sum(),
    }
}

/// The objective of the network's outputs `logits` (`(batch, outputs)`) and `aux`
/// (`(batch, aux width)`) against `targets`, with its gradient.
///
/// For the reward target the binary prediction is `z_bin = [logsumexp(z_-5, z_-1), z_+6]`,
/// so its log-softmax is `[logsumexp(z_-5, z_-1) - logsumexp(z), z_+6 - logsumexp(z)]`;
/// the sign term is the reward's, so `lambda1` weighs nothing for other targets. The
/// auxiliary term is the L2 norm of `a - o` per sample, averaged over the batch; samples
/// without annotations contribute 0 (with none at all the term is off, as in the
/// paper's ablation).
///
/// Gradients, with `p = softmax(z)` and `B` the batch: the cross-entropy gives
/// `(p - onehot(y)) / B`; the sign term `lambda1 (p - q) / B`, where `q` is `onehot(+6)`
/// for a positive sample and `p` renormalised over the two negative classes (0 for +6)
/// for a negative one; the squared error `2 (z - v) / B`; the auxiliary term
/// `lambda2 mask (o - a) / (B ||a - o||)`, taken as 0 where the norm is 0 (PyTorch's
/// subgradient of the norm there).
pub fn objective(
    logits: &[f32],
    aux: &[f32],
    targets: &Targets,
    weights: LossWeights,
    target: Target,
) -> Objective {
    let batch = targets.labels.len();
    let scale = 1.0 / batch.max(1) as f32;
    let outputs = logits.len() / batch.max(1);
    let mean_main = (main_term_sum(logits, &targets.labels) / batch.max(1) as f64) as f32;
    let mut total = mean_main;
    let mut d_logits = vec![0.0f32; logits.len()];
    let rows = logits.chunks_exact(outputs.max(1)).zip(d_logits.chunks_exact_mut(outputs.max(1)));
    match &targets.labels {
        Labels::Classes(classes) => {
            let lambda1 = if target == Target::Reward { weights.lambda1 as f32 } else { 0.0 };
            let mut binary = 0.0f64;
            for ((z, grad), &y) in rows.zip(classes) {
                let lse = log_sum_exp(z);
                for (j, (g, zj)) in grad.iter_mut().zip(z).enumerate() {
                    *g = scale * ((zj - lse).exp() - f32::from(u8::from(j == y)));
                }
                if lambda1 <= 0.0 {
                    continue;
                }
                let negatives = &z[..POSITIVE];
                let lse_negative = log_sum_exp(negatives);
                binary -= f64::from(if y == POSITIVE { z[POSITIVE] } else { lse_negative } - lse);
                for (j, (g, zj)) in grad.iter_mut().zip(z).enumerate() {
                    let q = match (y == POSITIVE, j == POSITIVE) {
                        (true, positive) => f32::from(u8::from(positive)),
                        (false, true) => 0.0,
                        (false, false) => (zj - lse_negative).exp(),
                    };
                    *g += lambda1 * scale * ((zj - lse).exp() - q);
                }
            }
            total += lambda1 * (binary / batch.max(1) as f64) as f32;
        }
        Labels::Values(values) => {
            for ((z, grad), &v) in rows.zip(values) {
                grad[0] = 2.0 * scale * (z[0] - v);
            }
        }
    }
    let mut d_aux = None;
    if let (Some((annotations, mask)), true) = (&targets.annotations, weights.lambda2 > 0.0) {
        let lambda2 = weights.lambda2 as f32;
        let width = aux.len() / batch.max(1);
        let mut grad = vec![0.0f32; aux.len()];
        let mut term = 0.0f64;
        let rows = aux.chunks_exact(width.max(1)).zip(annotations.chunks_exact(width.max(1)));
        for (((o, a), &m), g) in rows.zip(mask).zip(grad.chunks_exact_mut(width.max(1))) {
            let norm = o.iter().zip(a).map(|(o, a)| (a - o).powi(2)).sum::<f32>().sqrt();
            term += f64::from(norm * m);
            if norm > 0.0 {
                for ((g, o), a) in g.iter_mut().zip(o).zip(a) {
                    *g = lambda2 * m * scale * (o - a) / norm;
                }
            }
        }
        total += lambda2 * (term / batch.max(1) as f64) as f32;
        d_aux = Some(grad);
    }
    Objective { total, score: mean_main, d_logits, d_aux }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::statistics::TaskStatistic;

    const WEIGHTS: LossWeights = LossWeights { lambda1: 2.0, lambda2: 1.0 };

    fn hand_targets() -> Targets {
        Targets {
            labels: Labels::Classes(vec![0, 2]),
            annotations: Some((vec![3.0, 4.0, 1.0, 1.0], vec![1.0, 0.0])),
        }
    }

    /// Hand derivation: logits [0, ln 2, ln 3] give softmax [1/6, 2/6, 3/6].
    #[test]
    fn terms_match_a_hand_computation() {
        let row = [0.0f32, 2f32.ln(), 3f32.ln()];
        let logits = [row, row].concat();
        let aux = [0.0f32, 0.0, 1.0, 1.0];
        let targets = hand_targets();
        let got = objective(&logits, &aux, &targets, WEIGHTS, Target::Reward);
        let ce = (-(1f32 / 6.0).ln() - (0.5f32).ln()) / 2.0;
        // Binary: sample 0 is negative, P = 1/6 + 2/6; sample 1 positive, P = 1/2.
        let binary = -(0.5f32.ln() + 0.5f32.ln()) / 2.0;
        // Aux: |(3, 4)| = 5 for the annotated sample, the other masked out.
        let aux_term = 5.0 / 2.0;
        assert!((got.score - ce).abs() < 1e-6);
        assert!((got.total - (ce + 2.0 * binary + aux_term)).abs() < 1e-5);
        let no_aux = Targets { annotations: None, ..targets.clone() };
        let got = objective(&logits, &aux, &no_aux, WEIGHTS, Target::Reward);
        assert!((got.total - (ce + 2.0 * binary)).abs() < 1e-5);
        assert_eq!(got.d_aux, None);
        // Optimality: the sign term belongs to the reward and is left out.
        let two = [&row[1..], &row[1..]].concat();
        let optimal = Targets { labels: Labels::Classes(vec![1, 0]), ..targets };
        let optimality = Target::Statistic(TaskStatistic::Optimality);
        let got = objective(&two, &aux, &optimal, WEIGHTS, optimality);
        // Softmax of [ln 2, ln 3]: [2/5, 3/5].
        let ce = (-(0.6f32).ln() - (0.4f32).ln()) / 2.0;
        assert!((got.score - ce).abs() < 1e-6);
        assert!((got.total - (ce + aux_term)).abs() < 1e-5);
    }

    /// Values: the mean squared error plus the auxiliary term.
    #[test]
    fn value_targets_take_the_mean_squared_error() {
        let targets = Targets {
            labels: Labels::Values(vec![4.0, -1.0]),
            annotations: Some((vec![0.0, 2.0, 0.0, 0.0], vec![1.0, 1.0])),
        };
        let weights = LossWeights { lambda1: 2.0, lambda2: 0.5 };
        let surprise = Target::Statistic(TaskStatistic::Surprise);
        let got = objective(&[1.0, -2.0], &[0.0; 4], &targets, weights, surprise);
        // ((1 - 4)^2 + (-2 + 1)^2) / 2 = 5; aux (2 + 0) / 2 = 1, weighted 0.5.
        assert!((got.score - 5.0).abs() < 1e-6);
        assert!((got.total - 5.5).abs() < 1e-6);
        // d/dz of the mean squared error: 2 (z - v) / 2.
        assert_eq!(got.d_logits, [-3.0, -1.0]);
        // The second sample's norm is 0: its gradient is 0, not NaN.
        assert_eq!(got.d_aux, Some(vec![0.0, -0.25, 0.0, 0.0]));
    }

    /// The hand-derived gradients against central differences of the objective itself.
    #[test]
    fn gradients_match_finite_differences() {
        let logits = [0.3f32, -1.2, 0.8, 1.5, 0.1, -0.4, -0.2, 0.9, 0.05];
        let aux = [0.5f32, -0.3, 0.2, 0.1, 0.9, -0.6];
        let targets = Targets {
            labels: Labels::Classes(vec![0, 2, 1]),
            annotations: Some((vec![1.0, 0.0, 0.0, 1.0, 1.0, 0.0], vec![1.0, 0.0, 1.0])),
        };
        let got = objective(&logits, &aux, &targets, WEIGHTS, Target::Reward);
        let d_aux = got.d_aux.clone().unwrap();
        let step = 1e-2f32;
        let numeric = |values: &[f32], i: usize, f: &dyn Fn(&[f32]) -> f32| {
            let (mut up, mut down) = (values.to_vec(), values.to_vec());
            up[i] += step;
            down[i] -= step;
            (f(&up) - f(&down)) / (2.0 * step)
        };
        let by_logits = |z: &[f32]| objective(z, &aux, &targets, WEIGHTS, Target::Reward).total;
        let by_aux = |o: &[f32]| objective(&logits, o, &targets, WEIGHTS, Target::Reward).total;
        for (i, g) in got.d_logits.iter().enumerate() {
            let want = numeric(&logits, i, &by_logits);
            assert!((g - want).abs() < 1e-3, "logit {i}: {g} vs {want}");
        }
        for (i, g) in d_aux.iter().enumerate() {
            let want = numeric(&aux, i, &by_aux);
            assert!((g - want).abs() < 1e-3, "aux {i}: {g} vs {want}");
        }
    }
}
