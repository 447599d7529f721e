//! Online learning's latency: from the arrival of the last reaction frame a pickup's
//! window needs to the updated belief and the agent's new plan (target: p99 under
//! 2 ms). The agent's planners start cold, so every plan includes a full value-iteration
//! solve: the worst case. Criterion reports the mean; after it, 1000 timed runs print
//! their median and tail, each split into the time the thread ran and the time it
//! waited for a CPU (Linux's per-thread scheduler statistics), which tells work from a
//! loaded machine's scheduling.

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

/// This thread's time on a CPU and time waiting for one so far, from
/// `/proc/thread-self/schedstat` (`None` where the kernel does not keep them).
fn scheduler_times() -> Option<(Duration, Duration)> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let mut fields = text.split_whitespace().map(str::parse::<u64>);
    let running = fields.next()?.ok()?;
    let waiting = fields.next()?.ok()?;
    Some((Duration::from_nanos(running), Duration::from_nanos(waiting)))
}

/// One timed run: wall time, and (where known) the time this thread ran and waited
/// for a CPU meanwhile.
struct Run {
    wall: Duration,
    running: Option<Duration>,
    waiting: Option<Duration>,
}

fn timed_run(net: &ReactionNet) -> Run {
    let (mut learner, mut agent, field, last) = one_frame_short(net);
    let before = scheduler_times();
    let start = Instant::now();
    update_and_replan(&mut learner, &mut agent, &field, &last);
    let wall = start.elapsed();
    let after = scheduler_times();
    let delta = before
        .zip(after)
        .map(|((r0, w0), (r1, w1))| (r1.saturating_sub(r0), w1.saturating_sub(w0)));
    Run { wall, running: delta.map(|d| d.0), waiting: delta.map(|d| d.1) }
}

fn quantiles(mut times: Vec<Duration>) -> String {
    if times.is_empty() {
        return "not known here".to_owned();
    }
    times.sort();
    let at = |share: f64| times[((times.len() - 1) as f64 * share).round() as usize];
    format!(
        "median {:?}, p90 {:?}, p99 {:?}, max {:?}",
        at(0.5),
        at(0.9),
        at(0.99),
        times[times.len() - 1]
    )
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
    let runs: Vec<Run> = (0..1000).map(|_| timed_run(&net)).collect();
    let limit = Duration::from_millis(2);
    let slow: Vec<&Run> = runs.iter().filter(|r| r.wall > limit).collect();
    let slow_waited = slow.iter().filter(|r| r.waiting.is_some_and(|w| w > r.wall / 2)).count();
    println!(
        "online latency over {} runs: {}; {} over 2 ms, {slow_waited} of them waiting for a \
         CPU more than half their time",
        runs.len(),
        quantiles(runs.iter().map(|r| r.wall).collect()),
        slow.len()
    );
    println!(
        "  running on a CPU: {}\n  waiting for a CPU: {}",
        quantiles(runs.iter().filter_map(|r| r.running).collect()),
        quantiles(runs.iter().filter_map(|r| r.waiting).collect())
    );
}

criterion_group!(benches, latency);
criterion_main!(benches);
