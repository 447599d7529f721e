//! The authors' 50 study episodes against our environment's rules.

use std::path::{Path, PathBuf};

use crate::support;

use empathic::robotaxi::study_agent::{STUDY_EPISODES, StudyAgentCheck, study_episodes};
use empathic::robotaxi::verify::{Rule, verify};
use empathic::robotaxi::{EpisodeConfig, ObjectKind, Point, Recording};

fn recordings_dir(reference: &Path) -> PathBuf {
    reference.join("recordings")
}

fn reference_files(reference: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(recordings_dir(reference))
        .expect("the reference recordings are beside the project")
        .map(|entry| entry.expect("a readable directory entry").path())
        .filter(|path| path.extension().is_some_and(|e| e == "record"))
        .collect();
    files.sort();
    files
}

#[test]
fn all_reference_episodes_obey_the_rules() {
    let Some(reference) = support::authors_data() else { return };
    let files = reference_files(&reference);
    assert_eq!(files.len(), 50);
    let mut transitions = 0;
    for path in &files {
        let recording = Recording::read(path).unwrap();
        assert_eq!(recording.episode_config(), EpisodeConfig::STUDY, "{}", path.display());
        let report = verify(&recording, recording.episode_config());
        assert_eq!(report.violations, vec![], "{}", path.display());
        transitions += report.transitions;
    }
    assert_eq!(transitions, 10_000);
}

#[test]
fn the_watched_episodes_have_the_documented_returns() {
    let Some(reference) = support::authors_data() else { return };
    let expected = [(2, -3), (37, -13), (41, 22), (31, 7), (30, -25), (46, 24)];
    for (episode, total) in expected {
        let path = recordings_dir(&reference).join(format!("episode_{episode}.record"));
        let recording = Recording::read(&path).unwrap();
        let sum: i64 = recording.steps.iter().map(|s| i64::from(s.reward)).sum();
        assert_eq!(sum, total, "episode {episode}");
    }
}

#[test]
fn a_corrupted_copy_is_caught_at_the_corrupted_step() {
    let Some(reference) = support::authors_data() else { return };
    let original =
        std::fs::read_to_string(recordings_dir(&reference).join("episode_2.record")).unwrap();
    let dir = tempfile::tempdir().unwrap();

    // Step 13 takes a passenger (+6); claim it paid +2.
    let wrong_reward = original.replacen("R=6", "R=2", 1);
    let path = dir.path().join("wrong_reward.record");
    std::fs::write(&path, wrong_reward).unwrap();
    let recording = Recording::read(&path).unwrap();
    let report = verify(&recording, EpisodeConfig::STUDY);
    assert_eq!(report.violations.first().map(|v| (v.step, v.rule)), Some((13, Rule::Reward)));

    // Step 10 punches the wall at (7, 6); claim it did not.
    let unpunched = original.replacen("punch:True", "punch:False", 1);
    let recording = Recording::parse(&unpunched).unwrap();
    let first = verify(&recording, EpisodeConfig::STUDY).violations.into_iter().next().unwrap();
    assert_eq!((first.step, first.rule), (10, Rule::WallRecord), "{first}");

    // Block 21: move an object nobody touched to an empty cell.
    let mut recording = Recording::parse(&original).unwrap();
    let field = &mut recording.steps[21].field;
    let (kind, from) = ObjectKind::ALL
        .into_iter()
        .find_map(|kind| field.positions(kind).next().map(|p| (kind, p)))
        .unwrap();
    let to: Point = field.empty_cells().next().unwrap();
    field.set_object(from, None);
    field.set_object(to, Some(kind));
    let path = dir.path().join("teleported.record");
    std::fs::write(&path, recording.to_legacy_text()).unwrap();
    let recording = Recording::read(&path).unwrap();
    let report = verify(&recording, EpisodeConfig::STUDY);
    let first = report.violations.first().unwrap();
    assert_eq!((first.step, first.rule), (21, Rule::Objects), "{first}");
    assert_eq!(first.line, 3 + 21 * 15, "{first}");
}

fn study_episode(reference: &Path, n: usize) -> Recording {
    Recording::read(&recordings_dir(reference).join(format!("episode_{n}.record"))).unwrap()
}

#[test]
fn one_study_agent_fed_the_episodes_in_order_reproduces_every_move() {
    let Some(reference) = support::authors_data() else { return };
    let mut check = StudyAgentCheck::new();
    let (mut reproduced, mut moves) = (0, 0);
    for n in 0..STUDY_EPISODES {
        let report = check.check(&study_episode(&reference, n)).unwrap();
        assert_eq!(report.misses, vec![], "episode {n}");
        reproduced += report.reproduced;
        moves += report.moves;
    }
    assert_eq!((reproduced, moves), (10_000, 10_000));
}

#[test]
fn the_regenerated_study_run_is_the_recorded_one_block_for_block() {
    let Some(reference) = support::authors_data() else { return };
    let ours = study_episodes(STUDY_EPISODES);
    for (n, episode) in ours.iter().enumerate() {
        let theirs = study_episode(&reference, n);
        assert_eq!(episode.step_limit, theirs.step_limit);
        assert_eq!(episode.steps.len(), theirs.steps.len(), "episode {n}");
        for (t, (a, b)) in episode.steps.iter().zip(&theirs.steps).enumerate() {
            let without_line = |s: &empathic::robotaxi::record::RecordedStep| {
                empathic::robotaxi::record::RecordedStep { line: 0, ..s.clone() }
            };
            assert_eq!(without_line(a), without_line(b), "episode {n}, block {t}");
        }
        let mut expected = theirs.statistics.clone();
        let mut found = episode.statistics.clone();
        expected.sort_by(|x, y| x.0.cmp(&y.0));
        found.sort_by(|x, y| x.0.cmp(&y.0));
        assert_eq!(found, expected, "episode {n} statistics");
    }
}
