//! The one-sided Wilcoxon signed-rank test that a sample's median is above 0.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

use super::{StatsError, check_finite, mid_ranks};

/// The largest sample the exact null distribution is used for (without ties or zeros).
const EXACT_LIMIT: usize = 25;

/// How the p-value was computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum WilcoxonMethod {
    /// The exact distribution of the statistic over all 2^n sign assignments.
    Exact,
    /// The normal approximation, with Pratt's treatment of zeros (Cureton's correction
    /// of mean and variance) and the tie correction of the variance, no continuity
    /// correction; `z` is the standardised statistic.
    Normal { z: f64 },
}

/// The outcome of [`wilcoxon_greater`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WilcoxonTest {
    /// The sum of the ranks of |d| over the positive differences.
    pub statistic: f64,
    /// The one-sided p-value, P(statistic at least this large | median 0).
    pub p: f64,
    /// How many differences were exactly zero.
    pub zeros: usize,
    pub method: WilcoxonMethod,
}

/// Tests whether `differences` tend to be above 0: exact for at most 25 values without
/// zeros or ties, otherwise the normal approximation (as `scipy.stats.wilcoxon(d,
/// alternative="greater", zero_method="pratt")`, whose choice of method differs).
pub fn wilcoxon_greater(differences: &[f64]) -> Result<WilcoxonTest, StatsError> {
    check_finite(differences)?;
    let zeros = differences.iter().filter(|d| **d == 0.0).count();
    if zeros == differences.len() {
        return Err(StatsError::NoNonZeroDifference(differences.len()));
    }
    let magnitudes: Vec<f64> = differences.iter().map(|d| d.abs()).collect();
    let (ranks, _) = mid_ranks(&magnitudes);
    let statistic: f64 =
        differences.iter().zip(&ranks).filter(|(d, _)| **d > 0.0).map(|(_, r)| r).sum();
    let non_zero_ranks: Vec<f64> =
        differences.iter().zip(&ranks).filter(|(d, _)| **d != 0.0).map(|(_, r)| *r).collect();
    let (_, ties) = mid_ranks(&non_zero_ranks);
    if zeros == 0 && ties.is_empty() && differences.len() <= EXACT_LIMIT {
        let p = exact_upper_tail(differences.len(), statistic.round() as usize);
        return Ok(WilcoxonTest { statistic, p, zeros, method: WilcoxonMethod::Exact });
    }
    let z = standardised(statistic, differences.len(), zeros, &ties);
    let p = Normal::standard().sf(z);
    Ok(WilcoxonTest { statistic, p, zeros, method: WilcoxonMethod::Normal { z } })
}

/// P(W+ >= statistic) for n untied non-zero values: the share of the 2^n sign
/// assignments whose positive ranks sum to at least `statistic`.
fn exact_upper_tail(n: usize, statistic: usize) -> f64 {
    let largest = n * (n + 1) / 2;
    // ways[s] = how many subsets of the ranks 1..=k sum to s (exact in f64 up to 2^53).
    let mut ways = vec![0.0_f64; largest + 1];
    ways[0] = 1.0;
    for rank in 1..=n {
        for sum in (rank..=largest).rev() {
            ways[sum] += ways[sum - rank];
        }
    }
    let at_least: f64 = ways.iter().skip(statistic).sum();
    at_least / 2_f64.powi(n as i32)
}

fn standardised(statistic: f64, n: usize, zeros: usize, ties: &[usize]) -> f64 {
    let cube_sum = |k: usize| (k * (k + 1) * (2 * k + 1)) as f64;
    let mean = (n * (n + 1)) as f64 / 4.0 - (zeros * (zeros + 1)) as f64 / 4.0;
    let tie_correction: f64 = ties.iter().map(|&t| (t * t * t - t) as f64).sum::<f64>() / 2.0;
    let variance = (cube_sum(n) - cube_sum(zeros) - tie_correction) / 24.0;
    (statistic - mean) / variance.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tolerance: f64) -> bool {
        (a - b).abs() < tolerance
    }

    #[test]
    fn exact_n5_by_hand() {
        // |d| ranks 1..5 for 0.5, 1.5, 2.5, 3.5, 4.5; positive ranks 2 + 3 + 4 = 9.
        // Subsets of {1..5} summing to <= 6 (by symmetry, as many as to >= 9): sums
        // 0,1,2: 1 each; 3, 4: 2 each; 5, 6: 3 each: 13 of 32 -> 0.40625.
        // scipy.stats.wilcoxon([1.5,-0.5,2.5,3.5,-4.5], alternative="greater",
        // method="exact") gives statistic 9, p 0.40625 as well.
        let test = wilcoxon_greater(&[1.5, -0.5, 2.5, 3.5, -4.5]).unwrap();
        assert_eq!(test.method, WilcoxonMethod::Exact);
        assert!(close(test.statistic, 9.0, 1e-12));
        assert!(close(test.p, 13.0 / 32.0, 1e-12));
    }

    #[test]
    fn exact_n4_all_positive_is_one_in_sixteen() {
        // Only the all-positive assignment reaches W+ = 10: 1/2^4.
        let test = wilcoxon_greater(&[0.2, 0.4, 0.6, 0.8]).unwrap();
        assert!(close(test.p, 1.0 / 16.0, 1e-12));
        let single = wilcoxon_greater(&[-3.0]).unwrap();
        assert!(close(single.p, 1.0, 1e-12));
    }

    #[test]
    fn exact_n8_matches_the_published_table() {
        // Null distribution of W+ for n = 8 (256 sign assignments; subsets of {1..8}
        // summing to s: 1, 1, 1, 2, 2, 3, 4 for s = 0..6), as tabulated in the usual
        // critical-value tables (n = 8: P(T <= 3) = 0.0195, P(T <= 6) = 0.0547).
        // Negatives at ranks 2 and 4: W+ = 36 - 6 = 30, p = P(W+ <= 6) = 14/256.
        let test = wilcoxon_greater(&[1.0, 2.0, -3.0, 4.0, 5.0, 6.0, 7.0, -1.5]).unwrap();
        assert!(close(test.statistic, 30.0, 1e-12));
        assert!(close(test.p, 14.0 / 256.0, 1e-12));
        // A negative at rank 4: W+ = 32, p = P(W+ <= 4) = 7/256 (scipy exact: 0.02734375).
        let top = wilcoxon_greater(&[1.0, 2.0, 3.0, -4.0, 5.0, 6.0, 7.0, 8.0]).unwrap();
        assert!(close(top.statistic, 32.0, 1e-12));
        assert!(close(top.p, 7.0 / 256.0, 1e-12));
    }

    #[test]
    fn ties_use_the_normal_approximation_by_hand() {
        // [1, 1, -1]: all |d| tied at rank 2, W+ = 4; mean 3*4/4 = 3; variance
        // 3*4*7/24 - (27 - 3)/48 = 3; z = 1/sqrt(3); p = 1 - Phi(0.57735) = 0.281851.
        let test = wilcoxon_greater(&[1.0, 1.0, -1.0]).unwrap();
        let WilcoxonMethod::Normal { z } = test.method else { panic!("{test:?}") };
        assert!(close(z, 1.0 / 3_f64.sqrt(), 1e-12));
        assert!(close(test.p, 0.281_851, 1e-6));
    }

    #[test]
    fn zeros_and_ties_match_scipy_pratt() {
        // (statrs' normal tail agrees with scipy's to about 1e-11 here.)
        // scipy 1.17.1: stats.wilcoxon(x, alternative="greater", method="approx",
        // zero_method="pratt") -> statistic 59.0, p 0.04240355779777137.
        let third = 1.0 / 3.0;
        let x = [third, third, 1.0, -third, 0.0, 1.0, third, 0.0, -1.0, third, 1.0, third];
        let test = wilcoxon_greater(&x).unwrap();
        assert_eq!(test.zeros, 2);
        assert!(close(test.statistic, 59.0, 1e-12));
        assert!(close(test.p, 0.042_403_557_797_771_37, 1e-10), "{test:?}");
    }

    #[test]
    fn large_untied_samples_use_the_normal_approximation() {
        // scipy 1.17.1: stats.wilcoxon(y, alternative="greater", method="approx") ->
        // statistic 314.0, p 0.04683779826596526 (30 values, no ties or zeros).
        let y = [
            2.341, -2.256, 0.718, -0.268, -0.153, 0.084, -1.72, 0.068, -0.565, 3.623, 0.526,
            -0.053, 0.019, -0.368, -0.755, -0.091, 0.782, 0.061, 1.258, 0.1, 0.324, 1.846, 0.845,
            -0.205, 0.117, 0.841, 2.235, 0.03, 0.056, 1.302,
        ];
        let test = wilcoxon_greater(&y).unwrap();
        assert!(matches!(test.method, WilcoxonMethod::Normal { .. }));
        assert!(close(test.statistic, 314.0, 1e-12));
        assert!(close(test.p, 0.046_837_798_265_965_26, 1e-10), "{test:?}");
    }

    #[test]
    fn all_zero_or_non_finite_samples_are_refused() {
        assert_eq!(wilcoxon_greater(&[0.0, 0.0]), Err(StatsError::NoNonZeroDifference(2)));
        assert_eq!(wilcoxon_greater(&[]), Err(StatsError::NoNonZeroDifference(0)));
        assert!(matches!(
            wilcoxon_greater(&[1.0, f64::INFINITY]),
            Err(StatsError::NotFinite { index: 1, .. })
        ));
    }
}
