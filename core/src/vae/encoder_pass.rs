//! Encoder forward and backward over one shard of training windows (paper, "Technical
//! Approach": the score VAE's convolutional encoder, trained by backprop through the
//! pooling and both convolutions).
//!
//! The forward keeps every window's activations (`y1`, `y2` after ReLU, the pooled `h`) so
//! that the backward, which needs the whole batch's means first (VICReg couples windows), can
//! run without recomputation. The shard accumulates the gradient of both convolutions in its
//! own buffer, in window order; the trainer adds the two shards in a fixed order.

use super::conv1d::relu_backward;
use super::encoder::{convs, forward_window};
use super::params::{ParamLayout, Tensor};
use super::{VaeParams, VaeShape};

#[derive(Debug, Clone)]
pub(crate) struct EncoderPass {
    shape: VaeShape,
    pub y1: Vec<f32>,
    pub y2: Vec<f32>,
    pub h: Vec<f32>,
    pub mu: Vec<f32>,
    pub lv: Vec<f32>,
    /// Loss gradients w.r.t. `mu`, `lv` (filled by the trainer's serial phase).
    pub dmu: Vec<f32>,
    pub dlv: Vec<f32>,
    /// Gradient w.r.t. the pooled features (from the heads), per window.
    pub dh: Vec<f32>,
    dy2_pad: Vec<f32>,
    dy1: Vec<f32>,
    /// Gradient of the two convolutions (`ParamLayout::conv_range`).
    pub grad: Vec<f32>,
}

impl EncoderPass {
    pub fn new(shape: VaeShape, capacity: usize) -> Self {
        let (_, conv2) = convs(&shape);
        let l = shape.latent;
        Self {
            shape,
            y1: vec![0.0; capacity * shape.t1() * shape.c1],
            y2: vec![0.0; capacity * shape.t2() * shape.c2],
            h: vec![0.0; capacity * shape.c2],
            mu: vec![0.0; capacity * l],
            lv: vec![0.0; capacity * l],
            dmu: vec![0.0; capacity * l],
            dlv: vec![0.0; capacity * l],
            dh: vec![0.0; capacity * shape.c2],
            dy2_pad: vec![0.0; conv2.padded_rows() * shape.c2],
            dy1: vec![0.0; shape.t1() * shape.c1],
            grad: vec![0.0; ParamLayout::new(&shape).conv_range().len()],
        }
    }

    /// Forward of windows `0..n` of `xs` (back to back, `W*S` each).
    pub fn forward(&mut self, p: &VaeParams, xs: &[f32], n: usize) {
        let sh = self.shape;
        let (wl, n1, n2, c2, l) = (
            sh.window_len(),
            sh.t1() * sh.c1,
            sh.t2() * sh.c2,
            sh.c2,
            sh.latent,
        );
        for i in 0..n {
            forward_window(
                &sh,
                p,
                &xs[i * wl..(i + 1) * wl],
                &mut self.y1[i * n1..(i + 1) * n1],
                &mut self.y2[i * n2..(i + 1) * n2],
                &mut self.h[i * c2..(i + 1) * c2],
                &mut self.mu[i * l..(i + 1) * l],
                Some(&mut self.lv[i * l..(i + 1) * l]),
            );
        }
    }

    /// Backward of windows `0..n` from `dh`; accumulates into `grad` (zeroed here first).
    /// `w2_flip` is the second convolution's flipped kernel (`Conv1d::flip_weights`).
    pub fn backward(&mut self, xs: &[f32], w2_flip: &[f32], n: usize) {
        let sh = self.shape;
        let (conv1, conv2) = convs(&sh);
        let layout = ParamLayout::new(&sh);
        let (wl, n1, n2, c2, t2) = (
            sh.window_len(),
            sh.t1() * sh.c1,
            sh.t2() * sh.c2,
            sh.c2,
            sh.t2(),
        );
        self.grad.fill(0.0);
        let (g1, g2) = self.grad.split_at_mut(layout.range(Tensor::Conv2W).start);
        let (g1w, g1b) = g1.split_at_mut(layout.range(Tensor::Conv1W).len());
        let (g2w, g2b) = g2.split_at_mut(layout.range(Tensor::Conv2W).len());
        let off = (sh.k2 - 1) * c2;
        let inv_t2 = 1.0 / t2 as f32;
        for i in 0..n {
            let y1 = &self.y1[i * n1..(i + 1) * n1];
            let y2 = &self.y2[i * n2..(i + 1) * n2];
            let dh = &self.dh[i * c2..(i + 1) * c2];
            // Pooling then ReLU: dY2[t][c] = dh[c] / t2 where y2 > 0.
            let dy2 = &mut self.dy2_pad[off..off + n2];
            for (drow, yrow) in dy2.chunks_exact_mut(c2).zip(y2.chunks_exact(c2)) {
                for ((d, y), g) in drow.iter_mut().zip(yrow).zip(dh) {
                    *d = if *y > 0.0 { g * inv_t2 } else { 0.0 };
                }
            }
            conv2.backward_params(y1, &self.dy2_pad[off..off + n2], g2w, g2b);
            conv2.backward_input(&self.dy2_pad, w2_flip, &mut self.dy1);
            relu_backward(y1, &mut self.dy1);
            conv1.backward_params(&xs[i * wl..(i + 1) * wl], &self.dy1, g1w, g1b);
        }
    }
}
