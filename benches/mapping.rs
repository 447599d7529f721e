//! Speed of the reaction mapping: training throughput at batch 8 (the paper's network and
//! batch) and the latency of one window's inference. `bench/torch_mapping.py` measures
//! PyTorch on the same network and batch for comparison.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use empathic::mapping::config::{HyperParams, WindowSpec};
use empathic::mapping::dataset::{Label, RewardClass, Sample};
use empathic::mapping::model::{NetInput, probabilities};
use empathic::mapping::train::Trainer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn samples(count: usize, window: WindowSpec) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..count)
        .map(|i| Sample {
            fau: (0..window.fau_inputs()).map(|_| rng.random_range(0.0..1.0)).collect(),
            head: (0..window.head_inputs()).map(|_| rng.random_range(-1.0..1.0)).collect(),
            label: Label::Reward(RewardClass::ALL[i % 3]),
            annotations: Some(
                (0..window.aux_outputs())
                    .map(|_| f32::from(u8::from(rng.random_bool(0.2))))
                    .collect(),
            ),
        })
        .collect()
}

fn training(c: &mut Criterion) {
    let hp = HyperParams::paper();
    let pool = samples(8, hp.window());
    let batch: Vec<&Sample> = pool.iter().collect();
    let mut group = c.benchmark_group("mapping_train");
    group.throughput(Throughput::Elements(8));
    let mut trainer = Trainer::new(&hp, 1).expect("the paper's set builds");
    group.bench_function("step_batch8", |b| {
        b.iter(|| trainer.step(black_box(&batch)).expect("a step runs"));
    });
    // Two trials at once, one per core: the search's way of using both cores. Each side
    // trains a run of steps, as a trial does, so the figure is not the cost of waking a
    // pool thread for every single step.
    group.throughput(Throughput::Elements(2 * 8 * STEPS_PER_TRIAL_RUN));
    let mut first = Trainer::new(&hp, 2).expect("the paper's set builds");
    let mut second = Trainer::new(&hp, 3).expect("the paper's set builds");
    let run = |trainer: &mut Trainer| {
        for _ in 0..STEPS_PER_TRIAL_RUN {
            trainer.step(black_box(&batch)).expect("a step runs");
        }
    };
    group.bench_function("two_trials_in_parallel_batch8", |b| {
        b.iter(|| rayon::join(|| run(&mut first), || run(&mut second)));
    });
    group.finish();
}

/// Steps each trial trains between two joins in the two-trial benchmark.
const STEPS_PER_TRIAL_RUN: u64 = 50;

fn inference(c: &mut Criterion) {
    let hp = HyperParams::paper();
    let trainer = Trainer::new(&hp, 1).expect("the paper's set builds");
    let net = trainer.net();
    let sample = samples(1, hp.window()).remove(0);
    c.bench_function("mapping_infer_single_window", |b| {
        b.iter(|| {
            let input = NetInput::from_samples(&[black_box(&sample)], net.window())
                .expect("the window fits");
            probabilities(&net.classify(&input).expect("inference runs"))
        });
    });
}

criterion_group!(benches, training, inference);
criterion_main!(benches);
