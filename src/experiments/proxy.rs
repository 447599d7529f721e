//! The human-proxy test (Sec. 5): persons who watched masked replays ranked the three
//! objects; each answer is scored by Kendall's tau against the truth.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::ranking::mean;
use crate::inference::{TRUE_RANKING, ranking_tau};
use crate::robotaxi::ObjectKind;
use crate::robotaxi::planner::RewardMapping;
use crate::session::format::{MaskColour, ProxyAnswer};

/// One proxy's answers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProxyScore {
    pub proxy: String,
    /// Tau of each answer, in the order read.
    pub taus: Vec<f64>,
    pub mean_tau: f64,
}

/// The outcome of [`score_proxies`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProxyOutcome {
    pub proxies: Vec<ProxyScore>,
    /// Mean over proxies of their mean tau (the paper: 6 proxies, 0.209).
    pub mean_tau: f64,
    pub answers: usize,
}

/// The reward ranking an answer states: its first object +6, second -1, third -5.
pub fn answer_ranking(answer: &ProxyAnswer) -> RewardMapping {
    let mut values = [0; 3];
    for (kind, value) in answer.ranking.iter().zip([6, -1, -5]) {
        values[kind.index()] = value;
    }
    RewardMapping::new(values[0], values[1], values[2])
}

/// Scores every answer and averages per proxy (proxies in name order).
pub fn score_proxies<'a>(answers: impl IntoIterator<Item = &'a ProxyAnswer>) -> ProxyOutcome {
    let mut by_proxy: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut count = 0;
    for answer in answers {
        by_proxy.entry(&answer.proxy).or_default().push(answer_tau(answer));
        count += 1;
    }
    let proxies: Vec<ProxyScore> = by_proxy
        .into_iter()
        .map(|(proxy, taus)| ProxyScore { proxy: proxy.to_owned(), mean_tau: mean(&taus), taus })
        .collect();
    let means: Vec<f64> = proxies.iter().map(|p| p.mean_tau).collect();
    ProxyOutcome { mean_tau: mean(&means), proxies, answers: count }
}

/// Which anonymous colour shows which object type in one proxy test: drawn once per
/// test and stored with the answer, so no colour means the same object twice running.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Masking {
    /// By [`ObjectKind::index`].
    colours: [MaskColour; 3],
}

impl Masking {
    /// The masking drawn from `seed`.
    pub fn seeded(seed: u64) -> Self {
        let mut colours = MaskColour::ALL;
        colours.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        Self { colours }
    }

    pub fn colour(self, kind: ObjectKind) -> MaskColour {
        self.colours[kind.index()]
    }

    /// The object type shown in `colour`.
    pub fn kind(self, colour: MaskColour) -> ObjectKind {
        let index = self.colours.iter().position(|&c| c == colour).unwrap_or_default();
        ObjectKind::ALL[index]
    }

    /// The answer of a proxy who ranked the colours `ranked`, most rewarding first.
    pub fn answer(self, proxy: &str, ranked: [MaskColour; 3]) -> ProxyAnswer {
        ProxyAnswer {
            proxy: proxy.to_owned(),
            ranking: ranked.map(|colour| self.kind(colour)),
            unix_ms: None,
            colours: Some(self.colours),
        }
    }
}

/// Kendall's tau of an answer's ranking against the truth.
pub fn answer_tau(answer: &ProxyAnswer) -> f64 {
    ranking_tau(answer_ranking(answer), RewardMapping::RANKINGS[TRUE_RANKING])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::field::ObjectKind::{ParkedCar, Passenger, Roadblock};

    fn answer(proxy: &str, ranking: [crate::robotaxi::field::ObjectKind; 3]) -> ProxyAnswer {
        ProxyAnswer { proxy: proxy.to_owned(), ranking, unix_ms: None, colours: None }
    }

    #[test]
    fn answers_are_scored_per_proxy() {
        let answers = [
            answer("ann", [Passenger, Roadblock, ParkedCar]),
            answer("ann", [Passenger, ParkedCar, Roadblock]),
            answer("bob", [ParkedCar, Roadblock, Passenger]),
        ];
        assert_eq!(answer_ranking(&answers[1]), RewardMapping::new(6, -5, -1));
        let outcome = score_proxies(&answers);
        assert_eq!(outcome.answers, 3);
        // ann: 1 and 1/3 -> 2/3; bob: reversed, -1; mean over proxies -1/6.
        assert_eq!(outcome.proxies[0].proxy, "ann");
        assert!((outcome.proxies[0].mean_tau - 2.0 / 3.0).abs() < 1e-12);
        assert!((outcome.proxies[1].mean_tau + 1.0).abs() < 1e-12);
        assert!((outcome.mean_tau + 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_masking_is_a_permutation_and_answers_in_colours_name_the_objects() {
        let mut seen = Vec::new();
        for seed in 0..40 {
            let masking = Masking::seeded(seed);
            let colours = ObjectKind::ALL.map(|kind| masking.colour(kind));
            assert!(MaskColour::ALL.iter().all(|c| colours.contains(c)), "{colours:?}");
            assert!(ObjectKind::ALL.iter().all(|&k| masking.kind(masking.colour(k)) == k));
            if !seen.contains(&colours) {
                seen.push(colours);
            }
            let truth = [Passenger, Roadblock, ParkedCar].map(|k| masking.colour(k));
            let answer = masking.answer("ann", truth);
            assert_eq!(answer.ranking, [Passenger, Roadblock, ParkedCar]);
            assert_eq!(answer.colours, Some(colours));
            assert!((answer_tau(&answer) - 1.0).abs() < 1e-12);
        }
        assert_eq!(seen.len(), 6, "every assignment of colours is drawn");
        assert_eq!(Masking::seeded(3), Masking::seeded(3));
    }
}
