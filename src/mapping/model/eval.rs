//! The network in eval mode (running statistics, no dropout): what inference runs.

use pulp::{Simd, WithSimd};

use super::{BN_EPS, Embedding, LEAKY_SLOPE, NetInput, NetOutput, ReactionNet};
use crate::mapping::MappingError;
use crate::mapping::config::Inputs;

impl ReactionNet {
    /// Runs the network in eval mode (running statistics, no dropout): logits and
    /// auxiliary outputs for a batch.
    pub fn forward(&self, input: &NetInput) -> Result<NetOutput, MappingError> {
        self.check(input)?;
        Ok(self.arch.dispatch(EvalPass { net: self, input, aux: true }))
    }

    /// The logits alone in eval mode: the auxiliary head, which only training uses, is
    /// not run (`aux` is empty).
    pub fn classify(&self, input: &NetInput) -> Result<NetOutput, MappingError> {
        self.check(input)?;
        Ok(self.arch.dispatch(EvalPass { net: self, input, aux: false }))
    }

    /// The clamped and centred FAU values and each encoder's output in `embedding`, and
    /// the two outputs side by side in `joined`; an ablated input's embedding is a
    /// constant zero.
    #[inline(always)]
    pub(super) fn embed<S: Simd>(
        &self,
        simd: S,
        input: &NetInput,
        embedding: &mut Embedding,
        joined: &mut Vec<f32>,
    ) {
        let Embedding { fau, fau_out, head_out } = embedding;
        fau.clear();
        fau.extend(input.fau.iter().map(|v| v.clamp(0.0, 1.0) - 0.5));
        let (fau_width, head_width) = (self.facs_input.outputs(), self.pose_input.outputs());
        // Plain branches, not a closure: a closure may not be inlined into the dispatched
        // pass, and outside it the vector instructions are not enabled.
        if self.inputs == Inputs::HeadOnly {
            fau_out.clear();
            fau_out.resize(input.batch * fau_width, 0.0);
        } else {
            self.facs_input.forward(simd, &self.params, fau, fau_out);
        }
        if self.inputs == Inputs::FauOnly {
            head_out.clear();
            head_out.resize(input.batch * head_width, 0.0);
        } else {
            self.pose_input.forward(simd, &self.params, &input.head, head_out);
        }
        joined.clear();
        joined.reserve(input.batch * (fau_width + head_width));
        for (f, h) in
            fau_out.chunks_exact(fau_width.max(1)).zip(head_out.chunks_exact(head_width.max(1)))
        {
            joined.extend_from_slice(f);
            joined.extend_from_slice(h);
        }
    }

    #[inline(always)]
    fn eval<S: Simd>(&self, simd: S, input: &NetInput, with_aux: bool) -> NetOutput {
        let mut h = Vec::new();
        self.embed(simd, input, &mut Embedding::default(), &mut h);
        let mut aux = Vec::new();
        let mut z = Vec::new();
        for (i, block) in self.hidden.iter().enumerate() {
            block.linear.forward(simd, &self.params, &h, &mut z);
            let (mean, var) = (
                &self.running[block.running_mean.clone()],
                &self.running[block.running_var.clone()],
            );
            let (scale, shift) =
                (&self.params[block.scale.clone()], &self.params[block.shift.clone()]);
            let scale: Vec<f32> =
                scale.iter().zip(var).map(|(w, v)| w / (v + BN_EPS).sqrt()).collect();
            let shift: Vec<f32> =
                shift.iter().zip(mean).zip(&scale).map(|((b, m), s)| b - m * s).collect();
            for row in z.chunks_exact_mut(scale.len().max(1)) {
                for ((value, s), b) in row.iter_mut().zip(&scale).zip(&shift) {
                    *value = *value * s + b;
                }
            }
            if i == 0 && with_aux {
                self.fc_rec.forward(simd, &self.params, &z, &mut aux);
            }
            for value in &mut z {
                *value = value.max(*value * LEAKY_SLOPE);
            }
            std::mem::swap(&mut h, &mut z);
        }
        let mut logits = Vec::new();
        self.out.forward(simd, &self.params, &h, &mut logits);
        NetOutput {
            logits,
            outputs: self.out.outputs(),
            aux_width: if with_aux { self.fc_rec.outputs() } else { 0 },
            aux,
        }
    }
}

/// An eval-mode pass, run by [`Arch::dispatch`].
struct EvalPass<'a> {
    net: &'a ReactionNet,
    input: &'a NetInput,
    aux: bool,
}

impl WithSimd for EvalPass<'_> {
    type Output = NetOutput;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> NetOutput {
        self.net.eval(simd, self.input, self.aux)
    }
}
