//! Adam (Kingma and Ba; PyTorch's `torch.optim.Adam` without weight decay) over the
//! network's flat parameter buffer, one pass over the values per step.

use std::ops::Range;

/// Settings of [`Adam`] (PyTorch's defaults but the learning rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamConfig {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
}

impl AdamConfig {
    /// PyTorch's betas (0.9, 0.999) and eps 1e-8 at learning rate `lr`.
    pub fn with_lr(lr: f64) -> Self {
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// The Adam optimiser: first and second moments laid out as the parameters.
#[derive(Debug, Clone)]
pub struct Adam {
    first: Vec<f32>,
    second: Vec<f32>,
    step: i32,
    config: AdamConfig,
}

impl Adam {
    /// Adam for `parameters` values, its moments at 0.
    pub fn new(parameters: usize, config: AdamConfig) -> Self {
        Self { first: vec![0.0; parameters], second: vec![0.0; parameters], step: 0, config }
    }

    pub fn learning_rate(&self) -> f64 {
        self.config.lr
    }

    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.lr = lr;
    }

    /// One step: moves the parameters in `trained` (those that have a gradient) against
    /// `grads`; the others and their moments stay as they are, as PyTorch leaves a
    /// parameter whose gradient is `None`.
    #[inline(always)]
    #[expect(
        clippy::inline_always,
        reason = "run inside the network's dispatched training pass, with its vector instructions"
    )]
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], trained: &[Range<usize>]) {
        self.step = self.step.saturating_add(1);
        let AdamConfig { lr, beta1, beta2, eps } = self.config;
        let correction1 = 1.0 - beta1.powi(self.step);
        let correction2 = 1.0 - beta2.powi(self.step);
        let step_size = (lr / correction1) as f32;
        let root2 = correction2.sqrt() as f32;
        let (beta1, beta2, eps) = (beta1 as f32, beta2 as f32, eps as f32);
        for range in trained {
            let values = params[range.clone()].iter_mut().zip(&grads[range.clone()]);
            let moments = self.first[range.clone()].iter_mut().zip(&mut self.second[range.clone()]);
            for ((value, g), (m, v)) in values.zip(moments) {
                *m = beta1 * *m + (1.0 - beta1) * g;
                *v = beta2 * *v + (1.0 - beta2) * g * g;
                *value -= step_size * *m / (v.sqrt() / root2 + eps);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor, Var};
    use candle_nn::{AdamW, Optimizer, ParamsAdamW};

    /// Same trajectory as candle-nn's `AdamW` with weight decay 0 (which follows PyTorch),
    /// on `sum((x - target)^2)`; the last value has no gradient here and stays.
    #[test]
    fn matches_candle_adamw_without_weight_decay() {
        let start = [0.5f32, -1.5, 2.0, 0.0];
        let target = [1.0f32, 2.0, -3.0, 0.5];
        let mut ours = start.to_vec();
        let theirs = Var::new(&start[..3], &Device::Cpu).unwrap();
        let mut adam = Adam::new(4, AdamConfig::with_lr(0.05));
        let params = ParamsAdamW { lr: 0.05, weight_decay: 0.0, ..ParamsAdamW::default() };
        let mut adamw = AdamW::new(vec![theirs.clone()], params).unwrap();
        let goal = Tensor::new(&target[..3], &Device::Cpu).unwrap();
        for _ in 0..20 {
            let grads: Vec<f32> = ours.iter().zip(&target).map(|(x, t)| 2.0 * (x - t)).collect();
            adam.step(&mut ours, &grads, std::slice::from_ref(&(0..3)));
            let loss = (theirs.as_tensor() - &goal).unwrap().sqr().unwrap().sum_all().unwrap();
            adamw.backward_step(&loss).unwrap();
        }
        let b = theirs.as_tensor().to_vec1::<f32>().unwrap();
        for (x, y) in ours.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{ours:?} vs {b:?}");
        }
        assert!((ours[0] - 0.5).abs() > 0.5, "the optimiser moved the values");
        assert!(ours[3].abs() < f32::MIN_POSITIVE, "{ours:?}");
    }
}
