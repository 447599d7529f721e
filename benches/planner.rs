//! Value iteration: one full solve, a warm re-solve after a pickup, and the live
//! session's worst case (all six ranking planners re-solving after a change); and the
//! task statistics of a short study episode (Monte Carlo rollouts, both cores).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use empathic::robotaxi::statistics::{Behaviour, RolloutSettings, episode_statistics};
use empathic::robotaxi::{Env, EpisodeConfig, Planner, Point, RewardMapping};
use empathic::session::plan::ShownEpisode;
use empathic::study::protocol::StudyAgent;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn study_field() -> empathic::robotaxi::Field {
    Env::new(EpisodeConfig::STUDY, ChaCha8Rng::seed_from_u64(1)).field().clone()
}

fn bench_planner(c: &mut Criterion) {
    let field = study_field();
    c.bench_function("value iteration: cold solve", |b| {
        b.iter(|| {
            let mut planner = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
            black_box(planner.solve(black_box(field.objects())))
        });
    });

    let mut after_pickup = field.clone();
    let taken =
        Point::interior().find(|&p| field.object_at(p).is_some()).expect("objects on the field");
    after_pickup.set_object(taken, None);
    let mut warm = Planner::new(RewardMapping::PSEUDO_OPTIMAL[0]);
    warm.solve(field.objects());
    let warmed = warm.clone();
    c.bench_function("value iteration: warm re-solve after a pickup", |b| {
        b.iter(|| {
            let mut planner = warmed.clone();
            black_box(planner.solve(black_box(after_pickup.objects())))
        });
    });

    let planners: Vec<Planner> = RewardMapping::RANKINGS
        .iter()
        .map(|&m| {
            let mut p = Planner::new(m);
            p.solve(field.objects());
            p
        })
        .collect();
    c.bench_function("value iteration: six rankings re-solve after a pickup", |b| {
        b.iter(|| {
            let mut planners = planners.clone();
            for planner in &mut planners {
                black_box(planner.solve(black_box(after_pickup.objects())));
            }
        });
    });
}

fn bench_statistics(c: &mut Criterion) {
    let config = EpisodeConfig { steps: 40, ..EpisodeConfig::STUDY };
    let shown = ShownEpisode::play(StudyAgent::Mixed, 2020, config);
    let settings = RolloutSettings::new(1);
    let mut group = c.benchmark_group("task statistics");
    group.sample_size(10);
    group.throughput(Throughput::Elements(40));
    group.bench_function("40-step study episode, 32 rollouts x 150 steps", |b| {
        b.iter(|| {
            episode_statistics(
                &shown.recording.steps,
                &shown.actions,
                config.rewards,
                Behaviour::Mixed,
                black_box(&settings),
            )
            .expect("a played episode has every policy")
        });
    });
    group.finish();
}

criterion_group!(benches, bench_planner, bench_statistics);
criterion_main!(benches);
