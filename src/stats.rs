//! The significance tests of the paper's experiments (spec: INFERENCE.md, statistics):
//! the one-sided Wilcoxon signed-rank test, the exact binomial sign test and Kendall's
//! tau-b with its independence test (`wilcoxon`, `sign`, `kendall`). Distributions come
//! from statrs.

mod kendall;
mod sign;
mod wilcoxon;

pub use kendall::{KendallTest, kendall_tau_b};
pub use sign::sign_test_greater;
pub use wilcoxon::{WilcoxonMethod, WilcoxonTest, wilcoxon_greater};

/// Samples a test cannot be computed on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    #[error("value {index} is not a finite number ({value})")]
    NotFinite { index: usize, value: f64 },
    #[error("the Wilcoxon test needs at least one non-zero difference, got {0} values")]
    NoNonZeroDifference(usize),
    #[error("the two orderings have different lengths ({0} and {1})")]
    LengthMismatch(usize, usize),
    #[error("Kendall's tau needs at least 2 items, neither ordering all tied; got {0} items")]
    DegenerateOrdering(usize),
    #[error("the sign test has {successes} successes out of only {trials} trials")]
    Successes { successes: u64, trials: u64 },
}

fn check_finite(values: &[f64]) -> Result<(), StatsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NotFinite { index, value: values[index] }),
        None => Ok(()),
    }
}

/// Ranks starting at 1, ties given the mean of the ranks they span, and the sizes of
/// the tied groups (of more than one value).
#[expect(clippy::float_cmp, reason = "ties are exactly equal values")]
fn mid_ranks(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        let rank = (start + end + 1) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        if end - start > 1 {
            ties.push(end - start);
        }
        start = end;
    }
    (ranks, ties)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mid_ranks_average_ties() {
        let (ranks, ties) = mid_ranks(&[3.0, 1.0, 3.0, 2.0, 3.0]);
        assert_eq!(ranks, vec![4.0, 1.0, 4.0, 2.0, 4.0]);
        assert_eq!(ties, vec![3]);
    }

    #[test]
    fn non_finite_values_are_named_by_index() {
        let error = check_finite(&[1.0, f64::NAN]).unwrap_err();
        assert!(matches!(error, StatsError::NotFinite { index: 1, .. }), "{error}");
        assert_eq!(check_finite(&[1.0, -2.0]), Ok(()));
    }
}
