//! Reaction pipeline throughput: parsing full 714-column OpenFace CSVs (MB/s), pooling
//! parsed rows into model frames (raw frames/s), and the simulated observer (17 persons
//! watching one 200-step study episode).

use std::fmt::Write as _;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use empathic::reactions::features::{Stride, extract};
use empathic::reactions::observer::{Difficulty, Observer, Population, simulate};
use empathic::reactions::openface::{AU_C, AU_R, POSE, parse_csv};
use empathic::robotaxi::episode::{STUDY_STEPS_PER_SECOND, observer_timeline, steady_step_times};
use empathic::robotaxi::record::Recording;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// OpenFace 2.x's full FeatureExtraction header (714 columns), in its order.
fn full_header() -> Vec<String> {
    let mut names: Vec<String> =
        ["frame", "face_id", "timestamp", "confidence", "success"].map(String::from).into();
    for eye in 0..2 {
        names.extend(["x", "y", "z"].map(|a| format!("gaze_{eye}_{a}")));
    }
    names.extend(["gaze_angle_x".into(), "gaze_angle_y".into()]);
    for axis in ["x", "y", "X", "Y", "Z"] {
        names.extend((0..56).map(|i| format!("eye_lmk_{axis}_{i}")));
    }
    names.extend(POSE.map(String::from));
    for axis in ["x", "y", "X", "Y", "Z"] {
        names.extend((0..68).map(|i| format!("{axis}_{i}")));
    }
    names.extend(["p_scale", "p_rx", "p_ry", "p_rz", "p_tx", "p_ty"].map(String::from));
    names.extend((0..34).map(|i| format!("p_{i}")));
    names.extend(AU_R.map(String::from));
    names.extend(AU_C.map(String::from));
    names
}

/// A realistic full OpenFace CSV: simulated AUs and pose, plausible values with
/// OpenFace's precision everywhere else.
fn full_csv(rows: usize) -> Vec<u8> {
    let header = full_header();
    assert_eq!(header.len(), 714);
    let person = Population::new(1, Difficulty::PaperLike).person(0);
    let mut observer = Observer::new(&person, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = header.join(", ");
    out.push('\n');
    for _ in 0..rows {
        let frame = observer.next_frame();
        let _ = write!(
            out,
            "{}, 0, {:.3}, {:.2}, {}",
            frame.frame,
            frame.timestamp,
            frame.confidence,
            u8::from(frame.success)
        );
        for _ in 0..6 {
            let _ = write!(out, ", {:.6}", rng.random_range(-1.0..1.0));
        }
        let _ =
            write!(out, ", {:.3}, {:.3}", rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
        for _ in 0..112 {
            let _ = write!(out, ", {:.1}", rng.random_range(200.0..900.0));
        }
        for _ in 0..168 {
            let _ = write!(out, ", {:.1}", rng.random_range(-80.0..700.0));
        }
        for (i, v) in frame.pose.iter().enumerate() {
            let _ = write!(out, ", {v:.*}", if i < 3 { 1 } else { 3 });
        }
        for _ in 0..136 {
            let _ = write!(out, ", {:.1}", rng.random_range(100.0..1000.0));
        }
        for _ in 0..204 {
            let _ = write!(out, ", {:.1}", rng.random_range(-90.0..650.0));
        }
        let _ = write!(out, ", {:.3}", rng.random_range(2.0..4.0));
        for _ in 0..5 {
            let _ = write!(out, ", {:.3}", rng.random_range(-1.0..1.0));
        }
        for _ in 0..34 {
            let _ = write!(out, ", {:.3}", rng.random_range(-20.0..20.0));
        }
        for v in frame.au_r.iter().chain(&frame.au_c) {
            let _ = write!(out, ", {v:.2}");
        }
        out.push('\n');
    }
    out.into_bytes()
}

fn parsing(c: &mut Criterion) {
    let csv = full_csv(3000);
    let mut group = c.benchmark_group("openface");
    group.throughput(Throughput::Bytes(csv.len() as u64));
    group.bench_function("parse_714_columns", |b| {
        b.iter(|| parse_csv(black_box(&csv), "bench.csv").expect("generated CSV parses"));
    });
    group.finish();
}

fn pooling(c: &mut Criterion) {
    let frames = parse_csv(&full_csv(20_000), "bench.csv").expect("generated CSV parses").frames;
    let mut group = c.benchmark_group("features");
    group.throughput(Throughput::Elements(frames.len() as u64));
    for stride in [1, 5] {
        let stride = Stride::new(stride).expect("positive stride");
        group.bench_function(format!("pool_stride_{stride}"), |b| {
            b.iter(|| extract(black_box(&frames), stride));
        });
    }
    group.finish();
}

/// The observer's figures watch a study recording of the authors' reference data (in
/// `../shared/reference`, or where `EMPATHIC_AUTHORS_DATA` points), which a user's clone
/// does not have: without it they are skipped, saying so.
fn observer(c: &mut Criterion) {
    let folder = std::env::var_os("EMPATHIC_AUTHORS_DATA").map_or_else(
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference"),
        std::path::PathBuf::from,
    );
    let path = folder.join("recordings/episode_0.record");
    if !path.is_file() {
        eprintln!(
            "skipped the observer figures: {} is absent (the authors' reference data; \
             EMPATHIC_AUTHORS_DATA points at it)",
            path.display()
        );
        return;
    }
    let recording = Recording::read(&path).expect("study recording reads");
    let times = steady_step_times(recording.steps.len(), STUDY_STEPS_PER_SECOND);
    let timeline = observer_timeline(&recording, &times);
    let persons = Population::new(2020, Difficulty::PaperLike).persons(17);
    let mut group = c.benchmark_group("observer");
    group.sample_size(20);
    group.bench_function("17_persons_200_steps_one_core", |b| {
        b.iter(|| {
            persons.iter().map(|p| simulate(p, black_box(&timeline), 0).csv.len()).sum::<usize>()
        });
    });
    group.finish();
}

criterion_group!(benches, parsing, pooling, observer);
criterion_main!(benches);
