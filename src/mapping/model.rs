//! The reaction network (MAPPING.md): separate FAU and head-motion encoders, an MLP of
//! Linear/BatchNorm/LeakyReLU/Dropout blocks, an output head sized by the target (the
//! three reward classes, two optimality classes, or one value) and an auxiliary
//! annotation head on the first BatchNorm's output.

use candle_core::Var;
use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::MappingError;
use super::config::{CLASSES, FAU_FEATURES, FRAME_FEATURES, HyperParams, Inputs, Target, Window};
use super::dataset::Sample;
use super::dense::Dense;

/// Slope of the LeakyReLU for negative inputs (PyTorch's default).
const LEAKY_SLOPE: f64 = 0.01;
/// BatchNorm epsilon and momentum, as in the reference (PyTorch defaults).
const BN_EPS: f64 = 1e-5;
const BN_MOMENTUM: f64 = 0.1;

/// A batch of windows split into the network's two inputs.
#[derive(Debug, Clone)]
pub struct NetInput {
    /// `(batch, frames x 35)` FAU values, frame 0 first, before clamping.
    pub fau: Tensor,
    /// `(batch, frames x 54)` head-motion values, frame 0 first.
    pub head: Tensor,
}

impl NetInput {
    /// Splits flattened windows (`frames x 89` values each, frame-major) into the two inputs.
    pub fn from_windows<'a>(
        windows: impl ExactSizeIterator<Item = &'a [f32]>,
        window: Window,
        device: &Device,
    ) -> Result<Self, MappingError> {
        let batch = windows.len();
        let mut fau = Vec::with_capacity(batch * window.fau_inputs());
        let mut head = Vec::with_capacity(batch * window.head_inputs());
        for values in windows {
            if values.len() != window.values() {
                return Err(MappingError::WindowSize {
                    expected: window.values(),
                    found: values.len(),
                });
            }
            for frame in values.chunks_exact(FRAME_FEATURES) {
                let (au, motion) = frame.split_at(FAU_FEATURES);
                fau.extend_from_slice(au);
                head.extend_from_slice(motion);
            }
        }
        Ok(Self {
            fau: Tensor::from_vec(fau, (batch, window.fau_inputs()), device)?,
            head: Tensor::from_vec(head, (batch, window.head_inputs()), device)?,
        })
    }

    /// The inputs of a batch of samples.
    pub fn from_samples(
        samples: &[&Sample],
        window: Window,
        device: &Device,
    ) -> Result<Self, MappingError> {
        let mut fau = Vec::with_capacity(samples.len() * window.fau_inputs());
        let mut head = Vec::with_capacity(samples.len() * window.head_inputs());
        for sample in samples {
            if sample.fau.len() != window.fau_inputs() || sample.head.len() != window.head_inputs()
            {
                return Err(MappingError::WindowSize {
                    expected: window.values(),
                    found: sample.fau.len() + sample.head.len(),
                });
            }
            fau.extend_from_slice(&sample.fau);
            head.extend_from_slice(&sample.head);
        }
        Ok(Self {
            fau: Tensor::from_vec(fau, (samples.len(), window.fau_inputs()), device)?,
            head: Tensor::from_vec(head, (samples.len(), window.head_inputs()), device)?,
        })
    }

    pub fn batch_size(&self) -> usize {
        self.fau.dims().first().copied().unwrap_or(0)
    }
}

/// What the network returns for a batch.
#[derive(Debug, Clone)]
pub struct NetOutput {
    /// `(batch, outputs)`: logits of the target's classes (-5, -1, +6 for the reward;
    /// not optimal, optimal), or the predicted value in one column for a value target.
    pub logits: Tensor,
    /// `(batch, 10 x frames)` auxiliary annotation outputs.
    pub aux: Tensor,
}

/// How a forward pass treats BatchNorm and Dropout.
#[derive(Debug)]
pub enum Mode<'a> {
    /// Running statistics, no dropout.
    Eval,
    /// Batch statistics (updating the running ones) and dropout masks drawn from the RNG.
    Train(&'a mut ChaCha8Rng),
}

/// One hidden block: Linear, BatchNorm, then LeakyReLU and Dropout.
#[derive(Debug, Clone)]
struct Block {
    linear: Dense,
    norm: Norm,
}

/// PyTorch's `BatchNorm1d` on `(batch, features)` inputs: in training, batch statistics
/// (biased variance) normalise and the running ones move by the momentum (unbiased
/// variance); in eval mode the running ones normalise.
///
/// candle-nn's `BatchNorm` computes the same (a test checks it) through the transposes
/// and copies that spatial inputs need, about twice the operations of this 2-D case,
/// which matters at batch 8.
#[derive(Debug, Clone)]
struct Norm {
    weight: Tensor,
    bias: Tensor,
    running_mean: Var,
    running_var: Var,
}

impl Norm {
    fn new(width: usize, vb: &VarBuilder) -> Result<Self, MappingError> {
        let get =
            |name: &str, value: f64| vb.get_with_hints(width, name, candle_nn::Init::Const(value));
        Ok(Self {
            weight: get("weight", 1.0)?,
            bias: get("bias", 0.0)?,
            running_mean: Var::from_tensor(&get("running_mean", 0.0)?)?,
            running_var: Var::from_tensor(&get("running_var", 1.0)?)?,
        })
    }

    fn forward_t(&self, x: &Tensor, train: bool) -> Result<Tensor, MappingError> {
        if !train {
            let scale =
                self.weight.div(&(self.running_var.as_detached_tensor() + BN_EPS)?.sqrt()?)?;
            let shift = self.bias.sub(&self.running_mean.as_detached_tensor().mul(&scale)?)?;
            return Ok(x.broadcast_mul(&scale)?.broadcast_add(&shift)?);
        }
        let mean = x.mean_keepdim(0)?;
        let centred = x.broadcast_sub(&mean)?;
        let variance = centred.sqr()?.mean_keepdim(0)?;
        self.update_running(&mean, &variance, x.dim(0)?)?;
        let scale = self.weight.broadcast_div(&(variance + BN_EPS)?.sqrt()?)?;
        Ok(centred.broadcast_mul(&scale)?.broadcast_add(&self.bias)?)
    }

    /// Moves the running statistics towards the batch's (outside the autograd graph).
    fn update_running(
        &self,
        mean: &Tensor,
        variance: &Tensor,
        batch: usize,
    ) -> Result<(), MappingError> {
        let unbiased = batch as f64 / (batch.max(2) - 1) as f64;
        let keep = 1.0 - BN_MOMENTUM;
        let mean = mean.detach().squeeze(0)?;
        let variance = variance.detach().squeeze(0)?;
        let next_mean = ((self.running_mean.as_detached_tensor() * keep)? + (mean * BN_MOMENTUM)?)?;
        let next_var = ((self.running_var.as_detached_tensor() * keep)?
            + (variance * (BN_MOMENTUM * unbiased))?)?;
        self.running_mean.set(&next_mean)?;
        self.running_var.set(&next_var)?;
        Ok(())
    }
}

/// The reaction mapping network, built from a [`VarBuilder`] with the reference's names.
#[derive(Debug, Clone)]
pub struct ReactionNet {
    facs_input: Dense,
    pose_input: Dense,
    hidden: Vec<Block>,
    out: Dense,
    fc_rec: Dense,
    dropout: f64,
    window: Window,
    target: Target,
    inputs: Inputs,
}

/// How a tensor starts before training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Init {
    /// Uniform in `+-1/sqrt(fan_in)`, PyTorch's default for Linear weights and biases.
    Uniform { fan_in: usize },
    /// Every value the same (BatchNorm weight 1, bias 0, mean 0, variance 1).
    Const(f32),
}

/// One tensor of the network: its reference name, shape and initialisation.
#[derive(Debug, Clone, PartialEq)]
pub struct TensorSpec {
    pub name: String,
    pub shape: Vec<usize>,
    pub init: Init,
}

/// Every tensor of the network for these hyper-parameters, in the reference's state-dict
/// order (`num_batches_tracked` excepted: nothing uses it).
pub fn tensor_specs(hp: &HyperParams) -> Vec<TensorSpec> {
    let window = hp.window();
    let mut specs = Vec::new();
    let linear = |specs: &mut Vec<TensorSpec>, name: &str, inputs: usize, outputs: usize| {
        let init = Init::Uniform { fan_in: inputs };
        specs.push(TensorSpec {
            name: format!("{name}.weight"),
            shape: vec![outputs, inputs],
            init,
        });
        specs.push(TensorSpec { name: format!("{name}.bias"), shape: vec![outputs], init });
    };
    linear(&mut specs, "facs_input", window.fau_inputs(), hp.fau_embed);
    linear(&mut specs, "pose_input", window.head_inputs(), hp.head_embed);
    let mut inputs = hp.fau_embed + hp.head_embed;
    for (i, &width) in hp.widths().iter().enumerate() {
        linear(&mut specs, &format!("hidden.{}", 4 * i), inputs, width);
        for (field, value) in
            [("weight", 1.0), ("bias", 0.0), ("running_mean", 0.0), ("running_var", 1.0)]
        {
            specs.push(TensorSpec {
                name: format!("hidden.{}.{field}", 4 * i + 1),
                shape: vec![width],
                init: Init::Const(value),
            });
        }
        inputs = width;
    }
    linear(&mut specs, "out", inputs, hp.target.outputs());
    linear(&mut specs, "fc_rec", hp.first_width(), window.aux_outputs());
    specs
}

/// A [`VarMap`] holding every tensor of [`tensor_specs`], initialised in that order with
/// draws from `rng`.
pub fn init_varmap(hp: &HyperParams, rng: &mut ChaCha8Rng) -> Result<VarMap, MappingError> {
    let tensors = tensor_specs(hp).into_iter().map(|spec| {
        let count: usize = spec.shape.iter().product();
        let values: Vec<f32> = match spec.init {
            Init::Const(value) => vec![value; count],
            Init::Uniform { fan_in } => {
                let bound = 1.0 / (fan_in as f32).sqrt();
                (0..count).map(|_| rng.random_range(-bound..bound)).collect()
            }
        };
        (spec.name, values, spec.shape)
    });
    varmap_from(tensors)
}

/// A [`VarMap`] of the given named values.
pub(crate) fn varmap_from(
    tensors: impl Iterator<Item = (String, Vec<f32>, Vec<usize>)>,
) -> Result<VarMap, MappingError> {
    let varmap = VarMap::new();
    {
        let mut data = varmap.data().lock().map_err(|_| MappingError::Poisoned)?;
        for (name, values, shape) in tensors {
            let tensor = Tensor::from_vec(values, shape, &Device::Cpu)?;
            data.insert(name, candle_core::Var::from_tensor(&tensor)?);
        }
    }
    Ok(varmap)
}

impl ReactionNet {
    /// Builds the network from a [`VarBuilder`] (its tensors named as in MAPPING.md).
    pub fn new(hp: &HyperParams, vb: &VarBuilder) -> Result<Self, MappingError> {
        let window = hp.window();
        let linear = |inputs, outputs, name: &str| Dense::new(inputs, outputs, &vb.pp(name));
        let facs_input = linear(window.fau_inputs(), hp.fau_embed, "facs_input")?;
        let pose_input = linear(window.head_inputs(), hp.head_embed, "pose_input")?;
        let mut hidden = Vec::with_capacity(hp.widths().len());
        let mut inputs = hp.fau_embed + hp.head_embed;
        for (i, &width) in hp.widths().iter().enumerate() {
            let block = vb.pp("hidden");
            hidden.push(Block {
                linear: Dense::new(inputs, width, &block.pp(4 * i))?,
                norm: Norm::new(width, &block.pp(4 * i + 1))?,
            });
            inputs = width;
        }
        Ok(Self {
            facs_input,
            pose_input,
            hidden,
            out: linear(inputs, hp.target.outputs(), "out")?,
            fc_rec: linear(hp.first_width(), window.aux_outputs(), "fc_rec")?,
            dropout: hp.dropout,
            window,
            target: hp.target,
            inputs: hp.inputs,
        })
    }

    /// Builds the network over the tensors of `varmap` (shapes already checked).
    pub fn from_varmap(hp: &HyperParams, varmap: &VarMap) -> Result<Self, MappingError> {
        Self::new(hp, &VarBuilder::from_varmap(varmap, DType::F32, &Device::Cpu))
    }

    pub fn window(&self) -> Window {
        self.window
    }

    pub fn target(&self) -> Target {
        self.target
    }

    /// Runs the network: logits and auxiliary outputs for a batch.
    pub fn forward_t(
        &self,
        input: &NetInput,
        mut mode: Mode<'_>,
    ) -> Result<NetOutput, MappingError> {
        let train = matches!(mode, Mode::Train(_));
        let fau = (input.fau.clamp(0f32, 1f32)? - 0.5)?;
        let mut fau = self.facs_input.forward(&fau)?;
        let mut head = self.pose_input.forward(&input.head)?;
        // An ablated input's embedding is a constant zero, so no gradient reaches it.
        match self.inputs {
            Inputs::Both => {}
            Inputs::FauOnly => head = head.zeros_like()?,
            Inputs::HeadOnly => fau = fau.zeros_like()?,
        }
        let mut h = Tensor::cat(&[&fau, &head], 1)?;
        let mut aux = None;
        for block in &self.hidden {
            let normed = block.norm.forward_t(&block.linear.forward(&h)?, train)?;
            if aux.is_none() {
                aux = Some(self.fc_rec.forward(&normed)?);
            }
            h = normed.maximum(&(&normed * LEAKY_SLOPE)?)?;
            if let Mode::Train(rng) = &mut mode {
                h = self.drop(&h, rng)?;
            }
        }
        Ok(NetOutput {
            logits: self.out.forward(&h)?,
            aux: aux.expect("check() requires at least one hidden block"),
        })
    }

    /// Inverted dropout with a mask drawn from our RNG (candle's CPU seed is not usable).
    fn drop(&self, h: &Tensor, rng: &mut ChaCha8Rng) -> Result<Tensor, MappingError> {
        if self.dropout <= 0.0 {
            return Ok(h.clone());
        }
        let keep = 1.0 - self.dropout;
        let scale = (1.0 / keep) as f32;
        let mask: Vec<f32> =
            (0..h.elem_count()).map(|_| if rng.random_bool(keep) { scale } else { 0.0 }).collect();
        Ok((h * Tensor::from_vec(mask, h.shape(), h.device())?)?)
    }
}

/// Class probabilities (softmax of the logits), one row per window.
pub fn probabilities(logits: &Tensor) -> Result<Vec<[f32; CLASSES]>, MappingError> {
    let probs = candle_nn::ops::softmax(logits, 1)?.to_vec2::<f32>()?;
    Ok(probs
        .into_iter()
        .map(|row| {
            let mut out = [0.0; CLASSES];
            for (slot, value) in out.iter_mut().zip(row) {
                *slot = value;
            }
            out
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn small() -> HyperParams {
        let mut raw = super::super::config::RawHyperParams::paper();
        raw.window = Window { before: 1, after: 2 };
        raw.widths = vec![16, 8];
        raw.fau_embed = 8;
        raw.head_embed = 4;
        raw.check().unwrap()
    }

    #[test]
    fn shapes_follow_the_reference_order_and_names() {
        let names: Vec<String> =
            tensor_specs(&HyperParams::paper()).into_iter().map(|spec| spec.name).collect();
        assert_eq!(names.len(), 32);
        assert_eq!(
            names[..6],
            [
                "facs_input.weight",
                "facs_input.bias",
                "pose_input.weight",
                "pose_input.bias",
                "hidden.0.weight",
                "hidden.0.bias"
            ]
        );
        assert_eq!(
            names[6..10],
            ["hidden.1.weight", "hidden.1.bias", "hidden.1.running_mean", "hidden.1.running_var"]
        );
        assert_eq!(names[28..], ["out.weight", "out.bias", "fc_rec.weight", "fc_rec.bias"]);
    }

    #[test]
    fn forward_gives_batch_shaped_outputs_and_same_seed_same_init() {
        let hp = small();
        let a = init_varmap(&hp, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let b = init_varmap(&hp, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let get = |m: &VarMap| {
            m.data().lock().unwrap()["hidden.4.weight"]
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        assert_eq!(get(&a), get(&b));
        let net = ReactionNet::from_varmap(&hp, &a).unwrap();
        let window = vec![0.5f32; hp.window().values()];
        let windows = [window.as_slice(), window.as_slice(), window.as_slice()];
        let input = NetInput::from_windows(windows.into_iter(), hp.window(), &Device::Cpu).unwrap();
        let out = net.forward_t(&input, Mode::Train(&mut ChaCha8Rng::seed_from_u64(1))).unwrap();
        assert_eq!(out.logits.dims(), [3, 3]);
        assert_eq!(out.aux.dims(), [3, 40]);
        let probs = probabilities(&net.forward_t(&input, Mode::Eval).unwrap().logits).unwrap();
        assert!((probs[0].iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    /// Our BatchNorm against candle-nn's in both modes, running statistics included.
    #[test]
    fn norm_matches_candle_nn_batch_norm() {
        let dev = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let values: Vec<f32> = (0..8 * 6).map(|_| rng.random_range(-2.0..3.0)).collect();
        let x = Tensor::from_vec(values, (8, 6), &dev).unwrap();
        let ours_map = VarMap::new();
        let ours = Norm::new(6, &VarBuilder::from_varmap(&ours_map, DType::F32, &dev)).unwrap();
        let theirs_map = VarMap::new();
        let config =
            candle_nn::BatchNormConfig { eps: BN_EPS, momentum: BN_MOMENTUM, ..Default::default() };
        let theirs = candle_nn::batch_norm(
            6,
            config,
            VarBuilder::from_varmap(&theirs_map, DType::F32, &dev),
        )
        .unwrap();
        let flat = |t: Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        for train in [true, true, false] {
            let a = flat(ours.forward_t(&x, train).unwrap());
            let b = flat(candle_nn::ModuleT::forward_t(&theirs, &x, train).unwrap());
            for (p, q) in a.iter().zip(&b) {
                assert!((p - q).abs() < 1e-5, "train {train}: {p} vs {q}");
            }
        }
        let stats = |t: &Tensor| t.to_vec1::<f32>().unwrap();
        for (p, q) in stats(ours.running_var.as_tensor()).iter().zip(stats(theirs.running_var())) {
            assert!((p - q).abs() < 1e-6 && (p - 1.0).abs() > 1e-3);
        }
        for (p, q) in stats(ours.running_mean.as_tensor()).iter().zip(stats(theirs.running_mean()))
        {
            assert!((p - q).abs() < 1e-6);
        }
    }

    #[test]
    fn a_window_of_the_wrong_length_is_an_error() {
        let hp = small();
        let short = vec![0.0f32; 10];
        let err = NetInput::from_windows([short.as_slice()].into_iter(), hp.window(), &Device::Cpu)
            .unwrap_err();
        assert!(err.to_string().contains("356"), "{err}");
    }
}
