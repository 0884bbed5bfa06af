//! The feature buffers of continual learning (paper, "Continual Terrain Learning":
//! "incoming visual terrain features are first stored in `B^T`. After a fixed time interval
//! `t_b`, we update `B^R` as `B^R_new = FPS(B^R_old u B^T)`. Then, we perform a forward pass
//! through our decoder and save their correlating current predictions `F^{B_R}`").
//!
//! [`FeatureReplay`] owns `B^T` (labelled backbone features, `temp_features` of them),
//! `B^R` (`replay_features`) and the stored head outputs for `B^R`, all preallocated, so the
//! whole buffer is bounded in bytes ([`FeatureReplay::bytes`]). Furthest-point sampling is
//! deterministic: it starts from the oldest `B^R` feature (or the first `B^T` one) and adds
//! the point furthest (squared Euclidean) from those chosen, ties to the lower index.
//! A full `B^T` drops further features and counts them.

use crate::vision::VisionConfig;
use crate::CoreError;

/// `B^T`, `B^R` and the stored outputs `F^{B_R}`.
#[derive(Debug, Clone)]
pub struct FeatureReplay {
    dim: usize,
    channels: usize,
    temp: Vec<f32>,
    temp_len: usize,
    replay: Vec<f32>,
    replay_len: usize,
    targets: Vec<f32>,
    pool: Vec<f32>,
    min_dist: Vec<f32>,
    dropped: u64,
}

impl FeatureReplay {
    /// Buffers for `dim`-wide backbone features and `channels`-wide head outputs.
    pub fn new(
        cfg: &VisionConfig,
        dim: usize,
        channels: usize,
    ) -> Result<FeatureReplay, CoreError> {
        cfg.validate()?;
        if dim == 0 || channels == 0 {
            return Err(CoreError::Shape {
                what: "replay feature width",
                expected: 1,
                got: 0,
            });
        }
        let (t, r) = (cfg.temp_features, cfg.replay_features);
        Ok(FeatureReplay {
            dim,
            channels,
            temp: vec![0.0; t * dim],
            temp_len: 0,
            replay: vec![0.0; r * dim],
            replay_len: 0,
            targets: vec![0.0; r * channels],
            pool: vec![0.0; (t + r) * dim],
            min_dist: vec![0.0; t + r],
            dropped: 0,
        })
    }

    /// Bytes held by all buffers (fixed at `new`).
    pub fn bytes(&self) -> usize {
        4 * (self.temp.len()
            + self.replay.len()
            + self.targets.len()
            + self.pool.len()
            + self.min_dist.len())
    }

    /// Features dropped because `B^T` was full (or non-finite).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    pub fn temp_len(&self) -> usize {
        self.temp_len
    }

    /// `B^R`: `[len][D]`.
    pub fn replay_features(&self) -> &[f32] {
        &self.replay[..self.replay_len * self.dim]
    }

    /// `F^{B_R}`: `[len][C]`, stored by the caller right after [`FeatureReplay::update`].
    pub fn targets(&self) -> &[f32] {
        &self.targets[..self.replay_len * self.channels]
    }

    pub fn targets_mut(&mut self) -> &mut [f32] {
        &mut self.targets[..self.replay_len * self.channels]
    }

    /// Adds one labelled backbone feature to `B^T`; `false` (counted) if full or non-finite.
    pub fn push_temp(&mut self, feature: &[f32]) -> Result<bool, CoreError> {
        if feature.len() != self.dim {
            return Err(CoreError::Shape {
                what: "replay feature",
                expected: self.dim,
                got: feature.len(),
            });
        }
        if self.temp_len * self.dim == self.temp.len() || !feature.iter().all(|v| v.is_finite()) {
            self.dropped += 1;
            return Ok(false);
        }
        let d = self.dim;
        self.temp[self.temp_len * d..(self.temp_len + 1) * d].copy_from_slice(feature);
        self.temp_len += 1;
        Ok(true)
    }

    /// `B^R = FPS(B^R u B^T)`, then empties `B^T`; returns `|B^R|`. The stored outputs of
    /// the new `B^R` are stale until the caller writes them ([`FeatureReplay::targets_mut`]).
    pub fn update(&mut self) -> usize {
        let d = self.dim;
        let (r, t) = (self.replay_len * d, self.temp_len * d);
        self.pool[..r].copy_from_slice(&self.replay[..r]);
        self.pool[r..r + t].copy_from_slice(&self.temp[..t]);
        let n = self.replay_len + self.temp_len;
        let keep = n.min(self.replay.len() / d);
        self.min_dist[..n].fill(f32::INFINITY);
        let mut chosen = 0;
        for slot in 0..keep {
            self.replay[slot * d..(slot + 1) * d]
                .copy_from_slice(&self.pool[chosen * d..(chosen + 1) * d]);
            let (pool, min_dist) = (&self.pool, &mut self.min_dist);
            let c = &pool[chosen * d..(chosen + 1) * d];
            let mut best = (f32::NEG_INFINITY, 0);
            for (i, m) in min_dist[..n].iter_mut().enumerate() {
                let p = &pool[i * d..(i + 1) * d];
                let dist: f32 = p.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
                *m = m.min(dist);
                if *m > best.0 {
                    best = (*m, i);
                }
            }
            chosen = best.1;
        }
        self.replay_len = keep;
        self.temp_len = 0;
        keep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vision_furthest_point_sampling_keeps_one_feature_per_cluster() {
        let cfg = VisionConfig {
            replay_features: 3,
            temp_features: 7,
            ..VisionConfig::default()
        };
        let mut replay = FeatureReplay::new(&cfg, 2, 4).unwrap();
        assert_eq!(replay.bytes(), 4 * (7 * 2 + 3 * 2 + 3 * 4 + 10 * 2 + 10));
        // Three tight clusters at (0, 0), (10, 0), (0, 10).
        let points = [
            [0.0, 0.0],
            [0.1, 0.0],
            [10.0, 0.1],
            [0.0, 0.1],
            [9.9, 0.0],
            [0.1, 10.0],
            [0.0, 9.9],
        ];
        for p in &points {
            assert!(replay.push_temp(p).unwrap());
        }
        assert!(!replay.push_temp(&[1.0, 1.0]).unwrap(), "B^T is full");
        assert!(replay.push_temp(&[1.0]).is_err());
        assert_eq!(replay.dropped(), 1);
        assert_eq!(replay.update(), 3);
        assert_eq!(replay.temp_len(), 0);
        let mut kept: Vec<[i32; 2]> = replay
            .replay_features()
            .chunks(2)
            .map(|p| [(p[0] / 5.0).round() as i32, (p[1] / 5.0).round() as i32])
            .collect();
        kept.sort();
        assert_eq!(kept, [[0, 0], [0, 2], [2, 0]]);
        // A distant new feature enters B^R (FPS keeps the spread; B^R stays at 3).
        replay.push_temp(&[-10.0, -10.0]).unwrap();
        assert_eq!(replay.update(), 3);
        assert!(replay
            .replay_features()
            .chunks(2)
            .any(|p| p == [-10.0, -10.0]));
        assert_eq!(replay.targets().len(), 12);
    }
}
