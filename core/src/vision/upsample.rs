//! Bilinear up-sampling of the head's patch-grid features to the label resolution (paper,
//! "Visual Traversability Estimation Model": the decoder output is up-sampled bilinearly),
//! PyTorch's `align_corners = false` convention: output pixel `Y` samples input row
//! `(Y + 0.5) / s - 0.5`, clamped to the grid. Forward and its transpose (backward), with
//! the interpolation taps precomputed in `new`.

/// The two input indices and the weight of the second, per output index of one axis.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Axis {
    lo: Vec<usize>,
    hi: Vec<usize>,
    t: Vec<f32>,
}

impl Axis {
    fn new(n: usize, s: usize) -> Axis {
        let mut axis = Axis {
            lo: Vec::with_capacity(n * s),
            hi: Vec::with_capacity(n * s),
            t: Vec::with_capacity(n * s),
        };
        for o in 0..n * s {
            let src = ((o as f64 + 0.5) / s as f64 - 0.5).max(0.0);
            let lo = (src.floor() as usize).min(n - 1);
            axis.lo.push(lo);
            axis.hi.push((lo + 1).min(n - 1));
            axis.t.push((src - lo as f64) as f32);
        }
        axis
    }
}

/// Up-sampling of `[h*w][c]` maps by an integer factor.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Bilinear {
    h: usize,
    w: usize,
    c: usize,
    rows: Axis,
    cols: Axis,
}

impl Bilinear {
    pub fn new(h: usize, w: usize, c: usize, scale: usize) -> Bilinear {
        Bilinear {
            h,
            w,
            c,
            rows: Axis::new(h, scale),
            cols: Axis::new(w, scale),
        }
    }

    /// Positions of one output map.
    pub fn out_positions(&self) -> usize {
        self.rows.t.len() * self.cols.t.len()
    }

    /// Visits every output position of every map with its four `(input, weight)` taps.
    fn for_each_tap(&self, batch: usize, mut f: impl FnMut(usize, [(usize, f32); 4])) {
        let (r, c, n_in) = (&self.rows, &self.cols, self.h * self.w);
        for b in 0..batch {
            for y in 0..r.t.len() {
                let (ty, lo, hi) = (
                    r.t[y],
                    b * n_in + r.lo[y] * self.w,
                    b * n_in + r.hi[y] * self.w,
                );
                for x in 0..c.t.len() {
                    let tx = c.t[x];
                    let o = (b * r.t.len() + y) * c.t.len() + x;
                    f(
                        o,
                        [
                            (lo + c.lo[x], (1.0 - ty) * (1.0 - tx)),
                            (lo + c.hi[x], (1.0 - ty) * tx),
                            (hi + c.lo[x], ty * (1.0 - tx)),
                            (hi + c.hi[x], ty * tx),
                        ],
                    );
                }
            }
        }
    }

    /// `out[b][Y*W + X][c]` from `input[b][y*w + x][c]`.
    pub fn forward(&self, input: &[f32], out: &mut [f32], batch: usize) {
        let c = self.c;
        self.for_each_tap(batch, |o, taps| {
            let dst = &mut out[o * c..(o + 1) * c];
            dst.fill(0.0);
            for (p, wt) in taps {
                for (v, s) in dst.iter_mut().zip(&input[p * c..(p + 1) * c]) {
                    *v += wt * s;
                }
            }
        });
    }

    /// The transpose: `d_input = up^T d_out` (overwrites `d_input`).
    pub fn backward(&self, d_out: &[f32], d_input: &mut [f32], batch: usize) {
        let c = self.c;
        d_input[..batch * self.h * self.w * c].fill(0.0);
        self.for_each_tap(batch, |o, taps| {
            let g = &d_out[o * c..(o + 1) * c];
            for (p, wt) in taps {
                for (v, s) in d_input[p * c..(p + 1) * c].iter_mut().zip(g) {
                    *v += wt * s;
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    #[test]
    fn vision_bilinear_matches_pytorch_and_its_transpose() {
        // 1 x 2 map, one channel, scale 2: PyTorch gives [a, 0.75a + 0.25b, 0.25a + 0.75b, b]
        // per row.
        let up = Bilinear::new(1, 2, 1, 2);
        let mut out = [0.0; 8];
        up.forward(&[1.0, 3.0], &mut out, 1);
        assert_eq!(out, [1.0, 1.5, 2.5, 3.0, 1.0, 1.5, 2.5, 3.0]);
        let (h, w, c, s, batch) = (3, 4, 2, 3, 2);
        let up = Bilinear::new(h, w, c, s);
        let x = lcg(batch * h * w * c, 1);
        let r = lcg(batch * up.out_positions() * c, 2);
        let mut dx = vec![0.0; x.len()];
        up.backward(&r, &mut dx, batch);
        let mut y = vec![0.0; r.len()];
        check_grad("bilinear", &x, &dx, |x| {
            up.forward(x, &mut y, batch);
            y.iter()
                .zip(&r)
                .map(|(a, b)| f64::from(*a) * f64::from(*b))
                .sum()
        });
    }
}
