//! The log-space posterior over the six rankings and the rules that update it.

use std::fmt;

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::ranking::{RANKING_COUNT, predicted_class};
use crate::robotaxi::field::ObjectKind;
use crate::robotaxi::planner::RewardMapping;

/// How far class probabilities may sum from 1 (single-precision softmax outputs).
const SUM_TOLERANCE: f64 = 1e-4;

/// Log weights this close to the largest count as tied for the MAP ranking.
const TIE_TOLERANCE: f64 = 1e-12;

/// How one event's class probabilities change the belief.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
pub enum UpdateRule {
    /// `P(m) ∝ P(m) · P(m(q) | x)^beta`: beta = 1 is the plain Bayesian update, smaller
    /// values temper an over-confident mapping.
    Tempered { beta: f64 },
    /// The authors' online agent (`reward_learning_agent.py`): `P(m) ∝ P(m) ·
    /// exp(P(m(q) | x))`, so one event moves a ratio between rankings by at most e. The
    /// authors fed it the softmax averaged over the 4 newest outputs; that averaging is
    /// the caller's.
    AuthorsOnline,
}

impl UpdateRule {
    /// The plain Bayesian update.
    pub const BAYES: Self = Self::Tempered { beta: 1.0 };
    /// The authors' offline rule (`test_facs.py`: log-probabilities summed, divided by
    /// 100, softmax), which is exactly beta = 0.01.
    pub const AUTHORS_OFFLINE: Self = Self::Tempered { beta: 0.01 };

    /// A tempered update; beta must be finite and positive.
    pub fn tempered(beta: f64) -> Result<Self, InferenceError> {
        if beta.is_finite() && beta > 0.0 {
            Ok(Self::Tempered { beta })
        } else {
            Err(InferenceError::Beta(beta))
        }
    }

    /// The tempering exponent, `None` for the authors' online rule.
    pub const fn beta(self) -> Option<f64> {
        match self {
            Self::Tempered { beta } => Some(beta),
            Self::AuthorsOnline => None,
        }
    }

    /// What one event with likelihood `probability` adds to a log weight.
    fn log_evidence(self, probability: f64) -> f64 {
        match self {
            // A zero probability counts as the smallest positive one, so that events
            // which contradict each other with certainty still leave a defined belief.
            Self::Tempered { beta } => beta * probability.max(f64::MIN_POSITIVE).ln(),
            Self::AuthorsOnline => probability,
        }
    }
}

impl fmt::Display for UpdateRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Tempered { beta } => write!(f, "tempered Bayes, beta = {beta}"),
            Self::AuthorsOnline => f.write_str("the authors' online rule, belief x exp(P)"),
        }
    }
}

impl UpdateRule {
    /// The rule its [`Display`](fmt::Display) form names (how sessions state it).
    pub fn from_label(label: &str) -> Option<Self> {
        if label == Self::AuthorsOnline.to_string() {
            return Some(Self::AuthorsOnline);
        }
        let beta = label.strip_prefix("tempered Bayes, beta = ")?.parse().ok()?;
        Some(Self::Tempered { beta })
    }
}

/// The ranking marked most probable: the one of the largest probability; of rankings
/// tied for it, `preferred` (the one an agent follows) if it is one, else the first, so
/// that a tie marks a ranking as a seeded tie-break does.
pub fn map_preferring(probabilities: &[f64; RANKING_COUNT], preferred: usize) -> usize {
    let largest = probabilities.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tied =
        |index: usize| probabilities.get(index).is_some_and(|&p| largest - p < TIE_TOLERANCE);
    if tied(preferred) { preferred } else { (0..RANKING_COUNT).find(|&i| tied(i)).unwrap_or(0) }
}

/// Inputs a belief cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InferenceError {
    #[error("beta must be finite and positive, got {0}")]
    Beta(f64),
    #[error(
        "a prior must have 6 finite, non-negative probabilities with a positive sum, got {0:?}"
    )]
    Prior([f64; RANKING_COUNT]),
    #[error("class probabilities [P(-5), P(-1), P(+6)] must lie in [0, 1] and sum to 1, got {0:?}")]
    ClassProbabilities([f64; 3]),
}

/// A posterior over [`RewardMapping::RANKINGS`], kept as log weights re-centred on
/// their maximum after each event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Belief {
    log_weights: [f64; RANKING_COUNT],
    rule: UpdateRule,
    events: usize,
}

impl Belief {
    /// A uniform prior.
    pub fn uniform(rule: UpdateRule) -> Self {
        Self { log_weights: [0.0; RANKING_COUNT], rule, events: 0 }
    }

    /// A prior of the given (not necessarily normalised) probabilities; a zero rules a
    /// ranking out for good.
    pub fn with_prior(
        prior: [f64; RANKING_COUNT],
        rule: UpdateRule,
    ) -> Result<Self, InferenceError> {
        let valid =
            prior.iter().all(|p| p.is_finite() && *p >= 0.0) && prior.iter().sum::<f64>() > 0.0;
        if !valid {
            return Err(InferenceError::Prior(prior));
        }
        let mut belief = Self { log_weights: prior.map(f64::ln), rule, events: 0 };
        belief.recentre();
        Ok(belief)
    }

    /// Takes one event of `kind` with the mapping's `[P(-5), P(-1), P(+6)]` into
    /// account, in O(6) whatever came before.
    pub fn update(
        &mut self,
        kind: ObjectKind,
        probabilities: [f64; 3],
    ) -> Result<(), InferenceError> {
        let in_range = probabilities.iter().all(|p| (0.0..=1.0).contains(p));
        if !in_range || (probabilities.iter().sum::<f64>() - 1.0).abs() > SUM_TOLERANCE {
            return Err(InferenceError::ClassProbabilities(probabilities));
        }
        for (log_weight, ranking) in self.log_weights.iter_mut().zip(RewardMapping::RANKINGS) {
            *log_weight += self.rule.log_evidence(probabilities[predicted_class(ranking, kind)]);
        }
        self.recentre();
        self.events += 1;
        Ok(())
    }

    /// The posterior probabilities, in the order of [`RewardMapping::RANKINGS`].
    pub fn probabilities(&self) -> [f64; RANKING_COUNT] {
        let weights = self.log_weights.map(f64::exp);
        let total: f64 = weights.iter().sum();
        weights.map(|w| w / total)
    }

    /// The index of the most probable ranking, ties broken uniformly with `rng`.
    pub fn map_ranking(&self, rng: &mut impl Rng) -> usize {
        // Re-centring keeps the largest log weight at 0.
        let tied: Vec<usize> =
            (0..RANKING_COUNT).filter(|&i| self.log_weights[i] >= -TIE_TOLERANCE).collect();
        tied[rng.random_range(0..tied.len())]
    }

    /// `-sum P(m) ln P(m)`, in nats (at most ln 6).
    pub fn entropy(&self) -> f64 {
        -self.probabilities().iter().filter(|p| **p > 0.0).map(|p| p * p.ln()).sum::<f64>()
    }

    /// `KL(target || belief)` in nats; infinite where the belief rules out a ranking the
    /// target gives weight.
    pub fn kl_from(&self, target: &[f64; RANKING_COUNT]) -> f64 {
        let ours = self.probabilities();
        target
            .iter()
            .zip(ours)
            .filter(|(t, _)| **t > 0.0)
            .map(|(t, q)| if q > 0.0 { t * (t / q).ln() } else { f64::INFINITY })
            .sum()
    }

    /// How many events the belief has taken.
    pub const fn events(&self) -> usize {
        self.events
    }

    pub const fn rule(&self) -> UpdateRule {
        self.rule
    }

    fn recentre(&mut self) {
        let largest = self.log_weights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        for log_weight in &mut self.log_weights {
            *log_weight -= largest;
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn rules_are_read_back_from_their_labels() {
        for rule in
            [UpdateRule::BAYES, UpdateRule::Tempered { beta: 0.5 }, UpdateRule::AuthorsOnline]
        {
            assert_eq!(UpdateRule::from_label(&rule.to_string()), Some(rule));
        }
        assert_eq!(UpdateRule::from_label("tempered Bayes, beta = x"), None);
    }

    #[test]
    fn a_tie_marks_the_preferred_ranking_if_it_is_tied_else_the_first() {
        let tied = [0.1, 0.3, 0.1, 0.3, 0.1, 0.1];
        assert_eq!(map_preferring(&tied, 3), 3);
        assert_eq!(map_preferring(&tied, 0), 1, "the preferred one is not tied");
        assert_eq!(map_preferring(&[0.5, 0.1, 0.1, 0.1, 0.1, 0.1], 4), 0, "no tie");
        assert_eq!(map_preferring(&[1.0 / 6.0; 6], 5), 5);
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn one_bayes_event_weights_rankings_by_their_predicted_class() {
        // A passenger pickup with P = [0.1, 0.3, 0.6]: rankings 0 and 1 predict +6
        // (0.6), 2 and 4 predict -1 (0.3), 3 and 5 predict -5 (0.1); normalised over
        // the sum 2 * (0.6 + 0.3 + 0.1) = 2.
        let mut belief = Belief::uniform(UpdateRule::BAYES);
        belief.update(ObjectKind::Passenger, [0.1, 0.3, 0.6]).unwrap();
        let expected = [0.3, 0.3, 0.15, 0.05, 0.15, 0.05];
        for (p, want) in belief.probabilities().iter().zip(expected) {
            assert!(close(*p, want), "{:?}", belief.probabilities());
        }
        assert_eq!(belief.events(), 1);
    }

    #[test]
    fn tempering_takes_the_beta_power_of_each_likelihood() {
        // beta = 0.5 on the event above: weights sqrt(0.6), sqrt(0.3), sqrt(0.1).
        let mut belief = Belief::uniform(UpdateRule::tempered(0.5).unwrap());
        belief.update(ObjectKind::Passenger, [0.1, 0.3, 0.6]).unwrap();
        let (a, b, c) = (0.6_f64.sqrt(), 0.3_f64.sqrt(), 0.1_f64.sqrt());
        let total = 2.0 * (a + b + c);
        assert!(close(belief.probabilities()[0], a / total));
        assert!(close(belief.probabilities()[2], b / total));
        assert!(close(belief.probabilities()[5], c / total));
    }

    #[test]
    fn authors_online_rule_multiplies_by_exp_of_the_probability() {
        let mut belief = Belief::uniform(UpdateRule::AuthorsOnline);
        belief.update(ObjectKind::Roadblock, [0.0, 0.0, 1.0]).unwrap();
        let p = belief.probabilities();
        // Rankings 2 and 3 give roadblock +6: their ratio to the others is exactly e.
        assert!(close(p[2] / p[0], std::f64::consts::E));
        assert!(close(p[3] / p[5], std::f64::consts::E));
        assert!(close(p[0], p[1]));
    }

    #[test]
    fn incremental_updates_equal_the_batch_posterior() {
        let events = [
            (ObjectKind::Passenger, [0.2, 0.2, 0.6]),
            (ObjectKind::ParkedCar, [0.7, 0.2, 0.1]),
            (ObjectKind::Roadblock, [0.3, 0.5, 0.2]),
            (ObjectKind::Passenger, [0.1, 0.1, 0.8]),
        ];
        let prior = [0.5, 0.1, 0.1, 0.1, 0.1, 0.1];
        let mut belief = Belief::with_prior(prior, UpdateRule::tempered(0.3).unwrap()).unwrap();
        for (kind, p) in events {
            belief.update(kind, p).unwrap();
        }
        let batch: Vec<f64> = RewardMapping::RANKINGS
            .iter()
            .zip(prior)
            .map(|(ranking, prior)| {
                events
                    .iter()
                    .map(|(kind, p)| p[predicted_class(*ranking, *kind)].powf(0.3))
                    .product::<f64>()
                    * prior
            })
            .collect();
        let total: f64 = batch.iter().sum();
        for (p, want) in belief.probabilities().iter().zip(&batch) {
            assert!(close(*p, want / total));
        }
    }

    #[test]
    fn certain_contradictions_leave_a_defined_belief() {
        let mut belief = Belief::uniform(UpdateRule::BAYES);
        belief.update(ObjectKind::Passenger, [0.0, 0.0, 1.0]).unwrap();
        belief.update(ObjectKind::Passenger, [1.0, 0.0, 0.0]).unwrap();
        let p = belief.probabilities();
        assert!(p.iter().all(|p| p.is_finite()));
        assert!(close(p.iter().sum(), 1.0));
        assert!(belief.entropy().is_finite());
    }

    #[test]
    fn entropy_of_uniform_and_of_an_even_split() {
        assert!(close(Belief::uniform(UpdateRule::BAYES).entropy(), 6_f64.ln()));
        let split = Belief::with_prior([1.0, 1.0, 0.0, 0.0, 0.0, 0.0], UpdateRule::BAYES).unwrap();
        assert!(close(split.entropy(), 2_f64.ln()));
    }

    #[test]
    fn map_breaks_ties_with_the_seeded_rng_only_among_the_tied() {
        let belief = Belief::with_prior([1.0, 1.0, 0.5, 0.0, 0.0, 0.0], UpdateRule::BAYES).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let picks: Vec<usize> = (0..64).map(|_| belief.map_ranking(&mut rng)).collect();
        assert!(picks.iter().all(|&i| i < 2));
        assert!(picks.contains(&0) && picks.contains(&1));
        let mut again = ChaCha8Rng::seed_from_u64(7);
        assert_eq!(picks, (0..64).map(|_| belief.map_ranking(&mut again)).collect::<Vec<_>>());
    }

    #[test]
    fn kl_from_itself_is_zero_and_from_a_ruled_out_ranking_infinite() {
        let belief = Belief::with_prior([2.0, 1.0, 1.0, 0.0, 0.0, 0.0], UpdateRule::BAYES).unwrap();
        assert!(close(belief.kl_from(&belief.probabilities()), 0.0));
        assert!(belief.kl_from(&[1.0 / 6.0; 6]).is_infinite());
        // KL([.5,.5,0..] || [.5,.25,.25,0..]) = 0.5 ln 2 by hand.
        assert!(close(belief.kl_from(&[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]), 0.5 * 2_f64.ln()));
    }

    #[test]
    fn bad_inputs_are_refused_and_change_nothing() {
        let mut belief = Belief::uniform(UpdateRule::BAYES);
        for bad in [[0.5, 0.5, 0.5], [f64::NAN, 0.5, 0.5], [-0.1, 0.6, 0.5]] {
            let refused = belief.update(ObjectKind::Passenger, bad);
            assert!(matches!(refused, Err(InferenceError::ClassProbabilities(_))), "{refused:?}");
        }
        assert_eq!(belief, Belief::uniform(UpdateRule::BAYES));
        assert!(Belief::with_prior([0.0; 6], UpdateRule::BAYES).is_err());
        assert!(
            Belief::with_prior([1.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0], UpdateRule::BAYES)
                .is_err()
        );
        assert!(UpdateRule::tempered(0.0).is_err());
        assert!(UpdateRule::tempered(f64::NAN).is_err());
    }

    fn event() -> impl Strategy<Value = (ObjectKind, [f64; 3])> {
        (0..3_usize, 0.001..1.0_f64, 0.001..1.0_f64, 0.001..1.0_f64).prop_map(|(kind, a, b, c)| {
            let total = a + b + c;
            (ObjectKind::ALL[kind], [a / total, b / total, c / total])
        })
    }

    proptest! {
        #[test]
        fn the_posterior_is_a_distribution_whatever_the_event_order(
            events in proptest::collection::vec(event(), 0..40),
            beta in 0.01..2.0_f64,
        ) {
            let rule = UpdateRule::tempered(beta).unwrap();
            let mut forward = Belief::uniform(rule);
            let mut backward = Belief::uniform(rule);
            for (kind, p) in &events {
                forward.update(*kind, *p).unwrap();
            }
            for (kind, p) in events.iter().rev() {
                backward.update(*kind, *p).unwrap();
            }
            let (f, b) = (forward.probabilities(), backward.probabilities());
            prop_assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            for (x, y) in f.iter().zip(b) {
                prop_assert!((x - y).abs() < 1e-9);
            }
            prop_assert!(forward.entropy() <= 6_f64.ln() + 1e-12);
        }
    }

    #[test]
    fn rules_state_themselves() {
        assert_eq!(UpdateRule::AUTHORS_OFFLINE.to_string(), "tempered Bayes, beta = 0.01");
        assert_eq!(UpdateRule::AUTHORS_OFFLINE.beta(), Some(0.01));
        assert_eq!(UpdateRule::AuthorsOnline.beta(), None);
    }
}
