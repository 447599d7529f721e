//! The task-statistic cohort of Appx. J from the bundled sessions: every step is a
//! sample anchored when it was shown, labelled with its statistic, the same for every
//! person who watched the same episode; and a value target trains from the label mean.

use std::path::{Path, PathBuf};

use empathic::mapping::config::{RawHyperParams, Target, WindowSpec};
use empathic::mapping::dataset::Label;
use empathic::mapping::protocol::{draw_holdout, final_split};
use empathic::mapping::train::{JobId, Monitor, TrainEvent, train};
use empathic::reactions::features::Stride;
use empathic::robotaxi::statistics::RolloutSettings;
use empathic::robotaxi::statistics::TaskStatistic;
use empathic::session::SessionSet;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions")
}

const ROLLOUTS: RolloutSettings = RolloutSettings { rollouts: 2, horizon: 10, seed: 1 };

#[test]
fn every_step_is_a_sample_labelled_alike_for_everyone_who_saw_the_episode() {
    let set = SessionSet::open(&[bundled()]).unwrap();
    let (cohort, skipped) =
        set.statistics_cohort(Stride::DEFAULT, Target::Statistic(TaskStatistic::QStar), &ROLLOUTS);
    assert!(skipped.is_empty(), "{skipped:?}");
    assert_eq!(cohort.episodes.len(), 9);
    assert_eq!(cohort.provenance.target, Target::Statistic(TaskStatistic::QStar));
    assert_eq!(cohort.provenance.rollouts, Some(ROLLOUTS));
    assert_eq!(cohort.provenance.simulated_sessions, 9);
    let session = set.sessions.iter().find(|s| s.meta.id == "sim-00-mixed-seed2021").unwrap();
    let episode = cohort.episodes.iter().find(|e| e.key.episode == session.meta.id).unwrap();
    assert_eq!(episode.events.len(), 40, "one per step, the initial field not counted");
    let offset = session.offset_s().unwrap();
    for (event, step) in episode.events.iter().zip(&session.steps[1..]) {
        assert!((event.time_s - (step.t_s - offset)).abs() < 1e-12);
        assert!(matches!(event.label, Label::Value(_)));
    }
    let labels = |id: &str| -> Vec<Label> {
        let episode = cohort.episodes.iter().find(|e| e.key.episode == id).unwrap();
        episode.events.iter().map(|e| e.label).collect()
    };
    // Persons 0 and 2 both watched the episode of seed 2021.
    assert_eq!(labels("sim-00-mixed-seed2021"), labels("sim-02-mixed-seed2021"));
    assert_ne!(labels("sim-00-mixed-seed2021"), labels("sim-00-mixed-seed2020"));

    let (optimality, _) = set.statistics_cohort(
        Stride::DEFAULT,
        Target::Statistic(TaskStatistic::Optimality),
        &ROLLOUTS,
    );
    let optimal: Vec<bool> = optimality.episodes[0]
        .events
        .iter()
        .map(|e| match e.label {
            Label::Optimal(optimal) => optimal,
            other => panic!("{other:?}"),
        })
        .collect();
    assert!(optimal.iter().any(|&o| o) && optimal.iter().any(|&o| !o), "{optimal:?}");
}

#[test]
fn a_value_target_starts_at_the_label_mean_and_reports_it_as_the_baseline() {
    let set = SessionSet::open(&[bundled()]).unwrap();
    // Q* of the bundled episodes at horizon 10 averages about 10, spread about 3.4.
    let (cohort, _) =
        set.statistics_cohort(Stride::DEFAULT, Target::Statistic(TaskStatistic::QStar), &ROLLOUTS);
    let hp = RawHyperParams {
        window: WindowSpec { before: 0, after: 6 },
        fau_embed: 8,
        head_embed: 8,
        widths: vec![16, 8],
        learning_rate: 1e-6,
        max_epochs: 1,
        target: Target::Statistic(TaskStatistic::QStar),
        ..RawHyperParams::paper()
    }
    .check()
    .unwrap();
    let keys = cohort.keys();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let holdout = draw_holdout(&keys, &mut rng).unwrap();
    let split = final_split(&keys, &holdout, &mut rng).unwrap();
    let set = cohort.samples(hp.window());
    let mut data = split.apply(&set).unwrap();
    data.validation = std::mem::take(&mut data.holdout);
    let sink = |_: TrainEvent| {};
    let trained =
        train(&hp, &data, split, 4, JobId::default(), &Monitor::new(&sink, None)).unwrap();
    let record = &trained.record;
    let (test, baseline) = (record.curves[0].test.unwrap(), record.test_baseline.unwrap());
    // Barely trained (a tiny rate), the mapping predicts about the training mean, so its
    // test loss is close to the baseline's, the spread around that mean, and far below
    // the mean's square (what a head starting near 0 would score).
    assert!(baseline > 1.0 && baseline < 40.0, "{baseline}");
    assert!((test - baseline).abs() < 0.3 * baseline, "test {test} vs baseline {baseline}");
}
