//! Batch normalisation over the positions of a batch of head feature maps (paper, "Visual
//! Traversability Estimation Model": the head's conv layers use batch norm): batch
//! statistics in training (and an update of the running statistics, PyTorch convention:
//! `running = (1 - momentum) running + momentum * batch`, unbiased variance), running
//! statistics at inference.
//!
//! `rows` (optional, per row): only the rows marked `true` make the batch statistics (and
//! the running ones), every row is normalised with them. Feature cut-mix marks its pasted
//! `B^R` rows `false` (`vision.bn_real_rows`), so that the statistics the head learns and
//! infers with are those of real maps. With `mean`/`var` over the set `R`, `dz_j =
//! gamma inv_std (d_j - [j in R] (sum_all d + xhat_j sum_all d xhat) / |R|)`.
//!
//! With [`BatchNorm::set_running`] (`vision.bn_statistics = "running"`, a deviation) training
//! normalises with the running statistics as they were before the batch (then updates them
//! from it), as inference does: the statistics are constants of the step, `dz = gamma
//! inv_std d`. A continual head sees batches of two maps of one terrain: batch statistics
//! take each batch's mean out, i.e. the terrain the labels are about, and the head learns on
//! features it never sees at inference.

/// `eps` added to the variance (PyTorch's default).
pub const BN_EPS: f32 = 1e-5;

/// Per-channel scratch of one batch-norm layer over `c` channels.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BatchNorm {
    c: usize,
    inv_std: Vec<f32>,
    sum_dy: Vec<f64>,
    sum_dy_xhat: Vec<f64>,
    /// Rows in the statistics of the last training forward.
    counted: usize,
    /// Training normalises with the running statistics ([`BatchNorm::set_running`]).
    #[serde(default)]
    running: bool,
}

/// The learned and the running parameters of one layer, borrowed.
pub struct BnParams<'a> {
    pub gamma: &'a [f32],
    pub beta: &'a [f32],
}

impl BatchNorm {
    pub fn new(c: usize) -> BatchNorm {
        BatchNorm {
            c,
            inv_std: vec![0.0; c],
            sum_dy: vec![0.0; c],
            sum_dy_xhat: vec![0.0; c],
            counted: 0,
            running: false,
        }
    }

    /// Training normalises with the running statistics (see the module docs).
    pub fn set_running(&mut self, on: bool) {
        self.running = on;
    }

    /// Training: `xhat = (z - mean) / sqrt(var + eps)` over the `m` rows of `z` (the
    /// statistics over the rows `rows` marks, all if `None` or none marked), `out = gamma
    /// xhat + beta`; updates `running_mean` / `running_var`.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_train(
        &mut self,
        m: usize,
        z: &[f32],
        p: &BnParams,
        xhat: &mut [f32],
        out: &mut [f32],
        running_mean: &mut [f32],
        running_var: &mut [f32],
        momentum: f32,
        rows: Option<&[bool]>,
    ) {
        let c = self.c;
        let marked = rows.map_or(m, |r| r[..m].iter().filter(|k| **k).count());
        let rows = rows.filter(|_| marked > 0);
        let n = if rows.is_some() { marked } else { m };
        self.counted = n;
        let counts = |r: usize| rows.is_none_or(|k| k[r]);
        for j in 0..c {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for (r, row) in z[..m * c].chunks_exact(c).enumerate() {
                if !counts(r) {
                    continue;
                }
                let v = f64::from(row[j]);
                s += v;
                s2 += v * v;
            }
            let mean = s / n as f64;
            let var = (s2 / n as f64 - mean * mean).max(0.0);
            self.inv_std[j] = (1.0 / (var + f64::from(BN_EPS)).sqrt()) as f32;
            let unbiased = if n > 1 {
                var * n as f64 / (n - 1) as f64
            } else {
                var
            };
            let used = if self.running {
                self.inv_std[j] = 1.0 / (running_var[j] + BN_EPS).sqrt();
                running_mean[j]
            } else {
                mean as f32
            };
            running_mean[j] = (1.0 - momentum) * running_mean[j] + momentum * mean as f32;
            running_var[j] = (1.0 - momentum) * running_var[j] + momentum * unbiased as f32;
            let mean = used;
            for r in 0..m {
                let i = r * c + j;
                xhat[i] = (z[i] - mean) * self.inv_std[j];
                out[i] = p.gamma[j] * xhat[i] + p.beta[j];
            }
        }
    }

    /// Inference with the running statistics.
    pub fn forward_eval(
        &self,
        m: usize,
        z: &[f32],
        p: &BnParams,
        running_mean: &[f32],
        running_var: &[f32],
        out: &mut [f32],
    ) {
        let c = self.c;
        for (zr, or) in z[..m * c].chunks_exact(c).zip(out.chunks_exact_mut(c)) {
            for j in 0..c {
                let inv = 1.0 / (running_var[j] + BN_EPS).sqrt();
                or[j] = p.gamma[j] * (zr[j] - running_mean[j]) * inv + p.beta[j];
            }
        }
    }

    /// Backward of the last [`BatchNorm::forward_train`] (the same `rows`): `d` holds
    /// `dout` and becomes `dz`; `dgamma += sum d xhat`, `dbeta += sum d`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        m: usize,
        xhat: &[f32],
        gamma: &[f32],
        d: &mut [f32],
        dgamma: &mut [f32],
        dbeta: &mut [f32],
        rows: Option<&[bool]>,
    ) {
        let c = self.c;
        self.sum_dy.fill(0.0);
        self.sum_dy_xhat.fill(0.0);
        for (dr, xr) in d[..m * c].chunks_exact(c).zip(xhat.chunks_exact(c)) {
            for j in 0..c {
                self.sum_dy[j] += f64::from(dr[j]);
                self.sum_dy_xhat[j] += f64::from(dr[j] * xr[j]);
            }
        }
        for j in 0..c {
            dgamma[j] += self.sum_dy_xhat[j] as f32;
            dbeta[j] += self.sum_dy[j] as f32;
        }
        if self.running {
            for dr in d[..m * c].chunks_exact_mut(c) {
                for j in 0..c {
                    dr[j] *= gamma[j] * self.inv_std[j];
                }
            }
            return;
        }
        let inv_n = 1.0 / self.counted.max(1) as f32;
        let rows = rows.filter(|_| self.counted < m);
        let rows_d = d[..m * c].chunks_exact_mut(c).zip(xhat.chunks_exact(c));
        for (r, (dr, xr)) in rows_d.enumerate() {
            let w = if rows.is_none_or(|k| k[r]) {
                inv_n
            } else {
                0.0
            };
            for j in 0..c {
                let (s1, s2) = (self.sum_dy[j] as f32, self.sum_dy_xhat[j] as f32);
                dr[j] = gamma[j] * self.inv_std[j] * (dr[j] - w * (s1 + xr[j] * s2));
            }
        }
    }
}
