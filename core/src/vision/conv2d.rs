//! 2-D convolution ("same" padding, stride 1) over the patch grid, forward and backward as
//! im2col plus the score VAE's GEMMs ([`crate::vae::gemm`]): the two layers of the visual
//! head (paper, "Visual Traversability Estimation Model").
//!
//! Maps are row-major `[batch][h*w][c]`. The im2col matrix has one row per position and
//! `k*k*c_in` columns (`(ky*k + kx)*c_in + i`, zeros outside the grid), the weight is
//! `[k*k*c_in][c_out]`, so
//!
//! * forward: `Y = col W (+ b)`, [`gemm_nn`];
//! * `dW += col^T dY`, [`gemm_tn`]; `db += colsum(dY)`;
//! * `dX = col2im(dY W^T)`: [`gemm_nn`] with the transposed weight, then a scatter-add.

use crate::vae::gemm::{gemm_nn, gemm_tn};

/// Sizes of one convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Conv2d {
    pub h: usize,
    pub w: usize,
    pub c_in: usize,
    pub c_out: usize,
    /// Odd kernel size.
    pub k: usize,
}

impl Conv2d {
    /// Columns of the im2col matrix.
    pub fn col_width(&self) -> usize {
        self.k * self.k * self.c_in
    }

    pub fn weight_len(&self) -> usize {
        self.col_width() * self.c_out
    }

    /// Visits every (position row, im2col block, input position) pair of `batch` maps.
    fn taps(&self, batch: usize, mut f: impl FnMut(usize, usize, Option<usize>)) {
        let (h, w, k) = (self.h as isize, self.w as isize, self.k);
        let pad = (k / 2) as isize;
        for b in 0..batch {
            for y in 0..h {
                for x in 0..w {
                    let row = (b * self.h + y as usize) * self.w + x as usize;
                    for ky in 0..k {
                        for kx in 0..k {
                            let (sy, sx) = (y + ky as isize - pad, x + kx as isize - pad);
                            let inside = (0..h).contains(&sy) && (0..w).contains(&sx);
                            let src =
                                inside.then(|| (b * self.h + sy as usize) * self.w + sx as usize);
                            f(row, ky * k + kx, src);
                        }
                    }
                }
            }
        }
    }

    /// `col[batch*h*w][col_width]` of the maps `x`.
    pub fn im2col(&self, x: &[f32], batch: usize, col: &mut [f32]) {
        let (ci, cw) = (self.c_in, self.col_width());
        self.taps(batch, |row, tap, src| {
            let dst = &mut col[row * cw + tap * ci..row * cw + (tap + 1) * ci];
            match src {
                Some(s) => dst.copy_from_slice(&x[s * ci..(s + 1) * ci]),
                None => dst.fill(0.0),
            }
        });
    }

    /// `y[m][c_out] = col W (+ b)` for `m` positions.
    pub fn forward(&self, m: usize, col: &[f32], w: &[f32], b: Option<&[f32]>, y: &mut [f32]) {
        let co = self.c_out;
        let y = &mut y[..m * co];
        if let Some(b) = b {
            for row in y.chunks_exact_mut(co) {
                row.copy_from_slice(b);
            }
        }
        gemm_nn(
            m,
            co,
            self.col_width(),
            col,
            self.col_width(),
            w,
            y,
            co,
            b.is_some(),
        );
    }

    /// `dw += col^T dy`, `db += colsum(dy)`.
    pub fn backward_params(
        &self,
        m: usize,
        col: &[f32],
        dy: &[f32],
        dw: &mut [f32],
        db: Option<&mut [f32]>,
    ) {
        let (co, cw) = (self.c_out, self.col_width());
        gemm_tn(m, cw, co, col, cw, dy, co, dw, co);
        if let Some(db) = db {
            for row in dy[..m * co].chunks_exact(co) {
                for (d, g) in db.iter_mut().zip(row) {
                    *d += g;
                }
            }
        }
    }

    /// `w_t[c_out][col_width]` = `w` transposed.
    pub fn transpose_weights(&self, w: &[f32], w_t: &mut [f32]) {
        let (co, cw) = (self.c_out, self.col_width());
        for j in 0..cw {
            for o in 0..co {
                w_t[o * cw + j] = w[j * co + o];
            }
        }
    }

    /// `dx = col2im(dy w^T)`; `dcol` is scratch of `m * col_width`.
    pub fn backward_input(
        &self,
        batch: usize,
        dy: &[f32],
        w_t: &[f32],
        dcol: &mut [f32],
        dx: &mut [f32],
    ) {
        let (ci, co, cw) = (self.c_in, self.c_out, self.col_width());
        let m = batch * self.h * self.w;
        gemm_nn(m, cw, co, dy, co, w_t, dcol, cw, false);
        dx[..m * ci].fill(0.0);
        self.taps(batch, |row, tap, src| {
            if let Some(s) = src {
                let g = &dcol[row * cw + tap * ci..row * cw + (tap + 1) * ci];
                for (d, v) in dx[s * ci..(s + 1) * ci].iter_mut().zip(g) {
                    *d += v;
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    fn loss(conv: &Conv2d, batch: usize, x: &[f32], w: &[f32], b: &[f32], r: &[f32]) -> f64 {
        let m = batch * conv.h * conv.w;
        let mut col = vec![0.0; m * conv.col_width()];
        conv.im2col(x, batch, &mut col);
        let mut y = vec![0.0; m * conv.c_out];
        conv.forward(m, &col, w, Some(b), &mut y);
        y.iter().zip(r).map(|(a, b)| *a as f64 * *b as f64).sum()
    }

    #[test]
    fn vision_conv2d_gradients_match_finite_differences() {
        // c_out = 16 exercises the AVX-512 GEMM path, 5 the portable one.
        for (h, w, c_in, c_out, k) in [(4, 5, 3, 16, 3), (3, 3, 4, 5, 1), (5, 4, 2, 6, 5)] {
            let (conv, batch) = (
                Conv2d {
                    h,
                    w,
                    c_in,
                    c_out,
                    k,
                },
                2,
            );
            let m = batch * h * w;
            let x = lcg(m * c_in, 1);
            let wt = lcg(conv.weight_len(), 2);
            let b = lcg(c_out, 3);
            let r = lcg(m * c_out, 4);
            let mut col = vec![0.0; m * conv.col_width()];
            conv.im2col(&x, batch, &mut col);
            let (mut dw, mut db) = (vec![0.0; wt.len()], vec![0.0; c_out]);
            conv.backward_params(m, &col, &r, &mut dw, Some(&mut db));
            let mut w_t = vec![0.0; wt.len()];
            conv.transpose_weights(&wt, &mut w_t);
            let mut dx = vec![0.0; x.len()];
            conv.backward_input(batch, &r, &w_t, &mut col, &mut dx);
            check_grad("conv2d dW", &wt, &dw, |v| loss(&conv, batch, &x, v, &b, &r));
            check_grad("conv2d db", &b, &db, |v| loss(&conv, batch, &x, &wt, v, &r));
            check_grad("conv2d dX", &x, &dx, |v| loss(&conv, batch, v, &wt, &b, &r));
        }
    }
}
