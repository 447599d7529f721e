//! The network in training mode: the forward pass with batch statistics and dropout,
//! the backward pass through every layer, and the Adam update, in one dispatched pass.

use std::ops::Range;

use pulp::{Simd, WithSimd};
use rand::Rng;
use rand::distr::Bernoulli;
use rand_chacha::ChaCha8Rng;

use super::{BN_EPS, BN_MOMENTUM, Block, Embedding, LEAKY_SLOPE, NetInput, NetOutput, ReactionNet};
use crate::mapping::MappingError;
use crate::mapping::config::Inputs;
use crate::mapping::dataset::Sample;
use crate::mapping::loss::{LossWeights, Objective, Targets, objective};
use crate::mapping::optim::Adam;

/// How training mode treats a batch (its inputs are in the [`Workspace`]): its targets,
/// the objective's weights, and the random stream the dropout masks are drawn from.
struct TrainingBatch<'a> {
    targets: &'a Targets,
    weights: LossWeights,
    rng: &'a mut ChaCha8Rng,
}

/// One pass of training mode over a batch: the outputs, the objective and the gradient
/// of every parameter that has one.
#[derive(Debug, Clone)]
pub struct Backprop {
    pub output: NetOutput,
    pub objective: Objective,
    /// Laid out as the parameters.
    grads: Vec<f32>,
    /// The parameter ranges that got a gradient: not the auxiliary head when the
    /// auxiliary term is off, nor the encoder of an ablated input. Adam leaves the others
    /// untouched, moments included, as PyTorch does for a parameter without a gradient.
    trained: Vec<Range<usize>>,
}

/// What a block's training-mode forward pass keeps for the backward pass (its input is
/// in [`Workspace::activations`]).
#[derive(Debug, Clone, Default)]
struct Kept {
    /// The pre-activations `z`, then normalised in place: `(z - mean) / sqrt(var + eps)`.
    normalised: Vec<f32>,
    /// The batch mean and biased variance of `z` per feature.
    mean: Vec<f32>,
    var: Vec<f32>,
    /// `1 / sqrt(var + eps)` per feature.
    inv_std: Vec<f32>,
    /// BatchNorm's output (the LeakyReLU's input, and the auxiliary head's for the first).
    normed: Vec<f32>,
    /// The dropout mask (0 or `1 / keep`); empty without dropout.
    mask: Vec<f32>,
}

/// Every buffer of a training pass, held by a trainer from step to step: each is sized by
/// the first batch and reused after, so a step allocates none of them.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    input: NetInput,
    embedding: Embedding,
    /// The input of every hidden block, then the output head's.
    activations: Vec<Vec<f32>>,
    blocks: Vec<Kept>,
    aux: Vec<f32>,
    logits: Vec<f32>,
    /// Laid out as the parameters; only the `trained` ranges hold this step's values.
    grads: Vec<f32>,
    trained: Vec<Range<usize>>,
    /// `dL/dh` of the layer being undone, and of its input.
    d_h: Vec<f32>,
    d_input: Vec<f32>,
    /// One encoder's columns of `dL/dh`.
    d_embedding: Vec<f32>,
}

impl ReactionNet {
    /// One pass of training mode over `batch` (batch statistics, which move the running
    /// ones, and dropout masks drawn from `rng` row by row, block by block): outputs,
    /// objective and gradients, the parameters unchanged.
    pub fn backprop(
        &mut self,
        batch: &[&Sample],
        weights: LossWeights,
        rng: &mut ChaCha8Rng,
    ) -> Result<Backprop, MappingError> {
        let mut work = Workspace::default();
        let objective = self.training_pass(batch, weights, rng, None, &mut work)?;
        let output = NetOutput {
            logits: work.logits,
            outputs: self.out.outputs(),
            aux: work.aux,
            aux_width: self.fc_rec.outputs(),
        };
        Ok(Backprop { output, objective, grads: work.grads, trained: work.trained })
    }

    /// One Adam step on `batch` (as [`Self::backprop`], then the update in the same
    /// pass) in the buffers of `work`; returns the objective.
    pub(in crate::mapping) fn train_step(
        &mut self,
        batch: &[&Sample],
        weights: LossWeights,
        rng: &mut ChaCha8Rng,
        adam: &mut Adam,
        work: &mut Workspace,
    ) -> Result<f32, MappingError> {
        Ok(self.training_pass(batch, weights, rng, Some(adam), work)?.total)
    }

    fn training_pass(
        &mut self,
        batch: &[&Sample],
        weights: LossWeights,
        rng: &mut ChaCha8Rng,
        adam: Option<&mut Adam>,
        work: &mut Workspace,
    ) -> Result<Objective, MappingError> {
        work.input.set_samples(batch, self.window)?;
        let targets = Targets::of(batch, self.target, self.window.aux_outputs())?;
        let arch = self.arch;
        let batch = TrainingBatch { targets: &targets, weights, rng };
        Ok(arch.dispatch(TrainPass { net: self, batch, adam, work }))
    }

    /// The gradient of tensor `name` in `pass`; `None` for a tensor that got none (see
    /// [`Backprop`]) or that is not a parameter.
    pub fn gradient<'a>(&self, pass: &'a Backprop, name: &str) -> Option<&'a [f32]> {
        let slot = self.slots.iter().find(|slot| slot.name == name && !slot.running)?;
        pass.trained
            .iter()
            .any(|range| range.start <= slot.range.start && slot.range.end <= range.end)
            .then(|| &pass.grads[slot.range.clone()])
    }

    /// Training mode, forward then backward, in the buffers of `work`; with `adam`, the
    /// update as well.
    #[inline(always)]
    #[expect(
        clippy::too_many_lines,
        reason = "one pass through the layers and back, each step beside the one it undoes"
    )]
    fn train_pass<S: Simd>(
        &mut self,
        simd: S,
        batch: TrainingBatch<'_>,
        adam: Option<&mut Adam>,
        work: &mut Workspace,
    ) -> Objective {
        let TrainingBatch { targets, weights, rng } = batch;
        let rows = work.input.batch;
        let depth = self.hidden.len();
        work.activations.resize_with(depth + 1, Vec::new);
        work.blocks.resize_with(depth, Kept::default);
        self.embed(simd, &work.input, &mut work.embedding, &mut work.activations[0]);
        work.aux.clear();
        let keep = 1.0 - self.dropout;
        let dropout = (self.dropout > 0.0).then(|| Bernoulli::new(keep).ok()).flatten();
        let unbiased = rows as f64 / (rows.max(2) - 1) as f64;
        for (i, (block, kept)) in self.hidden.iter().zip(&mut work.blocks).enumerate() {
            let (inputs, outputs) = work.activations.split_at_mut(i + 1);
            let next = &mut outputs[0];
            block.linear.forward(simd, &self.params, &inputs[i], &mut kept.normalised);
            let width = block.scale.len();
            batch_statistics(&kept.normalised, width, &mut kept.mean, &mut kept.var);
            let running_mean = &mut self.running[block.running_mean.clone()];
            for (r, m) in running_mean.iter_mut().zip(&kept.mean) {
                *r = *r * (1.0 - BN_MOMENTUM) as f32 + m * BN_MOMENTUM as f32;
            }
            let running_var = &mut self.running[block.running_var.clone()];
            for (r, v) in running_var.iter_mut().zip(&kept.var) {
                *r = *r * (1.0 - BN_MOMENTUM) as f32 + v * (BN_MOMENTUM * unbiased) as f32;
            }
            kept.inv_std.clear();
            kept.inv_std.extend(kept.var.iter().map(|v| 1.0 / (v + BN_EPS).sqrt()));
            let (scale, shift) =
                (&self.params[block.scale.clone()], &self.params[block.shift.clone()]);
            let Kept { normalised, mean, inv_std, normed, mask, .. } = kept;
            normed.clear();
            normed.resize(normalised.len(), 0.0);
            for (x_row, n_row) in
                normalised.chunks_exact_mut(width.max(1)).zip(normed.chunks_exact_mut(width.max(1)))
            {
                for j in 0..width {
                    x_row[j] = (x_row[j] - mean[j]) * inv_std[j];
                    n_row[j] = x_row[j] * scale[j] + shift[j];
                }
            }
            if i == 0 {
                self.fc_rec.forward(simd, &self.params, normed, &mut work.aux);
            }
            next.clear();
            next.extend(normed.iter().map(|v| v.max(v * LEAKY_SLOPE)));
            mask.clear();
            if let Some(draw) = dropout {
                let kept_scale = (1.0 / keep) as f32;
                mask.extend(next.iter().map(|_| if rng.sample(draw) { kept_scale } else { 0.0 }));
            }
            for (value, m) in next.iter_mut().zip(mask.iter()) {
                *value *= m;
            }
        }
        self.out.forward(simd, &self.params, &work.activations[depth], &mut work.logits);
        let objective = objective(&work.logits, &work.aux, targets, weights, self.target);

        let params = &self.params;
        let Workspace {
            input,
            embedding,
            activations,
            blocks,
            grads,
            trained,
            d_h,
            d_input,
            d_embedding,
            ..
        } = work;
        grads.resize(params.len(), 0.0);
        trained.clear();
        trained.push(self.out.all());
        d_h.clear();
        d_h.resize(activations[depth].len(), 0.0);
        self.out.backward(simd, params, &activations[depth], &objective.d_logits, grads, Some(d_h));
        for (i, (block, kept)) in self.hidden.iter().zip(blocks.iter()).enumerate().rev() {
            for (d, n) in d_h.iter_mut().zip(&kept.normed) {
                *d *= if *n > 0.0 { 1.0 } else { LEAKY_SLOPE };
            }
            for (d, m) in d_h.iter_mut().zip(&kept.mask) {
                *d *= m;
            }
            if i == 0
                && let Some(d_aux) = &objective.d_aux
            {
                self.fc_rec.backward(simd, params, &kept.normed, d_aux, grads, Some(d_h));
                trained.push(self.fc_rec.all());
            }
            norm_backward(block, params, kept, d_h, grads);
            trained.push(block.scale.start..block.shift.end);
            d_input.clear();
            d_input.resize(activations[i].len(), 0.0);
            block.linear.backward(simd, params, &activations[i], d_h, grads, Some(d_input));
            trained.push(block.linear.all());
            std::mem::swap(d_h, d_input);
        }
        let fau_width = self.facs_input.outputs();
        let joined = fau_width + self.pose_input.outputs();
        if self.inputs != Inputs::HeadOnly {
            columns(d_h, joined, 0..fau_width, d_embedding);
            self.facs_input.backward(simd, params, &embedding.fau, d_embedding, grads, None);
            trained.push(self.facs_input.all());
        }
        if self.inputs != Inputs::FauOnly {
            columns(d_h, joined, fau_width..joined, d_embedding);
            self.pose_input.backward(simd, params, &input.head, d_embedding, grads, None);
            trained.push(self.pose_input.all());
        }
        if let Some(adam) = adam {
            adam.step(&mut self.params, grads, trained);
        }
        objective
    }
}

/// The columns `range` of every row of `values` (`rows x width`), in `out`'s buffer.
#[inline(always)]
fn columns(values: &[f32], width: usize, range: Range<usize>, out: &mut Vec<f32>) {
    out.clear();
    for row in values.chunks_exact(width.max(1)) {
        out.extend_from_slice(&row[range.clone()]);
    }
}

/// The batch mean and biased variance of every column of `z` (`rows x width`), in the
/// buffers `mean` and `var`.
#[inline(always)]
fn batch_statistics(z: &[f32], width: usize, mean: &mut Vec<f32>, var: &mut Vec<f32>) {
    let rows = (z.len() / width.max(1)).max(1) as f32;
    mean.clear();
    mean.resize(width, 0.0);
    for row in z.chunks_exact(width.max(1)) {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v;
        }
    }
    for m in mean.iter_mut() {
        *m /= rows;
    }
    var.clear();
    var.resize(width, 0.0);
    for row in z.chunks_exact(width.max(1)) {
        for ((s, v), m) in var.iter_mut().zip(row).zip(mean.iter()) {
            *s += (v - m) * (v - m);
        }
    }
    for s in var.iter_mut() {
        *s /= rows;
    }
}

/// BatchNorm's backward pass in training mode: sets the scale's and shift's gradients
/// and turns `d` from `dL/dn` into `dL/dz`. With `x = (z - mean) inv_std` and
/// `n = scale x + shift` over a batch of `B`:
/// `dz = scale inv_std / B (B dn - sum(dn) - x sum(dn x))`, `dscale = sum(dn x)`,
/// `dshift = sum(dn)`.
#[inline(always)]
fn norm_backward(block: &Block, params: &[f32], kept: &Kept, d: &mut [f32], grads: &mut [f32]) {
    let width = block.scale.len().max(1);
    let rows = (d.len() / width) as f32;
    let (d_scale, d_shift) = grads[block.scale.start..block.shift.end].split_at_mut(width);
    d_scale.fill(0.0);
    d_shift.fill(0.0);
    for (d_row, x_row) in d.chunks_exact(width).zip(kept.normalised.chunks_exact(width)) {
        for j in 0..width {
            d_scale[j] += d_row[j] * x_row[j];
            d_shift[j] += d_row[j];
        }
    }
    let scale = &params[block.scale.clone()];
    for (d_row, x_row) in d.chunks_exact_mut(width).zip(kept.normalised.chunks_exact(width)) {
        for j in 0..width {
            let factor = scale[j] * kept.inv_std[j] / rows;
            d_row[j] = factor * (rows * d_row[j] - d_shift[j] - x_row[j] * d_scale[j]);
        }
    }
}

/// A training-mode pass, run by [`Arch::dispatch`].
struct TrainPass<'a> {
    net: &'a mut ReactionNet,
    batch: TrainingBatch<'a>,
    adam: Option<&'a mut Adam>,
    work: &'a mut Workspace,
}

impl WithSimd for TrainPass<'_> {
    type Output = Objective;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Objective {
        self.net.train_pass(simd, self.batch, self.adam, self.work)
    }
}
