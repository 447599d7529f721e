//! Kendall's tau-b between two orderings, with its test of independence.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

use super::{StatsError, check_finite, mid_ranks};

/// The largest untied sample the exact null distribution is used for.
const EXACT_LIMIT: usize = 33;

/// The outcome of [`kendall_tau_b`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KendallTest {
    /// `(C - D) / sqrt((n0 - n1)(n0 - n2))`: concordant minus discordant pairs over the
    /// geometric mean of the pairs untied in each ordering.
    pub tau: f64,
    /// Two-sided p-value of independence.
    pub p_two_sided: f64,
    /// One-sided p-value against a positive association.
    pub p_greater: f64,
    /// Whether the p-values come from the exact permutation distribution (no ties, at
    /// most 33 items) rather than the normal approximation with tie corrections.
    pub exact: bool,
}

/// Kendall's tau-b between `x` and `y` (paired values), as `scipy.stats.kendalltau`.
pub fn kendall_tau_b(x: &[f64], y: &[f64]) -> Result<KendallTest, StatsError> {
    if x.len() != y.len() {
        return Err(StatsError::LengthMismatch(x.len(), y.len()));
    }
    check_finite(x)?;
    check_finite(y)?;
    let n = x.len();
    let pairs = n * n.saturating_sub(1) / 2;
    let (_, x_ties) = mid_ranks(x);
    let (_, y_ties) = mid_ranks(y);
    let tied_pairs = |ties: &[usize]| ties.iter().map(|&t| t * (t - 1) / 2).sum::<usize>();
    let (x_tied, y_tied) = (tied_pairs(&x_ties), tied_pairs(&y_ties));
    if n < 2 || x_tied == pairs || y_tied == pairs {
        return Err(StatsError::DegenerateOrdering(n));
    }
    let score = concordance(x, y);
    let tau = score / (((pairs - x_tied) * (pairs - y_tied)) as f64).sqrt();
    let pairs = pairs as f64;
    if x_ties.is_empty() && y_ties.is_empty() && n <= EXACT_LIMIT {
        let discordant = ((pairs - score) / 2.0).round() as usize;
        let concordant = pairs as usize - discordant;
        let tail = inversion_cdf(n);
        let at_most = |k: usize| tail[k.min(tail.len() - 1)];
        let p_two_sided = (2.0 * at_most(discordant.min(concordant))).min(1.0);
        return Ok(KendallTest { tau, p_two_sided, p_greater: at_most(discordant), exact: true });
    }
    let z = score / score_variance(n, &x_ties, &y_ties).sqrt();
    let normal = Normal::standard();
    Ok(KendallTest {
        tau,
        p_two_sided: 2.0 * normal.sf(z.abs()),
        p_greater: normal.sf(z),
        exact: false,
    })
}

/// Concordant minus discordant pairs; pairs tied in either ordering count as neither.
fn concordance(x: &[f64], y: &[f64]) -> f64 {
    let mut score = 0.0;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            score += sign(x[i] - x[j]) * sign(y[i] - y[j]);
        }
    }
    score
}

fn sign(value: f64) -> f64 {
    if value == 0.0 { 0.0 } else { value.signum() }
}

/// P(a random permutation of n items has at most k inversions), for k = 0..=n(n-1)/2:
/// the cumulative Mahonian distribution, built one item at a time.
fn inversion_cdf(n: usize) -> Vec<f64> {
    let mut probabilities = vec![1.0];
    for items in 2..=n {
        let mut next = vec![0.0; probabilities.len() + items - 1];
        for (k, p) in probabilities.iter().enumerate() {
            for slot in &mut next[k..k + items] {
                *slot += p / items as f64;
            }
        }
        probabilities = next;
    }
    probabilities
        .iter()
        .scan(0.0, |sum, p| {
            *sum += p;
            Some(*sum)
        })
        .collect()
}

/// The null variance of C - D with ties in both orderings (Kendall 1970, eq. 4.4).
fn score_variance(n: usize, x_ties: &[usize], y_ties: &[usize]) -> f64 {
    let sum = |ties: &[usize], f: fn(f64) -> f64| ties.iter().map(|&t| f(t as f64)).sum::<f64>();
    let size = n as f64;
    let m = size * (size - 1.0);
    let (x0, y0) =
        (sum(x_ties, |t| t * (t - 1.0) * (t - 2.0)), sum(y_ties, |t| t * (t - 1.0) * (t - 2.0)));
    let (x1, y1) = (
        sum(x_ties, |t| t * (t - 1.0) * (2.0 * t + 5.0)),
        sum(y_ties, |t| t * (t - 1.0) * (2.0 * t + 5.0)),
    );
    let (x_tied, y_tied) =
        (sum(x_ties, |t| t * (t - 1.0) / 2.0), sum(y_ties, |t| t * (t - 1.0) / 2.0));
    let triple = if n > 2 { x0 * y0 / (9.0 * m * (size - 2.0)) } else { 0.0 };
    (m * (2.0 * size + 5.0) - x1 - y1) / 18.0 + 2.0 * x_tied * y_tied / m + triple
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tolerance: f64) -> bool {
        (a - b).abs() < tolerance
    }

    #[test]
    fn exact_n8_three_swaps_by_the_mahonian_numbers() {
        // Three adjacent swaps: 3 inversions, tau = (28 - 6)/28 = 11/14. Permutations of
        // 8 with 0..3 inversions (OEIS A008302): 1, 7, 27, 76, so P(inv <= 3) =
        // 111/40320; two-sided 222/40320. scipy.stats.kendalltau agrees (0.785714,
        // p 0.005505952380952381; alternative="greater" 0.0027529761904761907).
        let x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        let y = [2.0, 1.0, 3.0, 4.0, 6.0, 5.0, 8.0, 7.0];
        let test = kendall_tau_b(&x, &y).unwrap();
        assert!(test.exact);
        assert!(close(test.tau, 11.0 / 14.0, 1e-12));
        assert!(close(test.p_greater, 111.0 / 40320.0, 1e-12));
        assert!(close(test.p_two_sided, 222.0 / 40320.0, 1e-12));
    }

    #[test]
    fn small_samples_by_hand() {
        // n = 4 in order: only the identity of 24 permutations, two-sided 2/24.
        let test = kendall_tau_b(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!(close(test.tau, 1.0, 1e-12));
        assert!(close(test.p_two_sided, 1.0 / 12.0, 1e-12));
        // n = 3, one inversion: tau 1/3, P(inv <= 1) = 3/6, two-sided capped at 1.
        let three = kendall_tau_b(&[1.0, 2.0, 3.0], &[1.0, 3.0, 2.0]).unwrap();
        assert!(close(three.tau, 1.0 / 3.0, 1e-12));
        assert!(close(three.p_two_sided, 1.0, 1e-12));
        assert!(close(three.p_greater, 0.5, 1e-12));
        // A reversed pair: tau -1, P(S >= -1) = 1.
        let pair = kendall_tau_b(&[1.0, 2.0], &[2.0, 1.0]).unwrap();
        assert!(close(pair.tau, -1.0, 1e-12));
        assert!(close(pair.p_greater, 1.0, 1e-12));
    }

    #[test]
    fn ties_use_tau_b_and_the_tie_corrected_normal_approximation() {
        // scipy 1.17.1: stats.kendalltau([1,2,2,3,4,5,5,6], [1,3,2,2,5,4,6,6]) ->
        // tau 0.7692307692307694, p 0.010747577580460075 (greater: 0.005373788790230038).
        // By hand: 28 pairs, 2 tied in x, 2 in y, none in both; C - D = 20, so tau-b =
        // 20 / sqrt(26 * 26) = 10/13.
        let x = [1.0, 2.0, 2.0, 3.0, 4.0, 5.0, 5.0, 6.0];
        let y = [1.0, 3.0, 2.0, 2.0, 5.0, 4.0, 6.0, 6.0];
        let test = kendall_tau_b(&x, &y).unwrap();
        assert!(!test.exact);
        assert!(close(test.tau, 10.0 / 13.0, 1e-12));
        assert!(close(test.p_two_sided, 0.010_747_577_580_460_075, 1e-10));
        assert!(close(test.p_greater, 0.005_373_788_790_230_038, 1e-10));
    }

    #[test]
    fn degenerate_inputs_are_refused() {
        assert_eq!(kendall_tau_b(&[1.0], &[1.0]), Err(StatsError::DegenerateOrdering(1)));
        assert_eq!(kendall_tau_b(&[1.0, 1.0], &[1.0, 2.0]), Err(StatsError::DegenerateOrdering(2)));
        assert_eq!(kendall_tau_b(&[1.0, 2.0], &[1.0]), Err(StatsError::LengthMismatch(2, 1)));
    }

    #[test]
    fn inversion_distribution_sums_to_one() {
        let cdf = inversion_cdf(6);
        assert_eq!(cdf.len(), 16);
        assert!(close(*cdf.last().unwrap(), 1.0, 1e-12));
        // Permutations of 4 with at most 1 inversion: 1 + 3 of 24.
        assert!(close(inversion_cdf(4)[1], 4.0 / 24.0, 1e-12));
    }
}
