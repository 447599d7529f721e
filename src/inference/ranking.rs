//! The rankings as predictions of reward classes, and Kendall's tau between rankings.

use crate::robotaxi::field::ObjectKind;
use crate::robotaxi::planner::RewardMapping;

/// How many rankings there are (3! orderings of the three object types).
pub const RANKING_COUNT: usize = RewardMapping::RANKINGS.len();

/// The index of the true ranking in [`RewardMapping::RANKINGS`].
pub const TRUE_RANKING: usize = 0;

/// The class index (0: -5, 1: -1, 2: +6, the mapping's output order) of a reward value,
/// or `None` for a value that is not one of the three.
pub const fn class_of_value(value: i32) -> Option<usize> {
    match value {
        -5 => Some(0),
        -1 => Some(1),
        6 => Some(2),
        _ => None,
    }
}

/// The class that `ranking` predicts for an event of `kind`.
pub fn predicted_class(ranking: RewardMapping, kind: ObjectKind) -> usize {
    // Every ranking in RANKINGS uses exactly the three class values.
    class_of_value(ranking.value(kind)).unwrap_or(0)
}

/// Kendall's tau between two rankings over the three object types: concordant pairs
/// minus discordant pairs over 3, so one of -1, -1/3, 1/3, 1.
pub fn ranking_tau(ranking: RewardMapping, truth: RewardMapping) -> f64 {
    let kinds = ObjectKind::ALL;
    let mut score = 0_i32;
    for (i, &a) in kinds.iter().enumerate() {
        for &b in &kinds[i + 1..] {
            let ours = (ranking.value(a) - ranking.value(b)).signum();
            let theirs = (truth.value(a) - truth.value(b)).signum();
            score += ours * theirs;
        }
    }
    f64::from(score) / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    const RANKINGS: [RewardMapping; 6] = RewardMapping::RANKINGS;

    #[test]
    fn tau_of_each_ranking_against_the_truth() {
        // By hand, pairs (passenger, roadblock), (passenger, parked car), (roadblock,
        // parked car), truth 6 > -1 > -5:
        // [6,-1,-5] all 3 concordant: 1; [6,-5,-1] last pair swapped: 1/3;
        // [-1,6,-5] first pair swapped: 1/3; [-5,6,-1] 1 concordant: -1/3;
        // [-1,-5,6] 1 concordant: -1/3; [-5,-1,6] reversed: -1.
        let expected = [1.0, 1.0 / 3.0, 1.0 / 3.0, -1.0 / 3.0, -1.0 / 3.0, -1.0];
        for (ranking, want) in RANKINGS.iter().zip(expected) {
            let tau = ranking_tau(*ranking, RANKINGS[TRUE_RANKING]);
            assert!((tau - want).abs() < 1e-12, "{ranking:?}: {tau} != {want}");
        }
    }

    #[test]
    fn tau_is_symmetric() {
        for a in RANKINGS {
            for b in RANKINGS {
                assert!((ranking_tau(a, b) - ranking_tau(b, a)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn predicted_classes_follow_the_values() {
        let truth = RANKINGS[TRUE_RANKING];
        assert_eq!(predicted_class(truth, ObjectKind::Passenger), 2);
        assert_eq!(predicted_class(truth, ObjectKind::Roadblock), 1);
        assert_eq!(predicted_class(truth, ObjectKind::ParkedCar), 0);
        assert_eq!(class_of_value(0), None);
    }
}
