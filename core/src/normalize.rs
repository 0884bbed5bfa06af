//! Running per-channel normalisation of the synchronised rows (`docs/architecture.md`, "Data
//! path": channels are normalised with running statistics frozen after base training; the paper's
//! Sec. III-A feeds the frames `X_t` to the score VAE, whose channels differ in units by
//! orders of magnitude: rad/s, m/s^2, A, m/s).
//!
//! [`RunningNorm`] keeps Welford mean / M2 per channel in f64. Until [`RunningNorm::freeze`]
//! every [`RunningNorm::update`] moves the statistics; after it they are fixed, so that the
//! VAE's input distribution stops drifting once base training is done (online learning then
//! sees new terrains in the base terrains' units). `apply` maps `x -> (x - mean) / std` with
//! the population standard deviation; a channel whose std is below [`MIN_STD`] (constant so
//! far) is only centred. Serialisable for checkpoints. No allocation after `new`.
//!
//! ```
//! use cotrate_core::normalize::RunningNorm;
//! let mut norm = RunningNorm::new(1);
//! for x in [1.0f32, 2.0, 3.0] { norm.update(&[x]); }
//! norm.freeze();
//! let mut y = [0.0f32];
//! norm.apply(&[3.0], &mut y);
//! assert!((y[0] - 1.2247449).abs() < 1e-6); // (3 - 2) / sqrt(2/3)
//! ```

use serde::{Deserialize, Serialize};

/// Standard deviations below this are treated as zero (channel only centred).
pub const MIN_STD: f64 = 1e-8;

/// Per-channel running mean and variance with a freeze switch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningNorm {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
    frozen: bool,
    /// f32 copies of `mean` and `1/std`, refreshed on every update, used by `apply`.
    shift: Vec<f32>,
    inv_scale: Vec<f32>,
}

impl RunningNorm {
    /// Identity normalisation over `channels` channels (no data yet).
    pub fn new(channels: usize) -> Self {
        Self {
            count: 0,
            mean: vec![0.0; channels],
            m2: vec![0.0; channels],
            frozen: false,
            shift: vec![0.0; channels],
            inv_scale: vec![1.0; channels],
        }
    }

    pub fn channels(&self) -> usize {
        self.mean.len()
    }

    /// Rows accumulated.
    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Stop updating (end of base training).
    pub fn freeze(&mut self) {
        self.frozen = true;
    }

    /// Resume updating (explicit re-calibration).
    pub fn unfreeze(&mut self) {
        self.frozen = false;
    }

    /// Adds one row (length S, panics otherwise). Returns false, changing nothing, when frozen
    /// or when the row holds a non-finite value.
    pub fn update(&mut self, row: &[f32]) -> bool {
        assert_eq!(
            row.len(),
            self.mean.len(),
            "RunningNorm::update: row length"
        );
        if self.frozen || !row.iter().all(|x| x.is_finite()) {
            return false;
        }
        self.count += 1;
        let n = self.count as f64;
        for (c, &x) in row.iter().enumerate() {
            let x = f64::from(x);
            let delta = x - self.mean[c];
            self.mean[c] += delta / n;
            self.m2[c] += delta * (x - self.mean[c]);
            self.shift[c] = self.mean[c] as f32;
            let std = (self.m2[c] / n).sqrt();
            self.inv_scale[c] = if std < MIN_STD {
                1.0
            } else {
                (1.0 / std) as f32
            };
        }
        true
    }

    /// Running mean per channel.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Population standard deviation of channel `c` (0 before any data).
    pub fn std(&self, c: usize) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.m2[c] / self.count as f64).sqrt()
        }
    }

    /// `row_out = (row_in - mean) / std`, both of length S (panics otherwise).
    pub fn apply(&self, row_in: &[f32], row_out: &mut [f32]) {
        assert!(row_in.len() == self.shift.len() && row_out.len() == self.shift.len());
        for (((o, &x), &m), &k) in row_out
            .iter_mut()
            .zip(row_in)
            .zip(&self.shift)
            .zip(&self.inv_scale)
        {
            *o = (x - m) * k;
        }
    }

    /// Normalises a row-major window (`len` a multiple of S, panics otherwise) in place.
    pub fn apply_in_place(&self, window: &mut [f32]) {
        let s = self.shift.len();
        assert!(
            s > 0 && window.len().is_multiple_of(s),
            "RunningNorm::apply_in_place: length"
        );
        for row in window.chunks_exact_mut(s) {
            for ((x, &m), &k) in row.iter_mut().zip(&self.shift).zip(&self.inv_scale) {
                *x = (*x - m) * k;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RunningNorm;

    #[test]
    fn matches_two_pass_statistics_and_freezes() {
        let rows: Vec<[f32; 3]> = (0..500)
            .map(|i| [i as f32 * 0.1, 1000.0 + (i as f32 * 0.37).sin(), 5.0])
            .collect();
        let mut norm = RunningNorm::new(3);
        for r in &rows {
            assert!(norm.update(r));
        }
        for c in 0..3 {
            let n = rows.len() as f64;
            let mean = rows.iter().map(|r| f64::from(r[c])).sum::<f64>() / n;
            let var = rows
                .iter()
                .map(|r| (f64::from(r[c]) - mean).powi(2))
                .sum::<f64>()
                / n;
            assert!((norm.mean()[c] - mean).abs() < 1e-9 * (1.0 + mean.abs()));
            assert!((norm.std(c) - var.sqrt()).abs() < 1e-9 * (1.0 + var.sqrt()));
        }
        norm.freeze();
        let before = norm.clone();
        assert!(!norm.update(&[1e6, 1e6, 1e6]));
        assert_eq!(norm, before);
        assert!(!{
            norm.unfreeze();
            norm.update(&[f32::NAN, 0.0, 0.0])
        });

        // Normalised rows have zero mean / unit std; the constant channel is only centred.
        let mut window: Vec<f32> = rows.iter().flatten().copied().collect();
        before.apply_in_place(&mut window);
        for c in 0..2 {
            let col: Vec<f64> = window.chunks(3).map(|r| f64::from(r[c])).collect();
            let m = col.iter().sum::<f64>() / col.len() as f64;
            let v = col.iter().map(|x| (x - m).powi(2)).sum::<f64>() / col.len() as f64;
            assert!(
                m.abs() < 1e-3 && (v - 1.0).abs() < 1e-3,
                "c={c} m={m} v={v}"
            );
        }
        assert!(window.chunks(3).all(|r| r[2] == 0.0));
        let mut out = [0.0; 3];
        before.apply(&rows[7], &mut out);
        assert_eq!(&out[..], &window[21..24]);
    }

    #[test]
    fn new_norm_is_identity() {
        let norm = RunningNorm::new(2);
        let mut out = [0.0; 2];
        norm.apply(&[3.0, -4.0], &mut out);
        assert_eq!(out, [3.0, -4.0]);
    }
}
