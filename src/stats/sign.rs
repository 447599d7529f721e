//! The exact binomial sign test.

use statrs::distribution::{Binomial, DiscreteCDF};

use super::StatsError;

/// One-sided exact binomial test with p0 = 0.5: P(X >= successes) for X ~ Bin(trials,
/// 1/2), e.g. how likely at least 9 of 10 online trials beat random by chance.
pub fn sign_test_greater(successes: u64, trials: u64) -> Result<f64, StatsError> {
    if successes > trials {
        return Err(StatsError::Successes { successes, trials });
    }
    if successes == 0 {
        return Ok(1.0);
    }
    let binomial =
        Binomial::new(0.5, trials).map_err(|_| StatsError::Successes { successes, trials })?;
    Ok(binomial.sf(successes - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_online_counts() {
        // By hand: P(X >= 9) = (C(10,9) + C(10,10)) / 2^10 = 11/1024 = 0.0107;
        // P(X >= 8) = (45 + 10 + 1) / 1024 = 0.0547 (INFERENCE.md, H2; the paper's
        // 0.0134 is neither). scipy.stats.binom.sf(8, 10, 0.5) = 0.0107421875.
        assert!((sign_test_greater(9, 10).unwrap() - 11.0 / 1024.0).abs() < 1e-12);
        assert!((sign_test_greater(8, 10).unwrap() - 56.0 / 1024.0).abs() < 1e-12);
    }

    #[test]
    fn small_and_edge_counts() {
        assert!((sign_test_greater(3, 3).unwrap() - 0.125).abs() < 1e-12);
        assert!((sign_test_greater(0, 4).unwrap() - 1.0).abs() < 1e-12);
        assert!((sign_test_greater(1, 1).unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(sign_test_greater(5, 4), Err(StatsError::Successes { successes: 5, trials: 4 }));
    }
}
