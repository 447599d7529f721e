//! Online learning's latency: from the arrival of the last reaction frame a pickup's
//! window needs to the updated belief and the agent's new plan (target: p99 under
//! 2 ms). The agent's planners start cold, so every plan includes a full value-iteration
//! solve: the worst case. Criterion reports the mean; the p99 over 1000 timed runs is
//! printed after it.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use empathic::inference::UpdateRule;
use empathic::mapping::config::HyperParams;
use empathic::mapping::model::{ReactionNet, init_varmap};
use empathic::online::Learner;
use empathic::reactions::features::Stride;
use empathic::reactions::openface::Frame;
use empathic::robotaxi::agents::{BeliefDrivenAgent, REFERENCE_SAMPLE_SHARE};
use empathic::robotaxi::{Agent, Env, EpisodeConfig, Field, ObjectKind};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn frame(index: u64) -> Frame {
    let level = (index % 5) as f64;
    Frame {
        frame: index,
        timestamp: index as f64 / 30.0,
        face_id: 0,
        confidence: 0.98,
        success: true,
        au_c: [f64::from(u8::from(level >= 2.0)); 18],
        au_r: [level; 17],
        pose: [0.0, 0.0, 500.0, 0.02 * level, -0.01 * level, 0.0],
    }
}

/// A learner one frame short of completing a pickup's window, a cold agent, the field
/// and that last frame.
fn one_frame_short(net: &ReactionNet) -> (Learner, BeliefDrivenAgent, Field, Frame) {
    let stride = Stride::new(1).expect("1 row per pooled frame");
    let mut learner =
        Learner::new(net.clone(), stride, UpdateRule::BAYES).expect("a reward mapping");
    let anchor = 40_u64;
    learner.set_clock_offset(0.0);
    learner.pickup(7, ObjectKind::Passenger, anchor as f64 / 30.0);
    let last = anchor + learner.window().after as u64;
    for i in 1..last {
        learner.push_frame(&frame(i)).expect("frames fit");
    }
    let agent = BeliefDrivenAgent::new(REFERENCE_SAMPLE_SHARE, ChaCha8Rng::seed_from_u64(3))
        .expect("a valid share");
    let field = Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(1)).field().clone();
    (learner, agent, field, frame(last))
}

fn update_and_replan(
    learner: &mut Learner,
    agent: &mut BeliefDrivenAgent,
    field: &Field,
    last: &Frame,
) {
    let updates = learner.push_frame(last).expect("the window is classified");
    assert_eq!(updates.len(), 1, "the last frame completes the window");
    agent.set_belief(learner.belief().probabilities()).expect("a distribution");
    black_box(agent.act(field));
}

fn latency(c: &mut Criterion) {
    let hp = HyperParams::paper();
    let varmap = init_varmap(&hp, &mut ChaCha8Rng::seed_from_u64(1)).expect("the paper's set");
    let net = ReactionNet::from_varmap(&hp, &varmap).expect("the paper's network builds");
    c.bench_function("online: last window frame to updated belief and new plan", |b| {
        b.iter_batched(
            || one_frame_short(&net),
            |(mut learner, mut agent, field, last)| {
                update_and_replan(&mut learner, &mut agent, &field, &last);
            },
            BatchSize::SmallInput,
        );
    });
    let mut times: Vec<Duration> = (0..1000)
        .map(|_| {
            let (mut learner, mut agent, field, last) = one_frame_short(&net);
            let start = Instant::now();
            update_and_replan(&mut learner, &mut agent, &field, &last);
            start.elapsed()
        })
        .collect();
    times.sort();
    let at = |share: f64| times[((times.len() - 1) as f64 * share).round() as usize];
    let over = times.iter().filter(|t| **t > Duration::from_millis(2)).count();
    println!(
        "online latency over {} runs: median {:?}, p90 {:?}, p99 {:?}, max {:?}; {over} over 2 ms",
        times.len(),
        at(0.5),
        at(0.9),
        at(0.99),
        times[times.len() - 1]
    );
}

criterion_group!(benches, latency);
criterion_main!(benches);
