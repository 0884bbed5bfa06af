//! Adaptive average pooling over time to one step (paper, "Technical Approach": "adaptive
//! average pooling across time"), forward and backward.

/// `h[c] = mean_t y[t][c]` for `y` row-major `[t][c]`.
pub fn forward(y: &[f32], c: usize, h: &mut [f32]) {
    let t = y.len() / c;
    h[..c].fill(0.0);
    for row in y.chunks_exact(c) {
        for (a, v) in h.iter_mut().zip(row) {
            *a += v;
        }
    }
    let inv = 1.0 / t as f32;
    for a in &mut h[..c] {
        *a *= inv;
    }
}

/// `dy[t][c] = dh[c] / t` (overwritten).
pub fn backward(dh: &[f32], c: usize, dy: &mut [f32]) {
    let t = dy.len() / c;
    let inv = 1.0 / t as f32;
    for row in dy.chunks_exact_mut(c) {
        for (d, g) in row.iter_mut().zip(dh) {
            *d = g * inv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    #[test]
    fn vae_pool_gradient_matches_finite_differences() {
        let (t, c) = (9, 4);
        let y = lcg(t * c, 1);
        let r = lcg(c, 2);
        let mut dy = vec![0.0; t * c];
        backward(&r, c, &mut dy);
        check_grad("pool dY", &y, &dy, |y| {
            let mut h = vec![0.0; c];
            forward(y, c, &mut h);
            h.iter().zip(&r).map(|(a, b)| *a as f64 * *b as f64).sum()
        });
    }
}
