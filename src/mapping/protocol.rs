//! The data splits of Appx. F.1: a holdout episode per subject, per-subject
//! train/test/validation folds for the search, and the final model's train/test split.

use std::collections::BTreeMap;

use rand::Rng;
use rand::seq::IndexedRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::MappingError;
use super::dataset::{EpisodeKey, Sample, SampleSet};

/// Half of an episode's samples, by time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Half {
    First,
    Second,
}

/// What an episode is used for in one split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    Train,
    /// This half is test data, the other half training data.
    Test(Half),
    Validation,
    /// Kept out of every split until the final evaluation.
    Holdout,
}

/// The role of one episode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Assignment {
    #[serde(flatten)]
    pub key: EpisodeKey,
    pub role: Role,
}

/// The roles of every episode of a cohort for one trained model.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    /// The subject whose episode validates (search folds); `None` for a final model.
    pub target: Option<String>,
    pub assignments: Vec<Assignment>,
}

/// The samples of a split.
#[derive(Debug, Clone, Default)]
pub struct SplitData<'a> {
    pub train: Vec<&'a Sample>,
    pub test: Vec<&'a Sample>,
    pub validation: Vec<&'a Sample>,
    pub holdout: Vec<&'a Sample>,
}

impl Split {
    /// Distributes the samples of `set` by role (episodes the split does not name are
    /// an error: the split was drawn for another cohort).
    pub fn apply<'a>(&self, set: &'a SampleSet) -> Result<SplitData<'a>, MappingError> {
        let roles: BTreeMap<&EpisodeKey, Role> =
            self.assignments.iter().map(|a| (&a.key, a.role)).collect();
        let mut data = SplitData::default();
        for episode in &set.episodes {
            let role = roles.get(&episode.key).ok_or_else(|| MappingError::Episode {
                subject: episode.key.subject.clone(),
                episode: episode.key.episode.clone(),
                message: "not part of the data split".to_owned(),
            })?;
            let samples = &episode.samples;
            let middle = samples.len() / 2;
            let (first, second) = samples.split_at(middle);
            match role {
                Role::Train => data.train.extend(samples),
                Role::Validation => data.validation.extend(samples),
                Role::Holdout => data.holdout.extend(samples),
                Role::Test(Half::First) => {
                    data.test.extend(first);
                    data.train.extend(second);
                }
                Role::Test(Half::Second) => {
                    data.train.extend(first);
                    data.test.extend(second);
                }
            }
        }
        Ok(data)
    }
}

/// The episodes of each subject, subjects in sorted order, episodes in cohort order.
fn by_subject(keys: &[EpisodeKey]) -> BTreeMap<&str, Vec<&EpisodeKey>> {
    let mut subjects: BTreeMap<&str, Vec<&EpisodeKey>> = BTreeMap::new();
    for key in keys {
        subjects.entry(key.subject.as_str()).or_default().push(key);
    }
    subjects
}

fn too_few(subject: &str, episodes: usize, needed: usize) -> MappingError {
    MappingError::Protocol(format!(
        "subject {subject} has {}; this protocol needs at least {needed} per subject",
        crate::report::counted(episodes, "episode", "episodes")
    ))
}

fn random_half(rng: &mut ChaCha8Rng) -> Half {
    if rng.random_bool(0.5) { Half::First } else { Half::Second }
}

/// Draws one holdout episode per subject.
pub fn draw_holdout(
    keys: &[EpisodeKey],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<EpisodeKey>, MappingError> {
    by_subject(keys)
        .into_iter()
        .map(|(subject, episodes)| {
            episodes.choose(rng).map(|key| (*key).clone()).ok_or_else(|| too_few(subject, 0, 1))
        })
        .collect()
}

/// The per-subject folds of the random search: for target subject `s`, validation is one
/// of `s`'s non-holdout episodes, test is a random half of an unused episode of every
/// subject, train is the rest.
pub fn search_folds(
    keys: &[EpisodeKey],
    holdout: &[EpisodeKey],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Split>, MappingError> {
    let subjects = by_subject(keys);
    let remaining = |episodes: &[&EpisodeKey]| -> Vec<EpisodeKey> {
        episodes.iter().filter(|key| !holdout.contains(key)).map(|key| (*key).clone()).collect()
    };
    for (subject, episodes) in &subjects {
        let left = remaining(episodes).len();
        if left < 2 {
            return Err(too_few(subject, episodes.len(), 3));
        }
    }
    let mut folds = Vec::with_capacity(subjects.len());
    for target in subjects.keys() {
        let mut roles: BTreeMap<EpisodeKey, Role> =
            holdout.iter().map(|key| (key.clone(), Role::Holdout)).collect();
        let target_left = remaining(&subjects[target]);
        let validation =
            target_left.choose(rng).cloned().expect("every subject has two or more episodes left");
        roles.insert(validation.clone(), Role::Validation);
        for (subject, episodes) in &subjects {
            let unused: Vec<EpisodeKey> =
                remaining(episodes).into_iter().filter(|key| *key != validation).collect();
            let test =
                unused.choose(rng).cloned().ok_or_else(|| too_few(subject, episodes.len(), 3))?;
            roles.insert(test, Role::Test(random_half(rng)));
        }
        folds.push(assemble(keys, Some((*target).to_owned()), &roles));
    }
    Ok(folds)
}

/// The final model's split: holdout kept out, half an episode per subject as test set
/// for early stopping, the rest for training.
pub fn final_split(
    keys: &[EpisodeKey],
    holdout: &[EpisodeKey],
    rng: &mut ChaCha8Rng,
) -> Result<Split, MappingError> {
    let mut roles: BTreeMap<EpisodeKey, Role> =
        holdout.iter().map(|key| (key.clone(), Role::Holdout)).collect();
    for (subject, episodes) in by_subject(keys) {
        let left: Vec<&EpisodeKey> =
            episodes.iter().copied().filter(|key| !holdout.contains(key)).collect();
        let test = left.choose(rng).ok_or_else(|| too_few(subject, episodes.len(), 2))?;
        roles.insert((*test).clone(), Role::Test(random_half(rng)));
    }
    Ok(assemble(keys, None, &roles))
}

fn assemble(
    keys: &[EpisodeKey],
    target: Option<String>,
    roles: &BTreeMap<EpisodeKey, Role>,
) -> Split {
    let assignments = keys
        .iter()
        .map(|key| Assignment {
            key: key.clone(),
            role: roles.get(key).copied().unwrap_or(Role::Train),
        })
        .collect();
    Split { target, assignments }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn keys(subjects: usize, episodes: usize) -> Vec<EpisodeKey> {
        (0..subjects)
            .flat_map(|s| {
                (0..episodes)
                    .map(move |e| EpisodeKey { subject: format!("s{s}"), episode: format!("e{e}") })
            })
            .collect()
    }

    fn role_count(split: &Split, subject: &str, want: fn(Role) -> bool) -> usize {
        split.assignments.iter().filter(|a| a.key.subject == subject && want(a.role)).count()
    }

    #[test]
    fn search_folds_follow_appendix_f1() {
        let keys = keys(4, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let holdout = draw_holdout(&keys, &mut rng).unwrap();
        assert_eq!(holdout.len(), 4);
        let folds = search_folds(&keys, &holdout, &mut rng).unwrap();
        assert_eq!(folds.len(), 4);
        for (fold, target) in folds.iter().zip(["s0", "s1", "s2", "s3"]) {
            assert_eq!(fold.target.as_deref(), Some(target));
            for subject in ["s0", "s1", "s2", "s3"] {
                assert_eq!(role_count(fold, subject, |r| r == Role::Holdout), 1);
                assert_eq!(role_count(fold, subject, |r| matches!(r, Role::Test(_))), 1);
                let validation = role_count(fold, subject, |r| r == Role::Validation);
                let train = role_count(fold, subject, |r| r == Role::Train);
                // The target's three episodes: holdout, validation, test; others: holdout, test, train.
                assert_eq!((validation, train), if subject == target { (1, 0) } else { (0, 1) });
            }
        }
    }

    #[test]
    fn final_split_tests_on_half_an_episode_per_subject() {
        let keys = keys(3, 3);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let holdout = draw_holdout(&keys, &mut rng).unwrap();
        let split = final_split(&keys, &holdout, &mut rng).unwrap();
        for subject in ["s0", "s1", "s2"] {
            assert_eq!(role_count(&split, subject, |r| matches!(r, Role::Test(_))), 1);
            assert_eq!(role_count(&split, subject, |r| r == Role::Train), 1);
        }
    }

    #[test]
    fn too_few_episodes_name_the_subject() {
        let mut keys = keys(2, 3);
        keys.retain(|k| !(k.subject == "s1" && k.episode != "e0"));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let holdout = draw_holdout(&keys, &mut rng).unwrap();
        let err = search_folds(&keys, &holdout, &mut rng).unwrap_err().to_string();
        assert!(err.contains("subject s1 has 1 episode"), "{err}");
    }
}
