//! The feature pipeline against the reference fixtures: two real OpenFace CSVs and their
//! expected pooled frames for strides 1 and 5, computed independently from FEATURES.md.

use std::path::Path;

use crate::support;

use empathic::reactions::features::{FRAME_LEN, PooledFrame, Stride, extract};
use empathic::reactions::openface::read_csv;

/// The expected rows: `frame` then the 89 values, no header.
fn expected(openface: &Path, name: &str) -> Vec<(u64, Vec<f64>)> {
    let text = std::fs::read_to_string(openface.join(name)).expect("fixture is readable");
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let mut fields = line.trim_end().split(',');
            let frame = fields.next().and_then(|f| f.parse().ok()).expect("frame number");
            let values: Vec<f64> =
                fields.map(|v| v.trim().parse().expect("fixture value")).collect();
            assert_eq!(values.len(), FRAME_LEN, "{name}");
            (frame, values)
        })
        .collect()
}

/// Relative 1e-6, with an absolute floor for values that are zero up to rounding (the
/// fixtures print 9 significant digits; FFT bins of near-constant signals are ~1e-18).
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-6 * got.abs().max(want.abs()) + 1e-12
}

fn check(reference: &Path, csv: &str, stride: usize, fixture: &str) {
    let openface = reference.join("openface");
    let recording = read_csv(&openface.join(csv), 0).expect("fixture CSV reads");
    assert_eq!(recording.torn_final_line, None);
    let pooled: Vec<PooledFrame> =
        extract(&recording.frames, Stride::new(stride).expect("stride is positive"));
    let want = expected(&openface, fixture);
    assert_eq!(pooled.len(), want.len(), "{fixture}: pooled frame count");
    let mut worst = 0.0_f64;
    for (got, (frame, values)) in pooled.iter().zip(&want) {
        assert_eq!(got.frame, *frame, "{fixture}");
        for (i, (&g, &w)) in got.values.iter().zip(values).enumerate() {
            assert!(close(g, w), "{fixture} frame {frame} value {i}: {g} vs {w}");
            if w != 0.0 {
                worst = worst.max((g - w).abs() / w.abs());
            }
        }
    }
    eprintln!("{fixture}: worst relative difference {worst:.2e}");
}

#[test]
fn facsvatar_stride_1() {
    let Some(reference) = support::authors_data() else { return };
    check(&reference, "facsvatar_demo.csv", 1, "facsvatar_demo.features.stride1.csv");
}

#[test]
fn facsvatar_stride_5() {
    let Some(reference) = support::authors_data() else { return };
    check(&reference, "facsvatar_demo.csv", 5, "facsvatar_demo.features.stride5.csv");
}

#[test]
fn pyfeat_stride_1() {
    let Some(reference) = support::authors_data() else { return };
    check(&reference, "pyfeat_test.csv", 1, "pyfeat_test.features.stride1.csv");
}

#[test]
fn pyfeat_stride_5() {
    let Some(reference) = support::authors_data() else { return };
    check(&reference, "pyfeat_test.csv", 5, "pyfeat_test.features.stride5.csv");
}
