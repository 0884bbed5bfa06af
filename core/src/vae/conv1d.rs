//! 1-D convolution (valid padding, stride 1) forward and backward as GEMMs over strided
//! views: the encoder layers `Conv1d(S->64, k=11)` and `Conv1d(64->64, k=7)` of the paper's
//! score VAE ("Technical Approach").
//!
//! Signals are row-major `time x channel`. With the weight stored as `[k*c_in][c_out]`
//! (row `j*c_in + i`), the output is `Y = im2col(X) W + b` where row `t` of `im2col(X)` is
//! the contiguous slice `x[t*c_in .. (t+k)*c_in]` (a view, row stride `c_in`):
//!
//! * forward: [`gemm_nn`](super::gemm::gemm_nn) over that view;
//! * `dW += im2col(X)^T dY`, `db += colsum(dY)`: [`gemm_tn`](super::gemm::gemm_tn);
//! * `dX` is the full correlation of `dY` with the flipped kernel: pad `dY` with `k-1` zero
//!   rows on both sides, then `dX = im2col(pad(dY)) W_flip` with
//!   `W_flip[(k-1-j)*c_out + o][i] = W[j*c_in + i][o]`, one more `gemm_nn`.

use super::gemm::{gemm_nn, gemm_tn};

/// Sizes of one convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Conv1d {
    pub t_in: usize,
    pub c_in: usize,
    pub c_out: usize,
    pub k: usize,
}

impl Conv1d {
    pub fn t_out(&self) -> usize {
        self.t_in + 1 - self.k
    }

    /// Floats of the weight `[k*c_in][c_out]`.
    pub fn weight_len(&self) -> usize {
        self.k * self.c_in * self.c_out
    }

    /// Rows of the zero-padded output gradient used by [`Conv1d::backward_input`].
    pub fn padded_rows(&self) -> usize {
        self.t_out() + 2 * (self.k - 1)
    }

    /// `y[t_out x c_out] = im2col(x) w + b` (no activation).
    pub fn forward(&self, x: &[f32], w: &[f32], b: &[f32], y: &mut [f32]) {
        let (t_out, c_out) = (self.t_out(), self.c_out);
        let y = &mut y[..t_out * c_out];
        for row in y.chunks_exact_mut(c_out) {
            row.copy_from_slice(&b[..c_out]);
        }
        gemm_nn(
            t_out,
            c_out,
            self.k * self.c_in,
            x,
            self.c_in,
            w,
            y,
            c_out,
            true,
        );
    }

    /// `dw += im2col(x)^T dy`, `db += colsum(dy)`.
    pub fn backward_params(&self, x: &[f32], dy: &[f32], dw: &mut [f32], db: &mut [f32]) {
        let (t_out, c_out) = (self.t_out(), self.c_out);
        let kc = self.k * self.c_in;
        gemm_tn(t_out, kc, c_out, x, self.c_in, dy, c_out, dw, c_out);
        for row in dy[..t_out * c_out].chunks_exact(c_out) {
            for (d, g) in db.iter_mut().zip(row) {
                *d += g;
            }
        }
    }

    /// Rearrange `w` into the flipped, transposed kernel `[k*c_out][c_in]`.
    pub fn flip_weights(&self, w: &[f32], w_flip: &mut [f32]) {
        let (k, ci, co) = (self.k, self.c_in, self.c_out);
        for j in 0..k {
            for i in 0..ci {
                for o in 0..co {
                    w_flip[((k - 1 - j) * co + o) * ci + i] = w[(j * ci + i) * co + o];
                }
            }
        }
    }

    /// `dx[t_in x c_in] = im2col(dy_pad) w_flip`. `dy_pad` holds `padded_rows()` rows of
    /// `c_out`: `k-1` zero rows, the output gradient, `k-1` zero rows.
    pub fn backward_input(&self, dy_pad: &[f32], w_flip: &[f32], dx: &mut [f32]) {
        gemm_nn(
            self.t_in,
            self.c_in,
            self.k * self.c_out,
            dy_pad,
            self.c_out,
            w_flip,
            dx,
            self.c_in,
            false,
        );
    }
}

/// `y = max(y, 0)` in place.
pub fn relu_inplace(y: &mut [f32]) {
    for v in y {
        *v = v.max(0.0);
    }
}

/// Backprop through a ReLU whose output was `y`: `dy *= (y > 0)`.
pub fn relu_backward(y: &[f32], dy: &mut [f32]) {
    for (d, v) in dy.iter_mut().zip(y) {
        if *v <= 0.0 {
            *d = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    fn loss(conv: &Conv1d, x: &[f32], w: &[f32], b: &[f32], r: &[f32]) -> f64 {
        let mut y = vec![0.0; conv.t_out() * conv.c_out];
        conv.forward(x, w, b, &mut y);
        y.iter().zip(r).map(|(a, b)| *a as f64 * *b as f64).sum()
    }

    #[test]
    fn vae_conv1d_gradients_match_finite_differences() {
        // c_out = 16 exercises the AVX-512 path, 5 the portable one.
        for &(t_in, c_in, c_out, k) in &[(20, 3, 16, 5), (12, 4, 5, 3), (30, 16, 32, 7)] {
            let conv = Conv1d {
                t_in,
                c_in,
                c_out,
                k,
            };
            let x = lcg(t_in * c_in, 1);
            let w = lcg(conv.weight_len(), 2);
            let b = lcg(c_out, 3);
            let r = lcg(conv.t_out() * c_out, 4);
            let mut dw = vec![0.0; w.len()];
            let mut db = vec![0.0; c_out];
            conv.backward_params(&x, &r, &mut dw, &mut db);
            let mut w_flip = vec![0.0; w.len()];
            conv.flip_weights(&w, &mut w_flip);
            let mut pad = vec![0.0; conv.padded_rows() * c_out];
            pad[(k - 1) * c_out..(k - 1 + conv.t_out()) * c_out].copy_from_slice(&r);
            let mut dx = vec![0.0; x.len()];
            conv.backward_input(&pad, &w_flip, &mut dx);
            check_grad("conv1d dW", &w, &dw, |w| loss(&conv, &x, w, &b, &r));
            check_grad("conv1d db", &b, &db, |b| loss(&conv, &x, &w, b, &r));
            check_grad("conv1d dX", &x, &dx, |x| loss(&conv, x, &w, &b, &r));
        }
    }

    #[test]
    fn vae_relu_backward_masks() {
        let y = [0.0, 1.0, -0.0, 2.0];
        let mut d = [1.0; 4];
        relu_backward(&y, &mut d);
        assert_eq!(d, [0.0, 1.0, 0.0, 1.0]);
    }
}
