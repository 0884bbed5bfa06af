//! Raw torque / motor-current baseline (paper, Sec. V-D: "torque uses raw motor current";
//! supplementary: "raw torque is very noisy, which can be seen from the large, overlapping
//! ranges produced for each terrain").
//!
//! Cost every `window.stride` rows: the mean over those rows of the mean over the profile's
//! `torque_channels` of `|x|` (A for motor currents, N m for joint efforts). On BorealTC this
//! is the per-interval version of the effort reference `(|curL| + |curR|) / 2`. No allocation
//! after `new`.

use crate::profile::Profile;
use crate::source::ScoreSource;
use crate::CoreError;

/// Largest number of torque/current channels (Spot has 12 joints, a 6-wheel rover 6).
const MAX_CHANNELS: usize = 32;

/// Mean absolute torque / current over each stride.
#[derive(Debug, Clone)]
pub struct TorqueSource {
    channels: [usize; MAX_CHANNELS],
    n: usize,
    stride: usize,
    rows_since: usize,
    sum: f64,
}

impl TorqueSource {
    pub fn new(profile: &Profile) -> Result<Self, CoreError> {
        let names = &profile.sources.torque_channels;
        if names.is_empty() || names.len() > MAX_CHANNELS {
            return Err(CoreError::InvalidProfile {
                field: "sources.torque_channels",
                reason: format!("need 1..={MAX_CHANNELS} channels"),
            });
        }
        let mut channels = [0; MAX_CHANNELS];
        for (slot, name) in channels.iter_mut().zip(names) {
            *slot = profile.channel_index(name)?;
        }
        Ok(Self {
            channels,
            n: names.len(),
            stride: profile.window.stride,
            rows_since: 0,
            sum: 0.0,
        })
    }
}

impl ScoreSource for TorqueSource {
    fn name(&self) -> &'static str {
        "torque"
    }

    fn reset(&mut self) {
        self.rows_since = 0;
        self.sum = 0.0;
    }

    fn push_row(&mut self, _t: f64, row: &[f32]) -> Option<f32> {
        let row_mean = self.channels[..self.n]
            .iter()
            .map(|&c| f64::from(row[c].abs()))
            .sum::<f64>()
            / self.n as f64;
        if !row_mean.is_finite() {
            return None;
        }
        self.sum += row_mean;
        self.rows_since += 1;
        if self.rows_since < self.stride {
            return None;
        }
        let cost = (self.sum / self.rows_since as f64) as f32;
        self.rows_since = 0;
        self.sum = 0.0;
        Some(cost)
    }
}
