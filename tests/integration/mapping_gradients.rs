//! The network's hand-written training pass against candle's autograd on the same
//! network: the layers of MAPPING.md and the objective of Sec. 5 written here with
//! candle tensor operations (matmul Linear layers, BatchNorm from batch statistics,
//! LeakyReLU as `max(x, 0.01 x)`, dropout masks drawn from the same seeded stream in the
//! same order), differentiated by `backward()`. After one training-mode pass the
//! outputs, the objective, the gradient of every tensor (or its absence) and BatchNorm's
//! running statistics must agree, on the authors' checkpoint and on fresh networks of
//! other shapes, targets and inputs.
//!
//! Tolerance: every value within `1e-5 + 1e-4 x` the largest magnitude of its tensor.
//! Both sides compute in `f32` but sum in different orders (vector lanes and fused
//! multiply-adds here, candle's kernels there), so they agree to a few units in the
//! sixth significant digit, not bit for bit.

use std::collections::HashMap;

use candle_core::{D, Device, Tensor};
use candle_nn::VarMap;
use empathic::mapping::checkpoint::Checkpoint;
use empathic::mapping::config::{HyperParams, Inputs, RawHyperParams, Target, WindowSpec};
use empathic::mapping::dataset::{Label, RewardClass, Sample};
use empathic::mapping::loss::LossWeights;
use empathic::mapping::model::{ReactionNet, init_varmap};
use empathic::robotaxi::statistics::TaskStatistic;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::support;

const DROPOUT_SEED: u64 = 11;

/// What candle's autograd gives for one training-mode pass.
struct Autograd {
    logits: Vec<f32>,
    aux: Vec<f32>,
    total: f32,
    /// Gradients by tensor name; a tensor candle gives none is absent.
    grads: HashMap<String, Vec<f32>>,
    /// Running statistics after the pass, by tensor name.
    running: HashMap<String, Vec<f32>>,
}

fn flat(t: &Tensor) -> Vec<f32> {
    t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
}

fn autograd(
    hp: &HyperParams,
    varmap: &VarMap,
    batch: &[&Sample],
    weights: LossWeights,
) -> Autograd {
    let dev = Device::Cpu;
    let data = varmap.data().lock().unwrap();
    let param = |name: &str| data[name].as_tensor().clone();
    let linear = |x: &Tensor, name: &str| {
        x.matmul(&param(&format!("{name}.weight")).t().unwrap())
            .unwrap()
            .broadcast_add(&param(&format!("{name}.bias")))
            .unwrap()
    };
    let rows = batch.len();
    let window = hp.window();
    let stack =
        |values: Vec<f32>, width: usize| Tensor::from_vec(values, (rows, width), &dev).unwrap();
    let fau = stack(batch.iter().flat_map(|s| s.fau.clone()).collect(), window.fau_inputs());
    let head = stack(batch.iter().flat_map(|s| s.head.clone()).collect(), window.head_inputs());
    let fau = (fau.clamp(0f32, 1f32).unwrap() - 0.5).unwrap();
    let mut fau = linear(&fau, "facs_input");
    let mut head = linear(&head, "pose_input");
    match hp.inputs {
        Inputs::Both => {}
        Inputs::FauOnly => head = head.zeros_like().unwrap(),
        Inputs::HeadOnly => fau = fau.zeros_like().unwrap(),
    }
    let mut h = Tensor::cat(&[&fau, &head], 1).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(DROPOUT_SEED);
    let keep = 1.0 - hp.dropout;
    let mut aux = None;
    let mut running = HashMap::new();
    for i in 0..hp.widths().len() {
        let z = linear(&h, &format!("hidden.{}", 4 * i));
        let norm = |field: &str| format!("hidden.{}.{field}", 4 * i + 1);
        let mean = z.mean_keepdim(0).unwrap();
        let centred = z.broadcast_sub(&mean).unwrap();
        let variance = centred.sqr().unwrap().mean_keepdim(0).unwrap();
        let scale = param(&norm("weight"))
            .broadcast_div(&(&variance + 1e-5).unwrap().sqrt().unwrap())
            .unwrap();
        let normed =
            centred.broadcast_mul(&scale).unwrap().broadcast_add(&param(&norm("bias"))).unwrap();
        let unbiased = rows as f32 / (rows.max(2) - 1) as f32;
        let moved = |name: String, batch: Vec<f32>, factor: f32| {
            let old = flat(&param(&name));
            let new: Vec<f32> =
                old.iter().zip(&batch).map(|(r, b)| r * 0.9 + b * 0.1 * factor).collect();
            (name, new)
        };
        let (name, values) = moved(norm("running_mean"), flat(&mean), 1.0);
        running.insert(name, values);
        let (name, values) = moved(norm("running_var"), flat(&variance), unbiased);
        running.insert(name, values);
        if i == 0 {
            aux = Some(linear(&normed, "fc_rec"));
        }
        h = normed.maximum(&(&normed * 0.01).unwrap()).unwrap();
        if hp.dropout > 0.0 {
            let scale = (1.0 / keep) as f32;
            let mask: Vec<f32> = (0..h.elem_count())
                .map(|_| if rng.random_bool(keep) { scale } else { 0.0 })
                .collect();
            h = (h * Tensor::from_vec(mask, (rows, hp.widths()[i]), &dev).unwrap()).unwrap();
        }
    }
    let logits = linear(&h, "out");
    let aux = aux.unwrap();
    let total = objective(hp, batch, &logits, &aux, weights);
    let store = total.backward().unwrap();
    let grads = data
        .iter()
        .filter_map(|(name, var)| store.get(var.as_tensor()).map(|g| (name.clone(), flat(g))))
        .collect();
    Autograd {
        logits: flat(&logits),
        aux: flat(&aux),
        total: total.to_scalar::<f32>().unwrap(),
        grads,
        running,
    }
}

/// The objective of Sec. 5 with candle operations: the reference the hand-derived
/// gradients are checked against.
fn objective(
    hp: &HyperParams,
    batch: &[&Sample],
    logits: &Tensor,
    aux: &Tensor,
    weights: LossWeights,
) -> Tensor {
    let dev = Device::Cpu;
    let rows = batch.len();
    let window = hp.window();
    let mut total = if hp.target.classes().is_some() {
        let classes: Vec<u32> = batch.iter().map(|s| s.label.class().unwrap() as u32).collect();
        let classes = Tensor::new(classes.as_slice(), &dev).unwrap();
        let log_probs = candle_nn::ops::log_softmax(logits, D::Minus1).unwrap();
        let mut total = candle_nn::loss::nll(&log_probs, &classes).unwrap();
        if hp.target == Target::Reward && weights.lambda1 > 0.0 {
            let negative = log_probs.narrow(1, 0, 2).unwrap().log_sum_exp(D::Minus1).unwrap();
            let positive = log_probs.narrow(1, 2, 1).unwrap().squeeze(1).unwrap();
            let picked = classes.eq(2u32).unwrap().where_cond(&positive, &negative).unwrap();
            let binary = (picked.mean_all().unwrap() * -weights.lambda1).unwrap();
            total = (total + binary).unwrap();
        }
        total
    } else {
        let values: Vec<f32> = batch.iter().map(|s| s.label.value().unwrap()).collect();
        let values = Tensor::new(values.as_slice(), &dev).unwrap();
        (logits.squeeze(1).unwrap() - values).unwrap().sqr().unwrap().mean_all().unwrap()
    };
    if weights.lambda2 > 0.0 && batch.iter().any(|s| s.annotations.is_some()) {
        let width = window.aux_outputs();
        let bits: Vec<f32> = batch
            .iter()
            .flat_map(|s| s.annotations.clone().unwrap_or_else(|| vec![0.0; width]))
            .collect();
        let mask: Vec<f32> =
            batch.iter().map(|s| f32::from(u8::from(s.annotations.is_some()))).collect();
        let norms = (Tensor::from_vec(bits, (rows, width), &dev).unwrap() - aux)
            .unwrap()
            .sqr()
            .unwrap()
            .sum(D::Minus1)
            .unwrap()
            .sqrt()
            .unwrap();
        let term =
            (norms * Tensor::new(mask.as_slice(), &dev).unwrap()).unwrap().mean_all().unwrap();
        total = (total + (term * weights.lambda2).unwrap()).unwrap();
    }
    total
}

fn assert_close(what: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let largest = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let tolerance = 1e-5 + 1e-4 * largest;
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= tolerance,
            "{what}[{i}]: {g} against autograd's {w} (tolerance {tolerance:e})"
        );
    }
}

/// One training-mode pass of `net` against candle's autograd on a copy of its tensors.
fn compare(hp: &HyperParams, mut net: ReactionNet, batch: &[Sample], weights: LossWeights) {
    let varmap = net.to_varmap().unwrap();
    let refs: Vec<&Sample> = batch.iter().collect();
    let want = autograd(hp, &varmap, &refs, weights);
    let pass = net.backprop(&refs, weights, &mut ChaCha8Rng::seed_from_u64(DROPOUT_SEED)).unwrap();
    assert_close("logits", &pass.output.logits, &want.logits);
    assert_close("aux", &pass.output.aux, &want.aux);
    assert_close("objective", &[pass.objective.total], &[want.total]);
    let names: Vec<String> = net.tensor_names().map(str::to_owned).collect();
    let mut compared = 0;
    for name in &names {
        if let Some(running) = want.running.get(name) {
            assert_close(name, net.tensor(name).unwrap(), running);
            continue;
        }
        match (net.gradient(&pass, name), want.grads.get(name)) {
            (Some(got), Some(want)) => {
                assert!(want.iter().any(|v| *v != 0.0), "{name}: autograd's gradient is all 0");
                assert_close(name, got, want);
                compared += 1;
            }
            (None, None) => {}
            (got, want) => panic!(
                "{name}: gradient {:?} here, {:?} from autograd",
                got.is_some(),
                want.is_some()
            ),
        }
    }
    assert!(compared >= 4 * hp.widths().len(), "only {compared} gradients compared");
}

fn samples(
    window: WindowSpec,
    count: usize,
    label: impl Fn(usize) -> Label,
    annotated: impl Fn(usize) -> bool,
) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    (0..count)
        .map(|i| Sample {
            fau: (0..window.fau_inputs()).map(|_| rng.random_range(-0.3..1.3)).collect(),
            head: (0..window.head_inputs()).map(|_| rng.random_range(-1.5..1.5)).collect(),
            label: label(i),
            annotations: annotated(i).then(|| {
                (0..window.aux_outputs())
                    .map(|_| f32::from(u8::from(rng.random_bool(0.2))))
                    .collect()
            }),
        })
        .collect()
}

fn reward(i: usize) -> Label {
    Label::Reward(RewardClass::ALL[(i * 7 + 1) % 3])
}

#[test]
fn the_authors_checkpoint_trains_as_candle_autograd_says() {
    let Some(reference) = support::authors_data() else { return };
    let checkpoint = Checkpoint::import_pth(&reference.join("best_model.pth"), 0).unwrap();
    let hp = checkpoint.meta.hyper_params.clone();
    let net = checkpoint.net().unwrap();
    let batch = samples(hp.window(), 8, reward, |_| true);
    compare(&hp, net, &batch, LossWeights { lambda1: hp.lambda1, lambda2: hp.lambda2 });
}

fn fresh(edit: impl FnOnce(&mut RawHyperParams)) -> (HyperParams, ReactionNet) {
    let mut raw = RawHyperParams::paper();
    raw.window = WindowSpec { before: 2, after: 3 };
    raw.widths = vec![24, 12, 6];
    raw.fau_embed = 16;
    raw.head_embed = 8;
    edit(&mut raw);
    let hp = raw.check().unwrap();
    let varmap = init_varmap(&hp, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    let net = ReactionNet::from_varmap(&hp, &varmap).unwrap();
    (hp, net)
}

#[test]
fn fresh_networks_of_other_shapes_targets_and_inputs_train_as_candle_autograd_says() {
    // Five rows (not a multiple of the kernels' four), some without annotations.
    let (hp, net) = fresh(|_| {});
    let batch = samples(hp.window(), 5, reward, |i| i != 2);
    compare(&hp, net, &batch, LossWeights { lambda1: 2.0, lambda2: 1.0 });

    let optimality = Target::Statistic(TaskStatistic::Optimality);
    let (hp, net) = fresh(|raw| {
        raw.target = optimality;
        raw.inputs = Inputs::HeadOnly;
        raw.widths = vec![32];
    });
    let batch = samples(hp.window(), 6, |i| Label::Optimal(i % 3 == 0), |_| true);
    compare(&hp, net, &batch, LossWeights { lambda1: 2.0, lambda2: 0.5 });

    let (hp, net) = fresh(|raw| {
        raw.target = Target::Statistic(TaskStatistic::Surprise);
        raw.inputs = Inputs::FauOnly;
        raw.dropout = 0.0;
    });
    let batch = samples(hp.window(), 7, |i| Label::Value(i as f32 - 3.5), |_| false);
    compare(&hp, net, &batch, LossWeights { lambda1: 2.0, lambda2: 1.0 });
}
