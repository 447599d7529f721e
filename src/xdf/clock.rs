//! Clock offsets applied to a stream's time stamps as pyxdf's `load_xdf` applies them
//! (`synchronize_clocks=True`): a robust straight line through the stream's
//! `(collection time, offset)` pairs, fitted with the Huber loss by ADMM (pyxdf's
//! `_robust_fit`: 1000 iterations, rho 1, values scaled by the winsor threshold of
//! 0.1 ms), then each stamp `t` becomes `t + a + b t`. One pair gives `a` alone; no pairs
//! leave the stamps as they are. pyxdf's detection of clock resets (a source computer
//! restarted mid-recording) is not done: the fit spans the whole recording.

/// pyxdf's `winsor_threshold`: offsets within this of the line count fully.
pub const WINSOR_S: f64 = 0.0001;
const ITERATIONS: usize = 1000;

/// `(a, b)` of the correction `t + a + b t` for `offsets` (collection time, value).
pub fn fit(offsets: &[(f64, f64)]) -> (f64, f64) {
    match offsets {
        [] => (0.0, 0.0),
        [(_, value)] => (*value, 0.0),
        _ => robust_line(offsets).unwrap_or((0.0, 0.0)),
    }
}

/// Applies the correction for `offsets` to `stamps`.
pub fn synchronize(stamps: &mut [f64], offsets: &[(f64, f64)]) {
    let (a, b) = fit(offsets);
    for stamp in stamps {
        *stamp += a + b * *stamp;
    }
}

/// Huber regression of value on time by ADMM, as `_robust_fit` does it; `None` when the
/// times do not determine a line (pyxdf then leaves the stamps uncorrected too).
#[expect(clippy::many_single_char_names, reason = "ADMM's names, as in pyxdf's _robust_fit")]
fn robust_line(offsets: &[(f64, f64)]) -> Option<(f64, f64)> {
    let times: Vec<f64> = offsets.iter().map(|(t, _)| t / WINSOR_S).collect();
    let y: Vec<f64> = offsets.iter().map(|(_, v)| v / WINSOR_S).collect();
    let shift = times.iter().copied().fold(f64::INFINITY, f64::min);
    let x1: Vec<f64> = times.iter().map(|t| t - shift).collect();
    let n = x1.len() as f64;
    let (s1, s11) = (x1.iter().sum::<f64>(), x1.iter().map(|x| x * x).sum::<f64>());
    let det = n * s11 - s1 * s1;
    if det.abs() <= f64::EPSILON * n * s11.max(1.0) {
        return None;
    }
    let solve = |r0: f64, r1: f64| ((s11 * r0 - s1 * r1) / det, (n * r1 - s1 * r0) / det);
    let aty = (y.iter().sum::<f64>(), x1.iter().zip(&y).map(|(x, y)| x * y).sum::<f64>());
    let rho = 1.0;
    let mut z = vec![0.0; y.len()];
    let mut u = vec![0.0; y.len()];
    let mut coef = (0.0, 0.0);
    for _ in 0..ITERATIONS {
        let (mut r0, mut r1) = aty;
        for ((x, z), u) in x1.iter().zip(&z).zip(&u) {
            r0 += z - u;
            r1 += x * (z - u);
        }
        coef = solve(r0, r1);
        for (i, x) in x1.iter().enumerate() {
            let d = coef.0 + coef.1 * x - y[i] + u[i];
            let d_inv = if d == 0.0 { 0.0 } else { 1.0 / d };
            let tmp = (1.0 - (1.0 + 1.0 / rho) * d_inv.abs()).max(0.0);
            z[i] = rho / (1.0 + rho) * d + 1.0 / (1.0 + rho) * tmp * d;
            u[i] = d - z[i];
        }
    }
    let intercept = (coef.0 - coef.1 * shift) * WINSOR_S;
    Some((intercept, coef.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_offset_moves_every_stamp_by_it() {
        let offsets: Vec<(f64, f64)> = (0..20).map(|i| (100.0 + 5.0 * f64::from(i), 2.5)).collect();
        let mut stamps = [100.0, 150.0, 199.0];
        synchronize(&mut stamps, &offsets);
        for (got, want) in stamps.iter().zip([102.5, 152.5, 201.5]) {
            assert!((got - want).abs() < 1e-6, "{got} != {want}");
        }
    }

    #[test]
    fn a_drifting_offset_is_followed_and_an_outlier_barely_moves_it() {
        // 20 ppm of drift, one offset 50 ms off (a delayed time_correction reply).
        let mut offsets: Vec<(f64, f64)> = (0..40)
            .map(|i| (1000.0 + 5.0 * f64::from(i), -3.0 + 20e-6 * 5.0 * f64::from(i)))
            .collect();
        offsets[17].1 += 0.05;
        let (a, b) = fit(&offsets);
        let at = |t: f64| a + b * t;
        assert!((at(1000.0) + 3.0).abs() < 2e-5, "{}", at(1000.0));
        assert!((at(1195.0) - (-3.0 + 20e-6 * 195.0)).abs() < 2e-5, "{}", at(1195.0));
        // pyxdf 1.17.5 on the same offsets: `_robust_fit(X, y)` with X = [1, t / 1e-4],
        // y = v / 1e-4, then coef[0] *= 1e-4, gave (-3.019986860610711, 1.999036701664715e-05).
        assert!((a - -3.019_986_860_610_711).abs() < 1e-9, "{a}");
        assert!((b - 1.999_036_701_664_715e-5).abs() < 1e-12, "{b}");
        assert_eq!(fit(&[(5.0, 0.25)]), (0.25, 0.0));
        assert_eq!(fit(&[]), (0.0, 0.0));
        assert_eq!(fit(&[(5.0, 0.25), (5.0, 0.5)]), (0.0, 0.0));
    }
}
