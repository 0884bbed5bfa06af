//! The four losses of the score VAE with their gradients (paper, eq. 1:
//! `L = a*KL + b*REC + g*VIC + (a+b+g)/3 * INC`).
//!
//! Every function returns the unweighted loss and *adds* `scale * dLoss/dInput` to the
//! gradient buffers it is handed, so the trainer passes its loss weight as `scale`.
//!
//! * KL: `mean_i -1/2 sum_l (1 + lv - mu^2 - exp(lv))` (sum over latent, mean over windows).
//! * REC / INC: mean squared error (INC only over the masked rows).
//! * VIC: VICReg (Bardes et al. 2022) between the means of anchors `A` and positives `B`:
//!   `lambda * mean((A-B)^2) + mu * (mean_l relu(1 - std_A) + mean_l relu(1 - std_B)) / 2
//!   + nu * (sum_{p!=q} C_A[p,q]^2 + sum_{p!=q} C_B[p,q]^2) / L`,
//!   `std = sqrt(var + 1e-4)` with the unbiased variance, `C = Xc^T Xc / (n-1)`.

/// KL divergence of `N(mu, exp(lv))` from `N(0, I)` over `rows` windows of `l` dims.
pub fn kl(mu: &[f32], lv: &[f32], l: usize, scale: f32, dmu: &mut [f32], dlv: &mut [f32]) -> f32 {
    let rows = mu.len() / l;
    let inv = 1.0 / rows as f32;
    let mut sum = 0.0f64;
    for i in 0..mu.len() {
        let e = lv[i].exp();
        sum += (1.0 + lv[i] - mu[i] * mu[i] - e) as f64;
        dmu[i] += scale * inv * mu[i];
        dlv[i] += scale * inv * 0.5 * (e - 1.0);
    }
    (-0.5 * sum / rows as f64) as f32
}

/// `mean((pred - target)^2)` over all elements; adds the gradient to `dpred`.
pub fn mse(pred: &[f32], target: &[f32], scale: f32, dpred: &mut [f32]) -> f32 {
    let inv = 1.0 / pred.len() as f32;
    let mut sum = 0.0f64;
    for ((p, t), d) in pred.iter().zip(target).zip(dpred.iter_mut()) {
        let e = p - t;
        sum += (e * e) as f64;
        *d += scale * 2.0 * inv * e;
    }
    (sum / pred.len() as f64) as f32
}

/// Masked MSE between `mu` and the stored latent `target` (rows of `l`), mean over the
/// masked elements; 0 when no row is masked (INC).
pub fn inc(
    mu: &[f32],
    target: &[f32],
    mask: &[bool],
    l: usize,
    scale: f32,
    dmu: &mut [f32],
) -> f32 {
    let count = mask.iter().filter(|m| **m).count() * l;
    if count == 0 {
        return 0.0;
    }
    let inv = 1.0 / count as f32;
    let mut sum = 0.0f64;
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        for j in i * l..(i + 1) * l {
            let e = mu[j] - target[j];
            sum += (e * e) as f64;
            dmu[j] += scale * 2.0 * inv * e;
        }
    }
    (sum / count as f64) as f32
}

/// VICReg weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VicWeights {
    pub lambda: f32,
    pub mu: f32,
    pub nu: f32,
}

/// The three VICReg terms, unweighted, and the weighted total.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VicTerms {
    pub invariance: f32,
    pub variance: f32,
    pub covariance: f32,
    pub total: f32,
}

/// VICReg with its workspace (centred copies and covariance), sized once.
#[derive(Debug, Clone)]
pub struct Vicreg {
    l: usize,
    centred: Vec<f32>,
    mean: Vec<f32>,
    cov: Vec<f32>,
}

const VAR_EPS: f32 = 1e-4;

impl Vicreg {
    pub fn new(capacity: usize, l: usize) -> Self {
        Self {
            l,
            centred: vec![0.0; capacity * l],
            mean: vec![0.0; l],
            cov: vec![0.0; l * l],
        }
    }

    /// Loss of anchors `a` vs positives `b` (`n` rows of `l` each, `n >= 2`); adds
    /// `scale * grad` to `da`, `db`.
    pub fn loss(
        &mut self,
        a: &[f32],
        b: &[f32],
        w: VicWeights,
        scale: f32,
        da: &mut [f32],
        db: &mut [f32],
    ) -> VicTerms {
        let l = self.l;
        let nl = a.len();
        let n = nl / l;
        let inv_nl = 1.0 / nl as f32;
        let mut inv_sum = 0.0f64;
        for i in 0..nl {
            let e = a[i] - b[i];
            inv_sum += (e * e) as f64;
            let g = scale * w.lambda * 2.0 * inv_nl * e;
            da[i] += g;
            db[i] -= g;
        }
        let invariance = (inv_sum / nl as f64) as f32;
        let (va, ca) = self.branch(a, n, w, scale, da);
        let (vb, cb) = self.branch(b, n, w, scale, db);
        let variance = 0.5 * (va + vb);
        let covariance = ca + cb;
        VicTerms {
            invariance,
            variance,
            covariance,
            total: w.lambda * invariance + w.mu * variance + w.nu * covariance,
        }
    }

    /// Variance hinge and covariance penalty of one branch; adds their gradients.
    fn branch(
        &mut self,
        x: &[f32],
        n: usize,
        w: VicWeights,
        scale: f32,
        dx: &mut [f32],
    ) -> (f32, f32) {
        let l = self.l;
        let xc = &mut self.centred[..n * l];
        self.mean.fill(0.0);
        for row in x.chunks_exact(l) {
            for (m, v) in self.mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        for m in &mut self.mean {
            *m /= n as f32;
        }
        for (c, (v, m)) in xc.iter_mut().zip(x.iter().zip(self.mean.iter().cycle())) {
            *c = v - m;
        }
        let inv_n1 = 1.0 / (n - 1) as f32;
        // Covariance (its diagonal is the unbiased variance).
        self.cov.fill(0.0);
        for row in xc.chunks_exact(l) {
            for p in 0..l {
                for q in 0..l {
                    self.cov[p * l + q] += row[p] * row[q];
                }
            }
        }
        for c in &mut self.cov {
            *c *= inv_n1;
        }
        // Variance hinge: mean_l relu(1 - std_l), halved per branch by the caller's 0.5.
        let mut var_loss = 0.0f32;
        for p in 0..l {
            let std = (self.cov[p * l + p] + VAR_EPS).sqrt();
            if std < 1.0 {
                var_loss += 1.0 - std;
                // d/dx_ip = -(0.5 / L) * xc_ip / ((n-1) std)
                let g = -scale * w.mu * 0.5 / l as f32 * inv_n1 / std;
                for i in 0..n {
                    dx[i * l + p] += g * xc[i * l + p];
                }
            }
        }
        var_loss /= l as f32;
        // Covariance: sum_{p!=q} C^2 / L; dX = 4/(L (n-1)) Xc C_off.
        let mut cov_loss = 0.0f64;
        for p in 0..l {
            for q in 0..l {
                if p != q {
                    cov_loss += (self.cov[p * l + q] as f64).powi(2);
                }
            }
        }
        let g = scale * w.nu * 4.0 / l as f32 * inv_n1;
        for i in 0..n {
            let row = &xc[i * l..(i + 1) * l];
            for p in 0..l {
                let mut s = 0.0f32;
                for (q, xq) in row.iter().enumerate() {
                    if q != p {
                        s += xq * self.cov[q * l + p];
                    }
                }
                dx[i * l + p] += g * s;
            }
        }
        (var_loss, (cov_loss / l as f64) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vae::tests::{check_grad, lcg};

    #[test]
    fn vae_kl_gradient_matches_finite_differences() {
        let (mu, lv) = (lcg(12, 1), lcg(12, 2));
        let (mut dmu, mut dlv) = (vec![0.0; 12], vec![0.0; 12]);
        let v = kl(&mu, &lv, 4, 1.0, &mut dmu, &mut dlv);
        assert!(v > 0.0);
        let mut s1 = vec![0.0; 12];
        let mut s2 = vec![0.0; 12];
        check_grad("kl dmu", &mu, &dmu, |m| {
            kl(m, &lv, 4, 0.0, &mut s1, &mut s2) as f64
        });
        check_grad("kl dlv", &lv, &dlv, |x| {
            kl(&mu, x, 4, 0.0, &mut s1, &mut s2) as f64
        });
        // KL is zero at the prior.
        assert!(kl(&[0.0; 4], &[0.0; 4], 4, 0.0, &mut s1, &mut s2).abs() < 1e-7);
    }

    #[test]
    fn vae_rec_and_inc_gradients_match_finite_differences() {
        let (p, t) = (lcg(10, 1), lcg(10, 2));
        let mut d = vec![0.0; 10];
        mse(&p, &t, 1.0, &mut d);
        let mut s = vec![0.0; 10];
        check_grad("rec", &p, &d, |p| mse(p, &t, 0.0, &mut s) as f64);
        let mask = [true, false, true, false, true];
        let mut d = vec![0.0; 10];
        inc(&p, &t, &mask, 2, 1.0, &mut d);
        assert!(d[2..4].iter().all(|v| *v == 0.0));
        check_grad("inc", &p, &d, |p| inc(p, &t, &mask, 2, 0.0, &mut s) as f64);
        assert_eq!(inc(&p, &t, &[false; 5], 2, 1.0, &mut s), 0.0);
    }

    #[test]
    fn vae_vicreg_gradients_match_finite_differences() {
        let (n, l) = (6, 4);
        let w = VicWeights {
            lambda: 25.0,
            mu: 25.0,
            nu: 1.0,
        };
        // Small spread so the variance hinge is active in every dim, plus correlated dims.
        let mut a: Vec<f32> = lcg(n * l, 1).iter().map(|v| 0.3 * v).collect();
        let b: Vec<f32> = lcg(n * l, 2).iter().map(|v| 0.3 * v).collect();
        for i in 0..n {
            a[i * l + 1] += a[i * l];
        }
        let mut vic = Vicreg::new(n, l);
        let (mut da, mut db) = (vec![0.0; n * l], vec![0.0; n * l]);
        let terms = vic.loss(&a, &b, w, 1.0, &mut da, &mut db);
        assert!(terms.variance > 0.0 && terms.covariance > 0.0 && terms.invariance > 0.0);
        let (mut s1, mut s2) = (vec![0.0; n * l], vec![0.0; n * l]);
        let mut v2 = Vicreg::new(n, l);
        check_grad("vic da", &a, &da, |a| {
            v2.loss(a, &b, w, 0.0, &mut s1, &mut s2).total as f64
        });
        check_grad("vic db", &b, &db, |b| {
            v2.loss(&a, b, w, 0.0, &mut s1, &mut s2).total as f64
        });
        // Each term alone, so a wrong term cannot hide behind a right one.
        for (name, w) in [
            (
                "vic var",
                VicWeights {
                    lambda: 0.0,
                    mu: 1.0,
                    nu: 0.0,
                },
            ),
            (
                "vic cov",
                VicWeights {
                    lambda: 0.0,
                    mu: 0.0,
                    nu: 1.0,
                },
            ),
        ] {
            let (mut da, mut db) = (vec![0.0; n * l], vec![0.0; n * l]);
            vic.loss(&a, &b, w, 1.0, &mut da, &mut db);
            check_grad(name, &a, &da, |a| {
                v2.loss(a, &b, w, 0.0, &mut s1, &mut s2).total as f64
            });
        }
    }
}
