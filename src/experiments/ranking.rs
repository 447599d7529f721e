//! H1: the reward ranking inferred from each subject's holdout reactions, scored by
//! Kendall's tau against the truth, tested with the one-sided Wilcoxon signed-rank test.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::ExperimentError;
use super::holdout::HoldoutEvidence;
use crate::inference::{Belief, InferenceError, TRUE_RANKING, UpdateRule, ranking_tau};
use crate::robotaxi::planner::RewardMapping;
use crate::stats::{WilcoxonTest, wilcoxon_greater};

/// One subject's result: tau of the MAP ranking on their holdout episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubjectTau {
    pub id: String,
    /// Mean over the final models (repetitions).
    pub tau: f64,
    /// Per repetition, in repetition order.
    pub repetition_taus: Vec<f64>,
    /// Holdout events per repetition.
    pub events: Vec<usize>,
}

/// Mean tau once `events` events of every holdout episode are used (an episode with
/// fewer counts with all of its events).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TauAtEvents {
    pub events: usize,
    pub mean_tau: f64,
}

/// The outcome of [`rank_holdouts`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankingOutcome {
    pub subjects: Vec<SubjectTau>,
    pub mean_tau: f64,
    /// One-sided (tau > 0) over the subjects' mean taus; `None` when every tau is 0.
    pub wilcoxon_p: Option<f64>,
    pub wilcoxon: Option<WilcoxonTest>,
    pub tau_by_events: Vec<TauAtEvents>,
    /// Subject-repetitions left out because their holdout episode had no events.
    pub without_events: Vec<String>,
}

/// Infers each holdout episode's ranking from a uniform prior under `rule` (MAP ties
/// broken from `seed`), averages tau per subject over repetitions and tests it.
pub fn rank_holdouts(
    evidence: &[HoldoutEvidence],
    rule: UpdateRule,
    seed: u64,
) -> Result<RankingOutcome, ExperimentError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut by_subject: BTreeMap<&str, Vec<(usize, Vec<f64>)>> = BTreeMap::new();
    let mut without_events = Vec::new();
    for episode in evidence {
        if episode.events.is_empty() {
            without_events
                .push(format!("{} (repetition {})", episode.key.subject, episode.repetition));
            continue;
        }
        let trace = tau_trace(episode, rule, &mut rng)?;
        by_subject.entry(&episode.key.subject).or_default().push((episode.events.len(), trace));
    }
    let subjects: Vec<SubjectTau> = by_subject
        .iter()
        .map(|(id, runs)| {
            let repetition_taus: Vec<f64> =
                runs.iter().filter_map(|(_, trace)| trace.last().copied()).collect();
            SubjectTau {
                id: (*id).to_owned(),
                tau: mean(&repetition_taus),
                repetition_taus,
                events: runs.iter().map(|(events, _)| *events).collect(),
            }
        })
        .collect();
    if subjects.is_empty() {
        return Err(ExperimentError::NoEvidence);
    }
    let taus: Vec<f64> = subjects.iter().map(|s| s.tau).collect();
    let wilcoxon = wilcoxon_greater(&taus).ok();
    let longest = by_subject.values().flatten().map(|(events, _)| *events).max().unwrap_or(0);
    let tau_by_events = (1..=longest)
        .map(|events| {
            let per_subject: Vec<f64> = by_subject
                .values()
                .map(|runs| {
                    let at: Vec<f64> =
                        runs.iter().map(|(n, trace)| trace[events.min(*n) - 1]).collect();
                    mean(&at)
                })
                .collect();
            TauAtEvents { events, mean_tau: mean(&per_subject) }
        })
        .collect();
    Ok(RankingOutcome {
        mean_tau: mean(&taus),
        wilcoxon_p: wilcoxon.map(|w| w.p),
        wilcoxon,
        subjects,
        tau_by_events,
        without_events,
    })
}

/// Tau of the MAP ranking after each event of the episode.
fn tau_trace(
    episode: &HoldoutEvidence,
    rule: UpdateRule,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<f64>, InferenceError> {
    let truth = RewardMapping::RANKINGS[TRUE_RANKING];
    let mut belief = Belief::uniform(rule);
    episode
        .events
        .iter()
        .map(|event| {
            belief.update(event.kind, event.probabilities)?;
            Ok(ranking_tau(RewardMapping::RANKINGS[belief.map_ranking(rng)], truth))
        })
        .collect()
}

pub(super) fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::holdout::Evidence;
    use crate::mapping::dataset::EpisodeKey;
    use crate::robotaxi::field::ObjectKind;

    fn episode(subject: &str, repetition: usize, events: Vec<Evidence>) -> HoldoutEvidence {
        let key = EpisodeKey { subject: subject.to_owned(), episode: "e".to_owned() };
        HoldoutEvidence { repetition, key, events }
    }

    fn event(kind: ObjectKind, probabilities: [f64; 3]) -> Evidence {
        Evidence { kind, probabilities }
    }

    #[test]
    fn subjects_average_their_repetitions_and_the_curve_follows_the_events() {
        use ObjectKind::{ParkedCar, Passenger};
        // Subject a: a confident passenger +6 then a parked car -5: the truth after two
        // events (tau 1); after the first, rankings 0 and 1 tie (tau 1 or 1/3).
        // Subject b: a passenger read as -5: MAP puts passenger last, ranking 3 or 5
        // (tau -1/3 or -1) whatever the tie-break.
        let evidence = vec![
            episode(
                "a",
                0,
                vec![event(Passenger, [0.05, 0.05, 0.9]), event(ParkedCar, [0.9, 0.05, 0.05])],
            ),
            episode(
                "a",
                1,
                vec![event(Passenger, [0.05, 0.05, 0.9]), event(ParkedCar, [0.8, 0.1, 0.1])],
            ),
            episode("b", 0, vec![event(Passenger, [0.9, 0.05, 0.05])]),
            episode("c", 0, vec![]),
        ];
        let outcome = rank_holdouts(&evidence, UpdateRule::BAYES, 3).unwrap();
        assert_eq!(outcome.subjects.len(), 2);
        let a = &outcome.subjects[0];
        assert_eq!((a.id.as_str(), a.tau, a.events.clone()), ("a", 1.0, vec![2, 2]));
        let b = &outcome.subjects[1];
        assert!((b.tau + 1.0).abs() < 1e-12 || (b.tau + 1.0 / 3.0).abs() < 1e-12, "{b:?}");
        assert_eq!(outcome.without_events, vec!["c (repetition 0)".to_owned()]);
        assert_eq!(outcome.tau_by_events.len(), 2);
        assert!((outcome.tau_by_events[1].mean_tau - f64::midpoint(1.0, b.tau)).abs() < 1e-12);
        assert!((outcome.mean_tau - f64::midpoint(1.0, b.tau)).abs() < 1e-12);
        assert!(outcome.wilcoxon_p.is_some());
    }

    #[test]
    fn no_events_at_all_is_an_error() {
        let evidence = vec![episode("a", 0, vec![])];
        assert!(matches!(
            rank_holdouts(&evidence, UpdateRule::BAYES, 0),
            Err(ExperimentError::NoEvidence)
        ));
    }
}
