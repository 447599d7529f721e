//! A small training run on a simulated cohort, through the same path as real data:
//! the reactions module's simulated observer writes OpenFace CSVs for persons watching
//! three study episodes, the feature pipeline pools them, the reward events become
//! samples, and the mapping trains under the per-subject protocol.
//!
//! Results here are on a simulated cohort (seed 3, difficulty easy), not the paper's.

use crate::support;

use empathic::mapping::config::{Inputs, RawHyperParams, Schedule, Target, WindowSpec};
use empathic::mapping::dataset::{
    Cohort, EpisodeFrames, EpisodeKey, Label, LabelledEvent, Provenance, RewardClass,
};
use empathic::mapping::protocol::{draw_holdout, search_folds};
use empathic::mapping::train::{JobId, Monitor, TrainEvent, train};
use empathic::reactions::features::{Stride, extract};
use empathic::reactions::observer::{Difficulty, Population, simulate};
use empathic::reactions::openface::parse_csv;
use empathic::robotaxi::episode::{STUDY_STEPS_PER_SECOND, observer_timeline, steady_step_times};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn simulated_cohort(persons: usize, seed: u64) -> Cohort {
    let stride = Stride::new(5).unwrap();
    let mut episodes = Vec::new();
    for (index, person) in
        Population::new(seed, Difficulty::Easy).persons(persons).iter().enumerate()
    {
        for (session, episode) in [2, 37, 41].into_iter().enumerate() {
            let recording = support::study_episode(episode);
            let timeline = observer_timeline(
                &recording,
                &steady_step_times(recording.steps.len(), STUDY_STEPS_PER_SECOND),
            );
            let simulation = simulate(person, &timeline, session as u64);
            let frames =
                extract(&parse_csv(simulation.csv.as_bytes(), "simulated").unwrap().frames, stride);
            let events = timeline
                .rewards()
                .filter_map(|(time_s, value)| {
                    RewardClass::from_reward(value)
                        .map(|class| LabelledEvent { time_s, label: Label::Reward(class) })
                })
                .collect();
            episodes.push(EpisodeFrames {
                key: EpisodeKey { subject: format!("p{index:02}"), episode: episode.to_string() },
                frames,
                events,
                annotations: Some(simulation.annotations),
            });
        }
    }
    Cohort { stride: stride.rows(), episodes, provenance: Provenance::default() }
}

#[test]
fn a_small_run_on_a_simulated_cohort_beats_the_class_prior() {
    let cohort = simulated_cohort(4, 3);
    let hp = RawHyperParams {
        window: WindowSpec { before: 0, after: 12 },
        fau_embed: 32,
        head_embed: 16,
        widths: vec![64, 16],
        dropout: 0.3,
        lambda1: 1.0,
        lambda2: 0.5,
        learning_rate: 0.003,
        batch_size: 8,
        max_epochs: 12,
        patience: None,
        schedule: Schedule::constant(),
        inputs: Inputs::Both,
        target: Target::Reward,
    }
    .check()
    .unwrap();
    let keys = cohort.keys();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let holdout = draw_holdout(&keys, &mut rng).unwrap();
    let folds = search_folds(&keys, &holdout, &mut rng).unwrap();
    let set = cohort.samples(hp.window());
    // About 49 reward events per episode; one may fall before the first tracked frame.
    assert!(set.episodes.iter().all(|e| e.samples.len() > 40 && e.dropped_events <= 1));
    let sink = |_: TrainEvent| {};
    let monitor = Monitor::new(&sink, None);
    let (mut validation, mut baseline) = (0.0, 0.0);
    for split in &folds {
        let data = split.apply(&set).unwrap();
        let trained = train(&hp, &data, split.clone(), 1, JobId::default(), &monitor).unwrap();
        validation += trained.record.best().unwrap().validation.unwrap();
        baseline += trained.record.baseline.unwrap();
    }
    let folds = folds.len() as f64;
    let (validation, baseline) = (validation / folds, baseline / folds);
    assert!(
        validation < 0.8 * baseline,
        "mean validation {validation} against the class prior's {baseline}"
    );
}
