//! Dense layers: the paper's two parallel `Linear(64->L)` heads for mean and log-variance,
//! and the decoder's two kernel-1 convolutions over the length-1 latent sequence (which are
//! exactly dense layers; see the [`super`] module doc).
//!
//! Weights are `[out][in]` (PyTorch layout). Sizes are tiny (at most 64 x 129), so plain
//! loops; every call is allocation-free.

/// `y = W x + b`, `W[out][in]`.
pub fn forward(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let n_in = x.len();
    for (o, yo) in y.iter_mut().enumerate() {
        let row = &w[o * n_in..(o + 1) * n_in];
        *yo = b[o] + row.iter().zip(x).map(|(a, b)| a * b).sum::<f32>();
    }
}

/// `dW += dy x^T`, `db += dy`, and `dx = W^T dy` if asked (overwritten).
pub fn backward(
    w: &[f32],
    x: &[f32],
    dy: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    dx: Option<&mut [f32]>,
) {
    let n_in = x.len();
    for (o, g) in dy.iter().enumerate() {
        db[o] += g;
        for (d, xi) in dw[o * n_in..(o + 1) * n_in].iter_mut().zip(x) {
            *d += g * xi;
        }
    }
    if let Some(dx) = dx {
        dx.fill(0.0);
        for (o, g) in dy.iter().enumerate() {
            for (d, wv) in dx.iter_mut().zip(&w[o * n_in..(o + 1) * n_in]) {
                *d += g * wv;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    #[test]
    fn vae_linear_gradients_match_finite_differences() {
        let (n_in, n_out) = (7, 5);
        let (w, b, x, r) = (
            lcg(n_in * n_out, 1),
            lcg(n_out, 2),
            lcg(n_in, 3),
            lcg(n_out, 4),
        );
        let loss = |w: &[f32], b: &[f32], x: &[f32]| {
            let mut y = vec![0.0; n_out];
            forward(w, b, x, &mut y);
            y.iter()
                .zip(&r)
                .map(|(a, b)| *a as f64 * *b as f64)
                .sum::<f64>()
        };
        let (mut dw, mut db, mut dx) = (vec![0.0; w.len()], vec![0.0; n_out], vec![0.0; n_in]);
        backward(&w, &x, &r, &mut dw, &mut db, Some(&mut dx));
        check_grad("linear dW", &w, &dw, |w| loss(w, &b, &x));
        check_grad("linear db", &b, &db, |b| loss(&w, b, &x));
        check_grad("linear dx", &x, &dx, |x| loss(&w, &b, x));
    }
}
