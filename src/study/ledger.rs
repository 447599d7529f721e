//! The participant's running payout: the stake, minus each episode's lease, plus what
//! the vehicle earned (the practice episode does not count).

use serde::Serialize;

use super::protocol::Payout;

/// One settled episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    pub episode: usize,
    pub vehicle: String,
    /// The episode's return in reward points.
    pub points: i64,
    /// Dollars after the lease.
    pub net: f64,
    /// The balance after this episode.
    pub balance: f64,
}

/// The balance and how it got there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ledger {
    pub payout: Payout,
    pub entries: Vec<Entry>,
}

impl Ledger {
    pub fn new(payout: Payout) -> Self {
        Self { payout, entries: Vec::new() }
    }

    pub fn balance(&self) -> f64 {
        self.entries.last().map_or(self.payout.starting_stake, |e| e.balance)
    }

    /// Settles an observed episode: pays the lease and credits the earnings.
    pub fn settle(&mut self, vehicle: &str, points: i64) -> &Entry {
        let net = points as f64 * self.payout.dollars_per_point - self.payout.lease_cost;
        let balance = self.balance() + net;
        let episode = self.entries.len() + 1;
        self.entries.push(Entry { episode, vehicle: vehicle.to_owned(), points, net, balance });
        &self.entries[self.entries.len() - 1]
    }
}

/// An amount of money as the participant reads it: `$12.00`, `-$3.00`.
pub fn dollars(amount: f64) -> String {
    let sign = if amount < 0.0 { "-" } else { "" };
    format!("{sign}${:.2}", amount.abs())
}

/// A change of money, always signed: `+$18.00`, `-$4.00`.
pub fn signed_dollars(amount: f64) -> String {
    let sign = if amount < 0.0 { '-' } else { '+' };
    format!("{sign}${:.2}", amount.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn money_puts_the_sign_before_the_dollar() {
        assert_eq!(dollars(12.0), "$12.00");
        assert_eq!(dollars(-3.0), "-$3.00");
        assert_eq!(signed_dollars(-2.0), "-$2.00");
        assert_eq!(signed_dollars(18.0), "+$18.00");
    }

    #[test]
    fn the_papers_stake_and_lease() {
        let mut ledger = Ledger::new(Payout::PAPER);
        assert!((ledger.balance() - 12.0).abs() < 1e-12);
        // Episodes 2, 37 and 41 of the study returned -3, -13 and +22.
        for points in [-3, -13, 22] {
            ledger.settle("yellow bus", points);
        }
        let nets: Vec<f64> = ledger.entries.iter().map(|e| e.net).collect();
        assert_eq!(nets, [-7.0, -17.0, 18.0]);
        assert!((ledger.balance() - 6.0).abs() < 1e-12);
    }
}
