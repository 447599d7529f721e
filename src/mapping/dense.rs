//! The products of the network's fully connected layers, `y = x W^T + b` and its
//! gradients, over plain row-major `f32` slices.
//!
//! They are generic over a [`pulp::Simd`] instruction set so that one
//! [`pulp::Arch::dispatch`] per forward or training step runs them with the best vector
//! instructions the CPU has (AVX2 and FMA on x86-64), chosen at run time: the crate is
//! built for the baseline CPU, which has neither. Every function here is
//! `#[inline(always)]` so that it is compiled inside the dispatched caller.
//!
//! At batch 8 these products (8 x 455 x 64 at most) are too small for a general matrix
//! multiply to pay for packing its operands; these loops read each weight row once per
//! batch, with four sample rows in flight.
#![expect(
    clippy::inline_always,
    reason = "pulp enables the vector instructions only in code inlined into its dispatched pass"
)]

use pulp::Simd;

/// Rows processed together against one weight row.
const ROW_BLOCK: usize = 4;

/// `sum(a * b)`.
#[inline(always)]
pub fn dot<S: Simd>(simd: S, a: &[f32], b: &[f32]) -> f32 {
    let (a_head, a_tail) = S::as_simd_f32s(a);
    let (b_head, b_tail) = S::as_simd_f32s(b);
    let mut sum = simd.splat_f32s(0.0);
    for (&x, &y) in a_head.iter().zip(b_head) {
        sum = simd.mul_add_f32s(x, y, sum);
    }
    simd.reduce_sum_f32s(sum) + a_tail.iter().zip(b_tail).map(|(x, y)| x * y).sum::<f32>()
}

/// The dot products of four rows of `rows` (`4 x w.len()`) with `w`.
#[inline(always)]
fn dot4<S: Simd>(simd: S, rows: &[f32], w: &[f32]) -> [f32; ROW_BLOCK] {
    let n = w.len();
    let (r0, rest) = rows.split_at(n);
    let (r1, rest) = rest.split_at(n);
    let (r2, r3) = rest.split_at(n);
    let (w_head, w_tail) = S::as_simd_f32s(w);
    let heads = [r0, r1, r2, r3].map(|row| S::as_simd_f32s(row));
    let zero = simd.splat_f32s(0.0);
    let mut sums = [zero; ROW_BLOCK];
    let lanes = heads[0].0.iter().zip(heads[1].0).zip(heads[2].0).zip(heads[3].0);
    for (&w, (((&x0, &x1), &x2), &x3)) in w_head.iter().zip(lanes) {
        sums[0] = simd.mul_add_f32s(x0, w, sums[0]);
        sums[1] = simd.mul_add_f32s(x1, w, sums[1]);
        sums[2] = simd.mul_add_f32s(x2, w, sums[2]);
        sums[3] = simd.mul_add_f32s(x3, w, sums[3]);
    }
    let mut out = [0.0; ROW_BLOCK];
    for ((slot, sum), (_, tail)) in out.iter_mut().zip(sums).zip(heads) {
        *slot =
            simd.reduce_sum_f32s(sum) + tail.iter().zip(w_tail).map(|(x, y)| x * y).sum::<f32>();
    }
    out
}

/// `out += scale * row`.
#[inline(always)]
pub fn axpy<S: Simd>(simd: S, out: &mut [f32], scale: f32, row: &[f32]) {
    let (out_head, out_tail) = S::as_mut_simd_f32s(out);
    let (row_head, row_tail) = S::as_simd_f32s(row);
    let factor = simd.splat_f32s(scale);
    for (o, &r) in out_head.iter_mut().zip(row_head) {
        *o = simd.mul_add_f32s(factor, r, *o);
    }
    for (o, r) in out_tail.iter_mut().zip(row_tail) {
        *o += scale * r;
    }
}

/// `y = x W^T + b` for `x (rows x inputs)`, `W (outputs x inputs)`, `b (outputs)` and
/// `y (rows x outputs)`.
#[inline(always)]
pub fn affine<S: Simd>(simd: S, x: &[f32], weight: &[f32], bias: &[f32], y: &mut [f32]) {
    let outputs = bias.len();
    let inputs = weight.len() / outputs.max(1);
    let blocked = x.len() / (ROW_BLOCK * inputs).max(1) * ROW_BLOCK;
    for (o, (w, &b)) in weight.chunks_exact(inputs.max(1)).zip(bias).enumerate() {
        for (block, rows) in x.chunks_exact(ROW_BLOCK * inputs).enumerate() {
            for (k, value) in dot4(simd, rows, w).into_iter().enumerate() {
                y[(ROW_BLOCK * block + k) * outputs + o] = b + value;
            }
        }
        for (r, row) in x.chunks_exact(inputs).enumerate().skip(blocked) {
            y[r * outputs + o] = b + dot(simd, row, w);
        }
    }
}

/// The gradients of [`affine`] given `grad = dL/dy (rows x outputs)`: sets `dW` and `db`,
/// and adds `dL/dx` to `dx` when asked (the network's inputs need none).
#[inline(always)]
pub fn affine_backward<S: Simd>(
    simd: S,
    x: &[f32],
    weight: &[f32],
    grad: &[f32],
    (d_weight, d_bias): (&mut [f32], &mut [f32]),
    mut dx: Option<&mut [f32]>,
) {
    let outputs = d_bias.len();
    let inputs = weight.len() / outputs.max(1);
    let rows = grad.len() / outputs.max(1);
    let column = d_weight.chunks_exact_mut(inputs.max(1)).zip(weight.chunks_exact(inputs.max(1)));
    for (o, ((dw, w), db)) in column.zip(d_bias.iter_mut()).enumerate() {
        dw.fill(0.0);
        *db = 0.0;
        for r in 0..rows {
            let g = grad[r * outputs + o];
            *db += g;
            axpy(simd, dw, g, &x[r * inputs..(r + 1) * inputs]);
            if let Some(dx) = dx.as_deref_mut() {
                axpy(simd, &mut dx[r * inputs..(r + 1) * inputs], g, w);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pulp::{Arch, WithSimd};

    const ROWS: usize = 7;
    const INPUTS: usize = 19;
    const OUTPUTS: usize = 5;

    fn data(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| (i as f32 * k).sin()).collect()
    }

    /// `y`, `dW`, `db` and `dx` (from 1s) of the kernels on fixed operands.
    struct Run;

    impl WithSimd for Run {
        type Output = [Vec<f32>; 4];

        #[inline(always)]
        fn with_simd<S: Simd>(self, simd: S) -> [Vec<f32>; 4] {
            let (input, weight, bias, grad) = operands();
            let mut output = vec![0.0; ROWS * OUTPUTS];
            let (mut d_weight, mut d_bias) = (vec![9.0; OUTPUTS * INPUTS], vec![9.0; OUTPUTS]);
            let mut d_input = vec![1.0; ROWS * INPUTS];
            affine(simd, &input, &weight, &bias, &mut output);
            let d_params = (d_weight.as_mut_slice(), d_bias.as_mut_slice());
            affine_backward(simd, &input, &weight, &grad, d_params, Some(&mut d_input));
            [output, d_weight, d_bias, d_input]
        }
    }

    fn operands() -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) {
        (
            data(ROWS * INPUTS, 0.37),
            data(OUTPUTS * INPUTS, 0.11),
            data(OUTPUTS, 0.9),
            data(ROWS * OUTPUTS, 0.23),
        )
    }

    /// Plain sums over the definition, for the scalar fallback and the CPU's vector
    /// instructions alike (seven rows: one block of four and three left over).
    #[test]
    fn affine_and_its_gradients_match_the_definition() {
        let (x, w, b, g) = operands();
        for [y, dw, db, dx] in [Run.with_simd(pulp::Scalar), Arch::new().dispatch(Run)] {
            for r in 0..ROWS {
                for o in 0..OUTPUTS {
                    let want: f32 = b[o]
                        + (0..INPUTS).map(|i| x[r * INPUTS + i] * w[o * INPUTS + i]).sum::<f32>();
                    assert!((y[r * OUTPUTS + o] - want).abs() < 1e-5);
                }
                for i in 0..INPUTS {
                    let want: f32 = 1.0
                        + (0..OUTPUTS).map(|o| g[r * OUTPUTS + o] * w[o * INPUTS + i]).sum::<f32>();
                    assert!((dx[r * INPUTS + i] - want).abs() < 1e-5);
                }
            }
            for o in 0..OUTPUTS {
                let want: f32 = (0..ROWS).map(|r| g[r * OUTPUTS + o]).sum();
                assert!((db[o] - want).abs() < 1e-5);
                for i in 0..INPUTS {
                    let want: f32 =
                        (0..ROWS).map(|r| g[r * OUTPUTS + o] * x[r * INPUTS + i]).sum::<f32>();
                    assert!((dw[o * INPUTS + i] - want).abs() < 1e-5);
                }
            }
        }
    }
}
