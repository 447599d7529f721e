//! The network's fully connected layer, `y = x W^T + b`, with its products computed by
//! plain loops inside one candle custom op (forward and backward).
//!
//! candle 0.11's CPU matmul looks up the thread count on every call, and unless
//! `RAYON_NUM_THREADS` is set that lookup re-reads the CPU topology: about 25
//! microseconds per product, more than the product itself at these sizes (8 x 455 x 64),
//! and a training step has two dozen of them. The loops here are laid out so the inner
//! loop runs over contiguous memory and vectorises.

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use candle_nn::VarBuilder;

/// A Linear layer with the reference's tensor names (`weight` `(out, in)`, `bias` `(out)`).
#[derive(Debug, Clone)]
pub struct Dense {
    weight: Tensor,
    bias: Tensor,
}

impl Dense {
    pub fn new(inputs: usize, outputs: usize, vb: &VarBuilder) -> Result<Self> {
        Ok(Self { weight: vb.get((outputs, inputs), "weight")?, bias: vb.get(outputs, "bias")? })
    }

    /// `(batch, in)` to `(batch, out)`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        x.contiguous()?.apply_op3(&self.weight, &self.bias, Affine)
    }
}

/// The custom op: inputs `x (rows, in)`, `W (out, in)`, `b (out)`.
struct Affine;

/// The contiguous `f32` values of a storage, or an error naming the operand.
fn values<'a>(storage: &'a CpuStorage, layout: &Layout, operand: &str) -> Result<&'a [f32]> {
    let (start, end) = layout
        .contiguous_offsets()
        .ok_or_else(|| candle_core::Error::Msg(format!("dense: {operand} is not contiguous")))?;
    storage
        .as_slice::<f32>()?
        .get(start..end)
        .ok_or_else(|| candle_core::Error::Msg(format!("dense: {operand} is out of bounds")))
}

/// Dot product with eight running sums, so the compiler keeps them in vector lanes.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut sums = [0.0f32; 8];
    let (chunks_a, chunks_b) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = chunks_a.remainder().iter().zip(chunks_b.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in chunks_a.zip(chunks_b) {
        for lane in 0..8 {
            sums[lane] += x[lane] * y[lane];
        }
    }
    sums.iter().sum::<f32>() + tail
}

/// `out += scale * row`.
fn axpy(out: &mut [f32], scale: f32, row: &[f32]) {
    for (o, r) in out.iter_mut().zip(row) {
        *o += scale * r;
    }
}

impl CustomOp3 for Affine {
    fn name(&self) -> &'static str {
        "dense"
    }

    fn cpu_fwd(
        &self,
        xs: &CpuStorage,
        x_layout: &Layout,
        ws: &CpuStorage,
        w_layout: &Layout,
        bs: &CpuStorage,
        b_layout: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (rows, inputs) = x_layout.shape().dims2()?;
        let (outputs, w_inputs) = w_layout.shape().dims2()?;
        if inputs != w_inputs || b_layout.shape().dims1()? != outputs {
            candle_core::bail!(
                "dense: input {:?}, weight {:?}, bias {:?}",
                x_layout.shape(),
                w_layout.shape(),
                b_layout.shape()
            );
        }
        let (x, w, b) = (
            values(xs, x_layout, "input")?,
            values(ws, w_layout, "weight")?,
            values(bs, b_layout, "bias")?,
        );
        let mut y = Vec::with_capacity(rows * outputs);
        for row in x.chunks_exact(inputs) {
            y.extend(w.chunks_exact(inputs).zip(b).map(|(weights, bias)| bias + dot(row, weights)));
        }
        Ok((CpuStorage::F32(y), Shape::from((rows, outputs))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        _y: &Tensor,
        grad: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, inputs) = x.dims2()?;
        let outputs = w.dim(0)?;
        let flat = |t: &Tensor| t.flatten_all().and_then(|t| t.to_vec1::<f32>());
        let (xv, wv, gv) = (flat(x)?, flat(w)?, flat(grad)?);
        let grad_x = if x.track_op() {
            let mut dx = vec![0.0f32; rows * inputs];
            for (dx_row, g_row) in dx.chunks_exact_mut(inputs).zip(gv.chunks_exact(outputs)) {
                for (&g, w_row) in g_row.iter().zip(wv.chunks_exact(inputs)) {
                    axpy(dx_row, g, w_row);
                }
            }
            Some(Tensor::from_vec(dx, (rows, inputs), x.device())?)
        } else {
            None
        };
        let mut dw = vec![0.0f32; outputs * inputs];
        let mut db = vec![0.0f32; outputs];
        for (g_row, x_row) in gv.chunks_exact(outputs).zip(xv.chunks_exact(inputs)) {
            for ((dw_row, &g), db) in dw.chunks_exact_mut(inputs).zip(g_row).zip(db.iter_mut()) {
                axpy(dw_row, g, x_row);
                *db += g;
            }
        }
        Ok((
            grad_x,
            Some(Tensor::from_vec(dw, (outputs, inputs), w.device())?),
            Some(Tensor::from_vec(db, outputs, w.device())?),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use candle_nn::Module;

    /// Values and gradients agree with candle-nn's `Linear` (matmul based).
    #[test]
    fn matches_candle_linear_forward_and_backward() {
        let dev = Device::Cpu;
        let data = |n: usize, k: f32| (0..n).map(|i| (i as f32 * k).sin()).collect::<Vec<f32>>();
        let x = Var::from_vec(data(5 * 19, 0.37), (5, 19), &dev).unwrap();
        let w = Var::from_vec(data(7 * 19, 0.11), (7, 19), &dev).unwrap();
        let b = Var::from_vec(data(7, 0.9), 7, &dev).unwrap();
        let ours = Dense { weight: w.as_tensor().clone(), bias: b.as_tensor().clone() };
        let theirs = candle_nn::Linear::new(w.as_tensor().clone(), Some(b.as_tensor().clone()));
        let y1 = ours.forward(x.as_tensor()).unwrap();
        let y2 = theirs.forward(x.as_tensor()).unwrap();
        let close = |a: &Tensor, b: &Tensor| {
            let (a, b) = (
                a.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
                b.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            );
            assert_eq!(a.len(), b.len());
            for (p, q) in a.iter().zip(&b) {
                assert!((p - q).abs() < 1e-5, "{p} vs {q}");
            }
        };
        close(&y1, &y2);
        let g1 = y1.sqr().unwrap().sum_all().unwrap().backward().unwrap();
        let g2 = y2.sqr().unwrap().sum_all().unwrap().backward().unwrap();
        for var in [&x, &w, &b] {
            close(g1.get(var.as_tensor()).unwrap(), g2.get(var.as_tensor()).unwrap());
        }
    }
}
