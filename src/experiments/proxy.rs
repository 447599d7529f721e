//! The human-proxy test (Sec. 5): persons who watched masked replays ranked the three
//! objects; each answer is scored by Kendall's tau against the truth.

use std::collections::BTreeMap;

use serde::Serialize;

use super::ranking::mean;
use crate::inference::{TRUE_RANKING, ranking_tau};
use crate::robotaxi::planner::RewardMapping;
use crate::session::format::ProxyAnswer;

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
    let truth = RewardMapping::RANKINGS[TRUE_RANKING];
    let mut by_proxy: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut count = 0;
    for answer in answers {
        by_proxy.entry(&answer.proxy).or_default().push(ranking_tau(answer_ranking(answer), truth));
        count += 1;
    }
    let proxies: Vec<ProxyScore> = by_proxy
        .into_iter()
        .map(|(proxy, taus)| ProxyScore { proxy: proxy.to_owned(), mean_tau: mean(&taus), taus })
        .collect();
    let means: Vec<f64> = proxies.iter().map(|p| p.mean_tau).collect();
    ProxyOutcome { mean_tau: mean(&means), proxies, answers: count }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robotaxi::field::ObjectKind::{ParkedCar, Passenger, Roadblock};

    fn answer(proxy: &str, ranking: [crate::robotaxi::field::ObjectKind; 3]) -> ProxyAnswer {
        ProxyAnswer { proxy: proxy.to_owned(), ranking, unix_ms: None }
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
}
