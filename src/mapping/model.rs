//! The reaction network (MAPPING.md): separate FAU and head-motion encoders, an MLP of
//! Linear/BatchNorm/LeakyReLU/Dropout blocks, an output head sized by the target (the
//! three reward classes, two optimality classes, or one value) and an auxiliary
//! annotation head on the first BatchNorm's output.
//!
//! The network is two plain `f32` buffers (the parameters, and BatchNorm's running
//! statistics) laid out tensor by tensor in the reference's order, with its passes
//! written out by hand: the forward pass in eval mode (inference), and for training the
//! forward pass in training mode, the backward pass through every layer and the Adam
//! update, all in one [`pulp::Arch::dispatch`] so the products ([`super::dense`]) run
//! with the CPU's vector instructions. candle serves only checkpoint I/O here: a
//! [`VarMap`] of the reference's tensor names is what checkpoints save and load
//! ([`ReactionNet::from_varmap`], [`ReactionNet::to_varmap`]).
//!
//! This file lays the network out (its layers and tensors); the passes have a file each:
//! `eval` (inference) and `training` (forward with batch statistics and dropout,
//! backward, the Adam update).
//!
//! Why not candle's autograd: a training step at batch 8 is about 5 MFLOP spread over
//! some 150 small tensor operations, and building the graph, allocating every
//! intermediate and walking it back cost several times the arithmetic (the candle path
//! trained 6,800 samples/s on one core here, this one several times that; README,
//! Performance). The integration test `mapping_gradients` checks outputs, objective,
//! every gradient and the running statistics against candle's autograd on the same
//! network.
#![expect(
    clippy::inline_always,
    reason = "pulp enables the vector instructions only in code inlined into its dispatched pass"
)]

mod eval;
mod training;

pub use training::{Backprop, Workspace};

use std::ops::Range;

use candle_core::{Device, Tensor};
use candle_nn::VarMap;
use pulp::{Arch, Simd};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::MappingError;
use super::config::{CLASSES, HyperParams, Inputs, Target, WindowSpec};
use super::dataset::Sample;
use super::dense::{affine, affine_backward};
use super::loss::softmax;
use crate::reactions::features::{FAU_LEN, FRAME_LEN};

/// Slope of the LeakyReLU for negative inputs (PyTorch's default).
const LEAKY_SLOPE: f32 = 0.01;
/// BatchNorm epsilon and momentum, as in the reference (PyTorch defaults).
const BN_EPS: f32 = 1e-5;
const BN_MOMENTUM: f64 = 0.1;

/// A batch of windows split into the network's two inputs.
#[derive(Debug, Clone, Default)]
pub struct NetInput {
    batch: usize,
    /// `(batch, frames x 35)` FAU values, row-major, frame 0 first, before clamping.
    fau: Vec<f32>,
    /// `(batch, frames x 54)` head-motion values, row-major, frame 0 first.
    head: Vec<f32>,
}

impl NetInput {
    /// The inputs of `batch` windows of `window`'s size from their FAU and head-motion
    /// values (row-major, frame 0 first); lengths that do not fit are an error.
    pub fn new(fau: Vec<f32>, head: Vec<f32>, window: WindowSpec) -> Result<Self, MappingError> {
        let batch = fau.len() / window.fau_inputs().max(1);
        if fau.len() != batch * window.fau_inputs() || head.len() != batch * window.head_inputs() {
            return Err(MappingError::WindowSize {
                expected: batch.max(1) * window.values(),
                found: fau.len() + head.len(),
            });
        }
        Ok(Self { batch, fau, head })
    }

    /// Splits flattened windows (`frames x 89` values each, frame-major) into the two inputs.
    pub fn from_windows<'a>(
        windows: impl ExactSizeIterator<Item = &'a [f32]>,
        window: WindowSpec,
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
            for frame in values.chunks_exact(FRAME_LEN) {
                let (au, motion) = frame.split_at(FAU_LEN);
                fau.extend_from_slice(au);
                head.extend_from_slice(motion);
            }
        }
        Ok(Self { batch, fau, head })
    }

    /// The inputs of a batch of samples.
    pub fn from_samples(samples: &[&Sample], window: WindowSpec) -> Result<Self, MappingError> {
        let mut input = Self::default();
        input.set_samples(samples, window)?;
        Ok(input)
    }

    /// Makes these the inputs of a batch of samples, in the buffers already held.
    fn set_samples(&mut self, samples: &[&Sample], window: WindowSpec) -> Result<(), MappingError> {
        self.fau.clear();
        self.head.clear();
        self.fau.reserve(samples.len() * window.fau_inputs());
        self.head.reserve(samples.len() * window.head_inputs());
        for sample in samples {
            if sample.fau.len() != window.fau_inputs() || sample.head.len() != window.head_inputs()
            {
                return Err(MappingError::WindowSize {
                    expected: window.values(),
                    found: sample.fau.len() + sample.head.len(),
                });
            }
            self.fau.extend_from_slice(&sample.fau);
            self.head.extend_from_slice(&sample.head);
        }
        self.batch = samples.len();
        Ok(())
    }

    pub fn batch_size(&self) -> usize {
        self.batch
    }
}

/// What the network returns for a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct NetOutput {
    /// `(batch, outputs)`, row-major: logits of the target's classes (-5, -1, +6 for the
    /// reward; not optimal, optimal), or the predicted value in one column for a value
    /// target.
    pub logits: Vec<f32>,
    pub outputs: usize,
    /// `(batch, 10 x frames)` auxiliary annotation outputs, row-major; empty from
    /// [`ReactionNet::classify`].
    pub aux: Vec<f32>,
    pub aux_width: usize,
}

impl NetOutput {
    /// The logits, one row per window.
    pub fn logit_rows(&self) -> std::slice::ChunksExact<'_, f32> {
        self.logits.chunks_exact(self.outputs.max(1))
    }

    /// The auxiliary outputs, one row per window.
    pub fn aux_rows(&self) -> std::slice::ChunksExact<'_, f32> {
        self.aux.chunks_exact(self.aux_width.max(1))
    }

    /// The softmax of every row of logits (class probabilities of a class target).
    pub fn softmax_rows(&self) -> Vec<Vec<f32>> {
        self.logit_rows().map(softmax).collect()
    }
}

/// Class probabilities (softmax of the logits), one row per window.
pub fn probabilities(output: &NetOutput) -> Vec<[f32; CLASSES]> {
    output
        .softmax_rows()
        .into_iter()
        .map(|row| {
            let mut out = [0.0; CLASSES];
            for (slot, value) in out.iter_mut().zip(row) {
                *slot = value;
            }
            out
        })
        .collect()
}

/// A fully connected layer: where its weight `(outputs, inputs)` and bias lie in the
/// parameters (next to each other).
#[derive(Debug, Clone)]
struct Linear {
    weight: Range<usize>,
    bias: Range<usize>,
}

impl Linear {
    fn weight<'a>(&self, params: &'a [f32]) -> &'a [f32] {
        &params[self.weight.clone()]
    }

    fn bias<'a>(&self, params: &'a [f32]) -> &'a [f32] {
        &params[self.bias.clone()]
    }

    fn inputs(&self) -> usize {
        self.weight.len() / self.bias.len().max(1)
    }

    fn outputs(&self) -> usize {
        self.bias.len()
    }

    /// Its parameters, weight and bias in one range.
    fn all(&self) -> Range<usize> {
        self.weight.start..self.bias.end
    }

    /// `y = x W^T + b` for a batch `x`, in `y`'s buffer.
    #[inline(always)]
    fn forward<S: Simd>(&self, simd: S, params: &[f32], x: &[f32], y: &mut Vec<f32>) {
        y.clear();
        y.resize(x.len() / self.inputs().max(1) * self.outputs(), 0.0);
        affine(simd, x, self.weight(params), self.bias(params), y);
    }

    /// Sets this layer's gradients in `grads` from `dL/dy`, adding `dL/dx` to `dx` if given.
    #[inline(always)]
    fn backward<S: Simd>(
        &self,
        simd: S,
        params: &[f32],
        x: &[f32],
        grad: &[f32],
        grads: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let (d_weight, d_bias) = grads[self.all()].split_at_mut(self.weight.len());
        affine_backward(simd, x, self.weight(params), grad, (d_weight, d_bias), dx);
    }
}

/// One hidden block: Linear, BatchNorm (its scale and shift next to each other in the
/// parameters, its running statistics in the other buffer), then LeakyReLU and Dropout.
#[derive(Debug, Clone)]
struct Block {
    linear: Linear,
    scale: Range<usize>,
    shift: Range<usize>,
    running_mean: Range<usize>,
    running_var: Range<usize>,
}

/// One tensor of the network and where its values lie.
#[derive(Debug, Clone)]
struct Slot {
    name: String,
    shape: Vec<usize>,
    /// In the running statistics rather than the parameters.
    running: bool,
    range: Range<usize>,
}

/// The reaction mapping network.
#[derive(Debug, Clone)]
pub struct ReactionNet {
    params: Vec<f32>,
    running: Vec<f32>,
    slots: Vec<Slot>,
    facs_input: Linear,
    pose_input: Linear,
    hidden: Vec<Block>,
    out: Linear,
    fc_rec: Linear,
    dropout: f64,
    window: WindowSpec,
    target: Target,
    inputs: Inputs,
    arch: Arch,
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

/// The encoders' buffers: the clamped and centred FAU values and each encoder's output.
#[derive(Debug, Clone, Default)]
struct Embedding {
    fau: Vec<f32>,
    fau_out: Vec<f32>,
    head_out: Vec<f32>,
}

impl ReactionNet {
    /// The network of `hp` with every value 0.
    fn zeroed(hp: &HyperParams) -> Result<Self, MappingError> {
        let (mut params, mut running) = (0, 0);
        let slots: Vec<Slot> = tensor_specs(hp)
            .into_iter()
            .map(|spec| {
                let len: usize = spec.shape.iter().product();
                let is_running = spec.name.contains(".running_");
                let end = if is_running { &mut running } else { &mut params };
                let range = *end..*end + len;
                *end += len;
                Slot { name: spec.name, shape: spec.shape, running: is_running, range }
            })
            .collect();
        let find = |name: String| {
            slots
                .iter()
                .find(|slot| slot.name == name)
                .map(|slot| slot.range.clone())
                .ok_or_else(|| MappingError::Protocol(format!("the network has no `{name}`")))
        };
        let linear = |name: &str| -> Result<Linear, MappingError> {
            Ok(Linear {
                weight: find(format!("{name}.weight"))?,
                bias: find(format!("{name}.bias"))?,
            })
        };
        let hidden = (0..hp.widths().len())
            .map(|i| {
                let norm = |field: &str| find(format!("hidden.{}.{field}", 4 * i + 1));
                Ok(Block {
                    linear: linear(&format!("hidden.{}", 4 * i))?,
                    scale: norm("weight")?,
                    shift: norm("bias")?,
                    running_mean: norm("running_mean")?,
                    running_var: norm("running_var")?,
                })
            })
            .collect::<Result<_, MappingError>>()?;
        Ok(Self {
            facs_input: linear("facs_input")?,
            pose_input: linear("pose_input")?,
            hidden,
            out: linear("out")?,
            fc_rec: linear("fc_rec")?,
            params: vec![0.0; params],
            running: vec![0.0; running],
            slots,
            dropout: hp.dropout,
            window: hp.window(),
            target: hp.target,
            inputs: hp.inputs,
            arch: Arch::new(),
        })
    }

    /// The network over the tensors of `varmap` (named as in MAPPING.md; a missing tensor
    /// or one of another size is an error).
    pub fn from_varmap(hp: &HyperParams, varmap: &VarMap) -> Result<Self, MappingError> {
        let mut net = Self::zeroed(hp)?;
        let data = varmap.data().lock().map_err(|_| MappingError::Poisoned)?;
        for slot in &net.slots {
            let var = data.get(&slot.name).ok_or_else(|| {
                MappingError::Protocol(format!("the tensors have no `{}`", slot.name))
            })?;
            let values = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            let buffer = if slot.running { &mut net.running } else { &mut net.params };
            let target = &mut buffer[slot.range.clone()];
            if values.len() != target.len() {
                return Err(MappingError::Protocol(format!(
                    "tensor `{}` has {} values, the network needs {:?}",
                    slot.name,
                    values.len(),
                    slot.shape
                )));
            }
            target.copy_from_slice(&values);
        }
        drop(data);
        Ok(net)
    }

    /// The network's tensors, named and shaped as in MAPPING.md (what checkpoints save).
    pub fn to_varmap(&self) -> Result<VarMap, MappingError> {
        varmap_from(self.slots.iter().map(|slot| {
            let buffer = if slot.running { &self.running } else { &self.params };
            (slot.name.clone(), buffer[slot.range.clone()].to_vec(), slot.shape.clone())
        }))
    }

    pub fn window(&self) -> WindowSpec {
        self.window
    }

    pub fn target(&self) -> Target {
        self.target
    }

    /// How many values Adam trains (BatchNorm's running statistics are not parameters).
    pub fn parameter_count(&self) -> usize {
        self.params.len()
    }

    /// Sets the output head's bias (one value per output).
    pub(super) fn set_output_bias(&mut self, value: f32) {
        self.params[self.out.bias.clone()].fill(value);
    }

    /// The values of tensor `name` (parameters and running statistics alike).
    pub fn tensor(&self, name: &str) -> Option<&[f32]> {
        let slot = self.slots.iter().find(|slot| slot.name == name)?;
        let buffer = if slot.running { &self.running } else { &self.params };
        Some(&buffer[slot.range.clone()])
    }

    /// The names of the network's tensors in the reference's order.
    pub fn tensor_names(&self) -> impl Iterator<Item = &str> {
        self.slots.iter().map(|slot| slot.name.as_str())
    }

    fn check(&self, input: &NetInput) -> Result<(), MappingError> {
        if input.fau.len() == input.batch * self.window.fau_inputs()
            && input.head.len() == input.batch * self.window.head_inputs()
        {
            Ok(())
        } else {
            Err(MappingError::WindowSize {
                expected: self.window.values(),
                found: (input.fau.len() + input.head.len()) / input.batch.max(1),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::dataset::{Label, RewardClass};
    use crate::mapping::loss::LossWeights;
    use crate::mapping::optim::Adam;
    use rand::SeedableRng;

    fn small(inputs: Inputs) -> HyperParams {
        let mut raw = super::super::config::RawHyperParams::paper();
        raw.window = WindowSpec { before: 1, after: 2 };
        raw.widths = vec![16, 8];
        raw.fau_embed = 8;
        raw.head_embed = 4;
        raw.inputs = inputs;
        raw.check().unwrap()
    }

    fn net(hp: &HyperParams, seed: u64) -> ReactionNet {
        ReactionNet::from_varmap(
            hp,
            &init_varmap(hp, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap(),
        )
        .unwrap()
    }

    fn samples(window: WindowSpec, annotated: bool) -> Vec<Sample> {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        (0..4)
            .map(|i| Sample {
                fau: (0..window.fau_inputs()).map(|_| rng.random_range(-0.2..1.2)).collect(),
                head: (0..window.head_inputs()).map(|_| rng.random_range(-1.0..1.0)).collect(),
                label: Label::Reward(RewardClass::ALL[i % 3]),
                annotations: annotated.then(|| vec![1.0; window.aux_outputs()]),
            })
            .collect()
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
        let paper = net(&HyperParams::paper(), 1);
        assert_eq!(paper.tensor_names().collect::<Vec<_>>(), names);
    }

    #[test]
    fn forward_gives_batch_shaped_outputs_and_same_seed_same_init() {
        let hp = small(Inputs::Both);
        let (a, b) = (net(&hp, 3), net(&hp, 3));
        assert_eq!(a.tensor("hidden.4.weight"), b.tensor("hidden.4.weight"));
        assert_ne!(a.tensor("hidden.4.weight"), net(&hp, 4).tensor("hidden.4.weight"));
        let window = vec![0.5f32; hp.window().values()];
        let windows = [window.as_slice(), window.as_slice(), window.as_slice()];
        let input = NetInput::from_windows(windows.into_iter(), hp.window()).unwrap();
        let out = a.forward(&input).unwrap();
        assert_eq!((out.logit_rows().len(), out.outputs), (3, 3));
        assert_eq!((out.aux_rows().len(), out.aux_width), (3, 40));
        let classified = a.classify(&input).unwrap();
        assert_eq!(classified.logits, out.logits);
        assert!(classified.aux.is_empty());
        let probs = probabilities(&out);
        assert!((probs[0].iter().sum::<f32>() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn tensors_round_trip_through_a_varmap() {
        let hp = small(Inputs::Both);
        let mut trained = net(&hp, 5);
        let batch = samples(hp.window(), true);
        let refs: Vec<&Sample> = batch.iter().collect();
        let weights = LossWeights { lambda1: 2.0, lambda2: 1.0 };
        let mut adam =
            Adam::new(trained.parameter_count(), super::super::optim::AdamConfig::with_lr(0.01));
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        trained.train_step(&refs, weights, &mut rng, &mut adam, &mut Workspace::default()).unwrap();
        let copy = ReactionNet::from_varmap(&hp, &trained.to_varmap().unwrap()).unwrap();
        for name in trained.tensor_names() {
            assert_eq!(trained.tensor(name), copy.tensor(name), "{name}");
        }
        assert_ne!(
            trained.tensor("hidden.1.running_var"),
            net(&hp, 5).tensor("hidden.1.running_var")
        );
    }

    /// An ablated input's encoder and, without annotations, the auxiliary head get no
    /// gradient, so Adam leaves them as they are.
    #[test]
    fn parameters_without_a_gradient_are_not_moved() {
        let hp = small(Inputs::FauOnly);
        let mut net = net(&hp, 7);
        let before = net.clone();
        let batch = samples(hp.window(), false);
        let refs: Vec<&Sample> = batch.iter().collect();
        let weights = LossWeights { lambda1: 2.0, lambda2: 1.0 };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pass = net.backprop(&refs, weights, &mut rng).unwrap();
        assert!(net.gradient(&pass, "pose_input.weight").is_none());
        assert!(net.gradient(&pass, "fc_rec.bias").is_none());
        assert!(
            net.gradient(&pass, "facs_input.weight").is_some_and(|g| g.iter().any(|v| *v != 0.0))
        );
        let mut adam =
            Adam::new(net.parameter_count(), super::super::optim::AdamConfig::with_lr(0.01));
        net.train_step(&refs, weights, &mut rng, &mut adam, &mut Workspace::default()).unwrap();
        for (name, moved) in
            [("pose_input.weight", false), ("fc_rec.weight", false), ("out.weight", true)]
        {
            assert_eq!(net.tensor(name) != before.tensor(name), moved, "{name}");
        }
    }

    #[test]
    fn a_window_of_the_wrong_length_is_an_error() {
        let hp = small(Inputs::Both);
        let short = vec![0.0f32; 10];
        let err = NetInput::from_windows([short.as_slice()].into_iter(), hp.window()).unwrap_err();
        assert!(err.to_string().contains("356"), "{err}");
        let paper = net(&HyperParams::paper(), 1);
        let input = NetInput::from_windows([vec![0.0f32; 356].as_slice()].into_iter(), hp.window())
            .unwrap();
        let err = paper.forward(&input).unwrap_err();
        assert!(err.to_string().contains("1157"), "{err}");
    }
}
