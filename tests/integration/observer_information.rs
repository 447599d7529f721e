//! Whether the simulated observer's features carry information about events: a simple
//! classifier on reaction windows must beat chance at the easy level and stay at chance
//! at the null level.
//!
//! Deterministic: fixed population and timeline seeds. The classifier is nearest
//! centroid on standardised window means, trained on each person's first 60 % of events
//! and scored on the rest. With n test events, chance accuracy has standard deviation
//! `sqrt(0.25 / n)` (about 0.04 here); the thresholds sit 4 of those from 0.5.

use empathic::reactions::features::{FRAME_LEN, Stride, extract};
use empathic::reactions::observer::{Difficulty, Population, simulate};
use empathic::reactions::openface::parse_csv;
use empathic::reactions::windows::{WindowSpec, event_frame, window};
use empathic::timeline::{EventKind, TimedEvent, Timeline};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PERSONS: usize = 8;
const EVENTS: usize = 48;

/// Reward events 3.5-5.5 s apart, half positive (+6), half negative (-1 or -5).
fn episode(seed: u64) -> Timeline {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = 2.0;
    let mut events = Vec::with_capacity(EVENTS);
    for _ in 0..EVENTS {
        let value = match rng.random_range(0..4) {
            0 | 1 => 6.0,
            2 => -1.0,
            _ => -5.0,
        };
        events.push(TimedEvent { time_s: t, kind: EventKind::Reward { value } });
        t += rng.random_range(3.5..5.5);
    }
    Timeline::new(t + 3.0, events)
}

type Sample = (Vec<f64>, bool);

/// (train, test) windows of every person, labelled positive or not.
fn samples(difficulty: Difficulty) -> (Vec<Sample>, Vec<Sample>) {
    let population = Population::new(2020, difficulty);
    let mut train = Vec::new();
    let mut test = Vec::new();
    for index in 0..PERSONS {
        let timeline = episode(100 + index as u64);
        let simulation = simulate(&population.person(index), &timeline, 0);
        let frames =
            parse_csv(simulation.csv.as_bytes(), "sim.csv").expect("simulated CSV parses").frames;
        let pooled = extract(&frames, Stride::DEFAULT);
        for (i, (time, value)) in timeline.rewards().enumerate() {
            let anchor = event_frame(&pooled, time).expect("events lie inside the recording");
            let window = window(&pooled, anchor, WindowSpec::REFERENCE).expect("anchor in range");
            let mut mean = vec![0.0; FRAME_LEN];
            let fau = window.fau.chunks(35);
            let head = window.head.chunks(54);
            let frames = WindowSpec::REFERENCE.frames() as f64;
            for (f, h) in fau.zip(head) {
                for (m, v) in mean.iter_mut().zip(f.iter().chain(h)) {
                    *m += v / frames;
                }
            }
            let sample = (mean, value > 0.0);
            if i < EVENTS * 6 / 10 {
                train.push(sample);
            } else {
                test.push(sample);
            }
        }
    }
    (train, test)
}

/// Accuracy of nearest-centroid classification on standardised features.
fn nearest_centroid_accuracy(train: &[Sample], test: &[Sample]) -> (f64, usize) {
    let dims = train[0].0.len();
    let n = train.len() as f64;
    let mean: Vec<f64> = (0..dims).map(|d| train.iter().map(|s| s.0[d]).sum::<f64>() / n).collect();
    let sd: Vec<f64> = (0..dims)
        .map(|d| {
            let var = train.iter().map(|s| (s.0[d] - mean[d]).powi(2)).sum::<f64>() / n;
            var.sqrt().max(1e-9)
        })
        .collect();
    let z = |x: &[f64]| -> Vec<f64> { (0..dims).map(|d| (x[d] - mean[d]) / sd[d]).collect() };
    let centroid = |label: bool| -> Vec<f64> {
        let members: Vec<Vec<f64>> =
            train.iter().filter(|s| s.1 == label).map(|s| z(&s.0)).collect();
        (0..dims)
            .map(|d| members.iter().map(|m| m[d]).sum::<f64>() / members.len() as f64)
            .collect()
    };
    let (positive, negative) = (centroid(true), centroid(false));
    let distance =
        |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    let correct = test
        .iter()
        .filter(|(x, label)| {
            let x = z(x);
            (distance(&x, &positive) < distance(&x, &negative)) == *label
        })
        .count();
    (correct as f64 / test.len() as f64, test.len())
}

fn chance_margin(n: usize) -> f64 {
    4.0 * (0.25 / n as f64).sqrt()
}

#[test]
fn easy_windows_tell_positive_from_negative_events() {
    let (train, test) = samples(Difficulty::Easy);
    let (accuracy, n) = nearest_centroid_accuracy(&train, &test);
    eprintln!("easy: accuracy {accuracy:.3} on {n} held-out events");
    assert!(accuracy > 0.5 + chance_margin(n), "easy accuracy {accuracy:.3} (n = {n})");
}

#[test]
fn null_windows_carry_no_information_about_events() {
    let (train, test) = samples(Difficulty::Null);
    let (accuracy, n) = nearest_centroid_accuracy(&train, &test);
    eprintln!("null: accuracy {accuracy:.3} on {n} held-out events");
    assert!((accuracy - 0.5).abs() < chance_margin(n), "null accuracy {accuracy:.3} (n = {n})");
}
