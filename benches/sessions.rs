//! Sessions: opening a recorded 200-step session (5,001 OpenFace rows) with its
//! checks, turning it into training data, recording one (every line appended and
//! flushed), and generating a 17-person simulated cohort.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use empathic::reactions::features::Stride;
use empathic::reactions::observer::{Difficulty, Population};
use empathic::robotaxi::EpisodeConfig;
use empathic::session::format::{ClockSetting, ReactionOrigin, SessionMeta};
use empathic::session::plan::ShownEpisode;
use empathic::session::simulated::{CohortSpec, EpisodeChoice, generate};
use empathic::session::{Recorder, Session};
use empathic::study::protocol::StudyAgent;

fn cohort(subjects: usize, episodes: usize) -> CohortSpec {
    CohortSpec {
        subjects,
        episodes: EpisodeChoice::Played { count: episodes, seed: 1, steps: 200 },
        per_person: episodes,
        population: Population::new(1, Difficulty::PaperLike),
        steps_per_second: 1.2,
    }
}

fn one_session(parent: &Path) -> PathBuf {
    generate(&cohort(1, 1), parent).expect("a cohort").remove(0)
}

fn open(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = one_session(dir.path());
    let mut group = c.benchmark_group("sessions");
    group.throughput(Throughput::Elements(5001));
    group.bench_function("open a 200-step session (rows/s)", |b| {
        b.iter(|| black_box(Session::open(&path).expect("opens")));
    });
    let session = Session::open(&path).expect("opens");
    group.bench_function("training data at stride 5 (rows/s)", |b| {
        b.iter(|| black_box(session.training_episode(Stride::DEFAULT).expect("trainable")));
    });
    let lines: Vec<String> = std::fs::read_to_string(path.join("openface.csv"))
        .expect("csv")
        .lines()
        .map(String::from)
        .collect();
    let shown = ShownEpisode::play(StudyAgent::Mixed, 1, EpisodeConfig::STUDY);
    let steps =
        shown.timeline_steps(&(0..201).map(|i| f64::from(i) / 1.2).collect::<Vec<_>>(), None);
    group.bench_function("record a 200-step session, flushing per line (rows/s)", |b| {
        let fresh = || tempfile::tempdir().expect("a temporary folder");
        b.iter_batched(
            fresh,
            |target| {
                let clock = ClockSetting::Estimated { segments: Vec::new() };
                let meta = SessionMeta::new("p1", &shown, ReactionOrigin::Stdin, clock);
                let mut recorder = Recorder::create(target.path(), "p1", meta).expect("a session");
                for step in &steps {
                    recorder.step(step).expect("written");
                }
                recorder.header(&lines[0], 0.0).expect("written");
                for (i, line) in lines[1..].iter().enumerate() {
                    let t = i as f64 / 30.0;
                    recorder.frame(line, t + 0.01, t).expect("written");
                    recorder.flush().expect("flushed");
                }
                black_box(recorder.dir().to_owned());
                target
            },
            BatchSize::PerIteration,
        );
    });
    group.finish();
}

fn simulated_cohort(c: &mut Criterion) {
    let mut group = c.benchmark_group("sessions");
    group.sample_size(10);
    group.bench_function("simulate cohort: 17 persons x 3 episodes of 200 steps", |b| {
        let fresh = || tempfile::tempdir().expect("a temporary folder");
        b.iter_batched(
            fresh,
            |dir| {
                black_box(generate(&cohort(17, 3), dir.path()).expect("a cohort"));
                dir
            },
            BatchSize::PerIteration,
        );
    });
    group.finish();
}

criterion_group!(benches, open, simulated_cohort);
criterion_main!(benches);
