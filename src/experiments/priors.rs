//! Appx. I: how inference recovers from priors that favour a wrong ranking. Events are
//! drawn without replacement from the pooled holdout evidence; against the number used,
//! the tau of the MAP ranking and KL(soft-true || belief), averaged over repetitions.

use std::fmt::Write as _;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::ExperimentError;
use super::holdout::Evidence;
use crate::inference::{Belief, RANKING_COUNT, TRUE_RANKING, UpdateRule, ranking_tau};
use crate::robotaxi::planner::RewardMapping;

/// The ranking a prior favours, with its index in [`RewardMapping::RANKINGS`].
const FAVOURED: [(&str, usize); 3] = [("worst", 5), ("best", TRUE_RANKING), ("second best", 1)];

/// The prior masses the paper gives the favoured ranking.
const MASSES: [f64; 2] = [0.5, 0.9];

/// A starting belief of the experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prior {
    /// e.g. `P(worst) = 0.9`.
    pub name: String,
    pub probabilities: [f64; RANKING_COUNT],
}

/// The paper's seven priors: uniform, then P(worst), P(best), P(second best: passenger
/// first, negatives swapped) = p for p in 0.5, 0.9, the other rankings sharing 1 - p.
pub fn paper_priors() -> Vec<Prior> {
    let mut priors = vec![Prior { name: "uniform".to_owned(), probabilities: [1.0 / 6.0; 6] }];
    for (label, index) in FAVOURED {
        for mass in MASSES {
            let mut probabilities = [(1.0 - mass) / 5.0; RANKING_COUNT];
            probabilities[index] = mass;
            priors.push(Prior { name: format!("P({label}) = {mass}"), probabilities });
        }
    }
    priors
}

/// `exp(lambda * tau(m)) / Z`: the belief the experiment measures distance to.
pub fn soft_truth(lambda: f64) -> [f64; RANKING_COUNT] {
    let truth = RewardMapping::RANKINGS[TRUE_RANKING];
    let weights = RewardMapping::RANKINGS.map(|m| (lambda * ranking_tau(m, truth)).exp());
    let total: f64 = weights.iter().sum();
    weights.map(|w| w / total)
}

/// Settings of [`prior_curves`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PriorSettings {
    pub rule: UpdateRule,
    /// Of the soft truth.
    pub lambda: f64,
    pub repetitions: usize,
    /// Most events drawn per repetition (at most the pool).
    pub max_events: usize,
    pub seed: u64,
}

/// One point of a prior's curves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    pub events: usize,
    pub mean_tau: f64,
    pub mean_kl: f64,
}

/// A prior's curves, from 0 events to the most drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PriorCurve {
    pub prior: Prior,
    pub points: Vec<CurvePoint>,
}

/// What Appx. I states of its curves, beside which ours are reported.
pub const PAPER_STATEMENT: &str = "4 of the 6 priors recover the true ranking after enough \
     events; P(second best) = 0.9 is the hardest to recover from";

/// The name of the prior that favours no ranking.
const UNIFORM: &str = "uniform";

/// Mean taus this close to 1 count as every repetition's MAP ranking being the truth.
const TRUE_TAU: f64 = 1.0 - 1e-9;

impl PriorCurve {
    /// Whether the prior favours a ranking (every prior but the uniform one).
    pub fn misleading(&self) -> bool {
        self.prior.name != UNIFORM
    }

    /// The point after `events` events, if the curve reaches that far.
    pub fn at(&self, events: usize) -> Option<&CurvePoint> {
        self.points.iter().find(|point| point.events == events)
    }

    /// From how many events on every repetition's MAP ranking is the true one, to the
    /// end of the curve; `None` when it is not by the end.
    pub fn recovered_from(&self) -> Option<usize> {
        let last_wrong = self.points.iter().rposition(|point| point.mean_tau < TRUE_TAU);
        match last_wrong {
            None => self.points.first().map(|point| point.events),
            Some(index) => self.points.get(index + 1).map(|point| point.events),
        }
    }

    /// The point of lowest KL from the soft truth: the belief is closest to it there,
    /// and grows surer than the soft truth after.
    pub fn closest(&self) -> Option<&CurvePoint> {
        self.points.iter().min_by(|a, b| a.mean_kl.total_cmp(&b.mean_kl))
    }
}

/// Of the misleading priors, how many recover, and the hardest to recover from: the
/// one that recovers last, or of those that do not, the one whose MAP tau ends lowest.
pub fn recoveries(curves: &[PriorCurve]) -> (usize, usize, Option<&PriorCurve>) {
    let misleading: Vec<&PriorCurve> = curves.iter().filter(|c| c.misleading()).collect();
    let recovered = misleading.iter().filter(|c| c.recovered_from().is_some()).count();
    let last_tau = |curve: &PriorCurve| curve.points.last().map_or(f64::NAN, |p| p.mean_tau);
    let hardest = misleading.iter().copied().max_by(|a, b| {
        let events = |c: &PriorCurve| c.recovered_from().unwrap_or(usize::MAX);
        events(a).cmp(&events(b)).then(last_tau(b).total_cmp(&last_tau(a)))
    });
    (recovered, misleading.len(), hardest)
}

/// The event counts a report reads the curves at: 0, 10, 20, 50, 100, 200, 500, 1000,
/// ... while below `last`, then `last`.
pub fn reported_counts(last: usize) -> Vec<usize> {
    let mut counts = vec![0];
    let mut decade = 10;
    'decades: loop {
        for step in [1, 2, 5] {
            let count = step * decade;
            if count >= last {
                break 'decades;
            }
            counts.push(count);
        }
        decade *= 10;
    }
    if last > 0 {
        counts.push(last);
    }
    counts
}

/// Runs every prior of [`paper_priors`] on `pool`; repetition r of every prior draws the
/// same events, so the curves differ by prior alone.
pub fn prior_curves(
    pool: &[Evidence],
    settings: &PriorSettings,
) -> Result<Vec<PriorCurve>, ExperimentError> {
    if pool.is_empty() {
        return Err(ExperimentError::NoEvidence);
    }
    let target = soft_truth(settings.lambda);
    let truth = RewardMapping::RANKINGS[TRUE_RANKING];
    let drawn = settings.max_events.min(pool.len());
    let orders: Vec<Vec<usize>> = (0..settings.repetitions)
        .map(|repetition| {
            let mut rng = ChaCha8Rng::seed_from_u64(settings.seed.wrapping_add(repetition as u64));
            let mut order: Vec<usize> = (0..pool.len()).collect();
            order.shuffle(&mut rng);
            order.truncate(drawn);
            order
        })
        .collect();
    paper_priors()
        .into_iter()
        .map(|prior| {
            let mut tau_sum = vec![0.0; drawn + 1];
            let mut kl_sum = vec![0.0; drawn + 1];
            let mut tie_rng = ChaCha8Rng::seed_from_u64(settings.seed);
            for order in &orders {
                let mut belief = Belief::with_prior(prior.probabilities, settings.rule)?;
                for used in 0..=drawn {
                    if used > 0 {
                        let event = pool[order[used - 1]];
                        belief.update(event.kind, event.probabilities)?;
                    }
                    let map = RewardMapping::RANKINGS[belief.map_ranking(&mut tie_rng)];
                    tau_sum[used] += ranking_tau(map, truth);
                    kl_sum[used] += belief.kl_from(&target);
                }
            }
            let count = orders.len().max(1) as f64;
            let points = (0..=drawn)
                .map(|events| CurvePoint {
                    events,
                    mean_tau: tau_sum[events] / count,
                    mean_kl: kl_sum[events] / count,
                })
                .collect();
            Ok(PriorCurve { prior, points })
        })
        .collect()
}

/// The curves as CSV: `prior,events,mean_tau,mean_kl`.
pub fn curves_csv(curves: &[PriorCurve]) -> String {
    let mut out = String::from("prior,events,mean_tau,mean_kl\n");
    for curve in curves {
        for point in &curve.points {
            // Writing to a String cannot fail.
            let _ = writeln!(
                out,
                "{},{},{},{}",
                curve.prior.name, point.events, point.mean_tau, point.mean_kl
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::field::ObjectKind;

    #[test]
    fn the_seven_priors_put_their_mass_where_the_paper_says() {
        let priors = paper_priors();
        assert_eq!(priors.len(), 7);
        for prior in &priors {
            assert!((prior.probabilities.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert_eq!(priors[2].name, "P(worst) = 0.9");
        assert!((priors[2].probabilities[5] - 0.9).abs() < 1e-12);
        assert!((priors[2].probabilities[0] - 0.02).abs() < 1e-12);
        // Second best: passenger first, roadblock and parked car swapped.
        assert_eq!(
            RewardMapping::RANKINGS
                [priors[5].probabilities.iter().position(|&p| (p - 0.5).abs() < 1e-12).unwrap()],
            RewardMapping::new(6, -5, -1)
        );
    }

    fn curve(name: &str, taus: &[f64]) -> PriorCurve {
        let points = taus
            .iter()
            .enumerate()
            .map(|(events, &mean_tau)| CurvePoint {
                events,
                mean_tau,
                mean_kl: (events as f64 - 2.0).abs(),
            })
            .collect();
        PriorCurve { prior: Prior { name: name.to_owned(), probabilities: [0.0; 6] }, points }
    }

    #[test]
    fn recovery_is_when_every_repetition_stays_on_the_truth_to_the_end() {
        let quick = curve("P(best) = 0.9", &[1.0, 1.0, 1.0, 1.0]);
        let late = curve("P(worst) = 0.5", &[-1.0, 1.0, 0.5, 1.0]);
        let never = curve("P(second best) = 0.9", &[1.0 / 3.0, 1.0 / 3.0, 0.6, 0.8]);
        let lower = curve("P(second best) = 0.5", &[1.0 / 3.0, 1.0 / 3.0, 0.6, 0.9]);
        assert_eq!(quick.recovered_from(), Some(0));
        assert_eq!(late.recovered_from(), Some(3), "it left the truth at 2 events");
        assert_eq!(never.recovered_from(), None);
        assert_eq!(quick.closest().map(|p| p.events), Some(2));
        assert_eq!(late.at(3).map(|p| p.mean_tau), Some(1.0));
        assert!(late.at(4).is_none());
        let uniform = curve("uniform", &[0.0, 0.0, 0.0, 0.0]);
        let curves = [uniform, quick, late, lower, never];
        let (recovered, of, hardest) = recoveries(&curves);
        assert_eq!((recovered, of), (2, 4), "the uniform prior is not a misleading one");
        assert_eq!(hardest.map(|c| c.prior.name.as_str()), Some("P(second best) = 0.9"));
    }

    #[test]
    fn reported_counts_step_1_2_5_per_decade_and_end_at_the_last() {
        assert_eq!(reported_counts(3236), [0, 10, 20, 50, 100, 200, 500, 1000, 2000, 3236]);
        assert_eq!(reported_counts(200), [0, 10, 20, 50, 100, 200]);
        assert_eq!(reported_counts(7), [0, 7]);
        assert_eq!(reported_counts(0), [0]);
    }

    #[test]
    fn soft_truth_by_hand() {
        // lambda = ln 3: weights 3^tau over taus [1, 1/3, 1/3, -1/3, -1/3, -1].
        let soft = soft_truth(3_f64.ln());
        let third = 3_f64.powf(1.0 / 3.0);
        let weights = [3.0, third, third, 1.0 / third, 1.0 / third, 1.0 / 3.0];
        let total: f64 = weights.iter().sum();
        for (p, w) in soft.iter().zip(weights) {
            assert!((p - w / total).abs() < 1e-12);
        }
    }

    #[test]
    fn informative_evidence_pulls_every_prior_to_the_truth() {
        let pool: Vec<Evidence> = (0..60)
            .map(|i| match i % 3 {
                0 => Evidence { kind: ObjectKind::Passenger, probabilities: [0.1, 0.2, 0.7] },
                1 => Evidence { kind: ObjectKind::Roadblock, probabilities: [0.2, 0.6, 0.2] },
                _ => Evidence { kind: ObjectKind::ParkedCar, probabilities: [0.7, 0.2, 0.1] },
            })
            .collect();
        let settings = PriorSettings {
            rule: UpdateRule::BAYES,
            lambda: 2.0,
            repetitions: 5,
            max_events: 60,
            seed: 1,
        };
        let curves = prior_curves(&pool, &settings).unwrap();
        assert_eq!(curves.len(), 7);
        let worst = &curves[2];
        assert!((worst.points[0].mean_tau + 1.0).abs() < 1e-12, "starts at the worst ranking");
        for curve in &curves {
            let last = curve.points.last().unwrap();
            assert_eq!(last.events, 60);
            assert!((last.mean_tau - 1.0).abs() < 1e-12, "{}: {last:?}", curve.prior.name);
            assert!(last.mean_kl.is_finite());
        }
        // KL(soft || uniform) = sum soft ln(6 soft), before any event.
        let soft = soft_truth(2.0);
        let by_hand: f64 = soft.iter().map(|p| p * (6.0 * p).ln()).sum();
        assert!((curves[0].points[0].mean_kl - by_hand).abs() < 1e-12);
        assert!(curves_csv(&curves).starts_with("prior,events,mean_tau,mean_kl\nuniform,0,"));
    }
}
