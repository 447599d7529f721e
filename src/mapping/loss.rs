//! The training objective (Sec. 5): `CE(z, y) + lambda1 * CE(z_bin, y_bin) + lambda2 * ||a - o||_2`.

use candle_core::{D, Tensor};

use super::MappingError;

/// Index of the +6 class, the only positive one.
const POSITIVE: u32 = 2;

/// Targets of a batch.
#[derive(Debug, Clone)]
pub struct Targets {
    /// `(batch,)` u32 class indices (0: -5, 1: -1, 2: +6).
    pub classes: Tensor,
    /// `(batch, 10 x frames)` annotation bits and a `(batch,)` mask of the samples that
    /// have annotations (1) or not (0); `None` when no sample of the batch has any.
    pub annotations: Option<(Tensor, Tensor)>,
}

/// The loss of a batch and its cross-entropy term alone (the score of test and
/// validation sets).
#[derive(Debug, Clone)]
pub struct Loss {
    pub total: Tensor,
    pub cross_entropy: Tensor,
}

/// The objective's weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWeights {
    pub lambda1: f64,
    pub lambda2: f64,
}

/// Computes the loss of `logits` and `aux` against `targets`.
///
/// The binary prediction is `z_bin = [logsumexp(z_-5, z_-1), z_+6]`, so its log-softmax is
/// `[logsumexp(z_-5, z_-1) - logsumexp(z), z_+6 - logsumexp(z)]`. The auxiliary term is the
/// L2 norm of `a - o` per sample, averaged over the batch; samples without annotations
/// contribute 0 (with none at all the term is off, as in the paper's ablation).
pub fn loss(
    logits: &Tensor,
    aux: &Tensor,
    targets: &Targets,
    weights: LossWeights,
) -> Result<Loss, MappingError> {
    let log_probs = candle_nn::ops::log_softmax(logits, D::Minus1)?;
    let cross_entropy = candle_nn::loss::nll(&log_probs, &targets.classes)?;
    let mut total = cross_entropy.clone();
    if weights.lambda1 > 0.0 {
        let negative = log_probs.narrow(1, 0, 2)?.log_sum_exp(D::Minus1)?;
        let positive = log_probs.narrow(1, 2, 1)?.squeeze(1)?;
        let is_positive = targets.classes.eq(POSITIVE)?;
        let picked = is_positive.where_cond(&positive, &negative)?;
        let binary = (picked.mean_all()? * -1.0)?;
        total = (total + (binary * weights.lambda1)?)?;
    }
    if let (Some((annotations, mask)), true) = (&targets.annotations, weights.lambda2 > 0.0) {
        let norms = (annotations - aux)?.sqr()?.sum(D::Minus1)?.sqrt()?;
        let aux_term = (norms * mask)?.mean_all()?;
        total = (total + (aux_term * weights.lambda2)?)?;
    }
    Ok(Loss { total, cross_entropy })
}

#[cfg(test)]
mod tests {
    use super::*;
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
            classes: Tensor::new(&[0u32, 2], &dev).unwrap(),
            annotations: Some((
                Tensor::new(&[[3.0f32, 4.0], [1.0, 1.0]], &dev).unwrap(),
                Tensor::new(&[1.0f32, 0.0], &dev).unwrap(),
            )),
        };
        let weights = LossWeights { lambda1: 2.0, lambda2: 1.0 };
        let got = loss(&logits, &aux, &targets, weights).unwrap();
        let ce = (-(1f32 / 6.0).ln() - (0.5f32).ln()) / 2.0;
        // Binary: sample 0 is negative, P = 1/6 + 2/6; sample 1 positive, P = 1/2.
        let binary = -(0.5f32.ln() + 0.5f32.ln()) / 2.0;
        // Aux: |(3, 4)| = 5 for the annotated sample, the other masked out.
        let aux_term = 5.0 / 2.0;
        assert!((scalar(&got.cross_entropy) - ce).abs() < 1e-6);
        assert!((scalar(&got.total) - (ce + 2.0 * binary + aux_term)).abs() < 1e-5);
        let no_aux = Targets { annotations: None, ..targets };
        let got = loss(&logits, &aux, &no_aux, weights).unwrap();
        assert!((scalar(&got.total) - (ce + 2.0 * binary)).abs() < 1e-5);
    }
}
