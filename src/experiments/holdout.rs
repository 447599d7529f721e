//! The trained mappings' class probabilities for every event of each subject's holdout
//! episode: the evidence the H1 and prior-robustness experiments infer from.

use serde::Serialize;

use super::ExperimentError;
use crate::inference::{TRUE_RANKING, class_of_value};
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::config::Target;
use crate::mapping::dataset::{Cohort, EpisodeKey, Label, Sample};
use crate::mapping::model::NetInput;
use crate::mapping::protocol::Role;
use crate::robotaxi::field::ObjectKind;
use crate::robotaxi::planner::RewardMapping;

/// One event of a holdout episode: the object reached and the mapping's output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evidence {
    pub kind: ObjectKind,
    /// `[P(-5), P(-1), P(+6)]` for the reaction window around the event.
    pub probabilities: [f64; 3],
}

/// The evidence of one subject's holdout episode under one final model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldoutEvidence {
    pub repetition: usize,
    pub key: EpisodeKey,
    /// In time order.
    pub events: Vec<Evidence>,
}

/// Runs each final model (repetition `r` is `models[r]`) on the holdout episodes its
/// training split names, which must be in `cohort` (built with the run's stride).
pub fn holdout_evidence(
    models: &[Checkpoint],
    cohort: &Cohort,
) -> Result<Vec<HoldoutEvidence>, ExperimentError> {
    let mut evidence = Vec::new();
    for (repetition, model) in models.iter().enumerate() {
        let meta = &model.meta;
        if meta.hyper_params.target != Target::Reward {
            return Err(ExperimentError::Model {
                repetition,
                message: format!(
                    "it predicts `{}`, not reward classes",
                    meta.hyper_params.target.name()
                ),
            });
        }
        if meta.feature_stride != Some(cohort.stride) {
            return Err(ExperimentError::Model {
                repetition,
                message: format!(
                    "it was trained on features of stride {:?}, the sessions give stride {}",
                    meta.feature_stride, cohort.stride
                ),
            });
        }
        let Some(training) = &meta.training else {
            return Err(ExperimentError::Model {
                repetition,
                message: "it has no training record, so no holdout episodes".to_owned(),
            });
        };
        let net = model.net()?;
        let holdout = training.split.assignments.iter().filter(|a| a.role == Role::Holdout);
        for assignment in holdout {
            let episode = cohort
                .episodes
                .iter()
                .find(|episode| episode.key == assignment.key)
                .ok_or_else(|| ExperimentError::MissingEpisode(assignment.key.clone()))?;
            let samples = episode.samples(net.window()).samples;
            let refs: Vec<&Sample> = samples.iter().collect();
            let events = if refs.is_empty() {
                Vec::new()
            } else {
                let input = NetInput::from_samples(&refs, net.window())?;
                let rows = net.classify(&input)?.softmax_rows();
                samples
                    .iter()
                    .zip(rows)
                    .filter_map(|(sample, row)| {
                        let kind = reached_kind(sample.label)?;
                        let probabilities = [0, 1, 2].map(|i| f64::from(row[i]));
                        Some(Evidence { kind, probabilities: normalised(probabilities) })
                    })
                    .collect()
            };
            evidence.push(HoldoutEvidence { repetition, key: assignment.key.clone(), events });
        }
    }
    Ok(evidence)
}

/// The object type whose true reward is the label's (passenger +6, roadblock -1,
/// parked car -5): the episode shows which object was reached, and its reward follows.
fn reached_kind(label: Label) -> Option<ObjectKind> {
    let Label::Reward(class) = label else { return None };
    let truth = RewardMapping::RANKINGS[TRUE_RANKING];
    ObjectKind::ALL
        .into_iter()
        .find(|&kind| class_of_value(truth.value(kind)) == Some(class.index()))
}

/// Single-precision softmax outputs renormalised in double precision.
fn normalised(probabilities: [f64; 3]) -> [f64; 3] {
    let total: f64 = probabilities.iter().sum();
    probabilities.map(|p| p / total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::dataset::RewardClass;

    #[test]
    fn labels_name_the_object_reached_under_the_true_rewards() {
        let kinds: Vec<Option<ObjectKind>> = [
            RewardClass::from_reward(6.0),
            RewardClass::from_reward(-1.0),
            RewardClass::from_reward(-5.0),
        ]
        .map(|class| reached_kind(Label::Reward(class.unwrap())))
        .into();
        assert_eq!(
            kinds,
            vec![
                Some(ObjectKind::Passenger),
                Some(ObjectKind::Roadblock),
                Some(ObjectKind::ParkedCar)
            ]
        );
        assert_eq!(reached_kind(Label::Value(1.0)), None);
    }
}
