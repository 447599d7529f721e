//! Adam (Kingma and Ba; PyTorch's `torch.optim.Adam` without weight decay) over candle
//! variables, with the moment updates done in one pass per tensor on the host.
//!
//! candle-nn's `AdamW` with weight decay 0 computes the same update, but as about ten
//! tensor operations per variable; for this small network those dominate a training
//! step, so the arithmetic runs here as a plain loop over the values.

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use candle_nn::Optimizer;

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

/// One variable with its first and second moments.
struct Slot {
    var: Var,
    first: Vec<f32>,
    second: Vec<f32>,
}

/// The Adam optimiser.
pub struct Adam {
    slots: Vec<Slot>,
    step: i32,
    config: AdamConfig,
}

impl Optimizer for Adam {
    type Config = AdamConfig;

    fn new(vars: Vec<Var>, config: AdamConfig) -> Result<Self> {
        let slots = vars
            .into_iter()
            .map(|var| {
                let count = var.elem_count();
                Slot { var, first: vec![0.0; count], second: vec![0.0; count] }
            })
            .collect();
        Ok(Self { slots, step: 0, config })
    }

    fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step = self.step.saturating_add(1);
        let AdamConfig { lr, beta1, beta2, eps } = self.config;
        let correction1 = 1.0 - beta1.powi(self.step);
        let correction2 = 1.0 - beta2.powi(self.step);
        let step_size = (lr / correction1) as f32;
        let root2 = correction2.sqrt() as f32;
        let (beta1, beta2, eps) = (beta1 as f32, beta2 as f32, eps as f32);
        for slot in &mut self.slots {
            let Some(grad) = grads.get(slot.var.as_tensor()) else {
                continue;
            };
            let grad = grad.flatten_all()?.to_vec1::<f32>()?;
            let mut theta = slot.var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            for (((value, g), m), v) in
                theta.iter_mut().zip(&grad).zip(&mut slot.first).zip(&mut slot.second)
            {
                *m = beta1 * *m + (1.0 - beta1) * g;
                *v = beta2 * *v + (1.0 - beta2) * g * g;
                *value -= step_size * *m / (v.sqrt() / root2 + eps);
            }
            slot.var.set(&Tensor::from_vec(theta, slot.var.shape(), slot.var.device())?)?;
        }
        Ok(())
    }

    fn learning_rate(&self) -> f64 {
        self.config.lr
    }

    fn set_learning_rate(&mut self, lr: f64) {
        self.config.lr = lr;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;
    use candle_nn::{AdamW, ParamsAdamW};

    /// Same trajectory as candle-nn's `AdamW` with weight decay 0 (which follows PyTorch).
    #[test]
    fn matches_candle_adamw_without_weight_decay() {
        let start = [0.5f32, -1.5, 2.0, 0.0];
        let ours = Var::new(&start, &Device::Cpu).unwrap();
        let theirs = Var::new(&start, &Device::Cpu).unwrap();
        let mut adam = Adam::new(vec![ours.clone()], AdamConfig::with_lr(0.05)).unwrap();
        let params = ParamsAdamW { lr: 0.05, weight_decay: 0.0, ..ParamsAdamW::default() };
        let mut adamw = AdamW::new(vec![theirs.clone()], params).unwrap();
        let target = Tensor::new(&[1.0f32, 2.0, -3.0, 0.5], &Device::Cpu).unwrap();
        for _ in 0..20 {
            let loss =
                |v: &Var| (v.as_tensor() - &target).unwrap().sqr().unwrap().sum_all().unwrap();
            adam.backward_step(&loss(&ours)).unwrap();
            adamw.backward_step(&loss(&theirs)).unwrap();
        }
        let a = ours.as_tensor().to_vec1::<f32>().unwrap();
        let b = theirs.as_tensor().to_vec1::<f32>().unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
        }
        assert!((a[0] - 0.5).abs() > 0.5, "the optimiser moved the values");
    }
}
