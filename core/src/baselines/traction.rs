//! TractionSource baseline as in Wild Visual Navigation (paper, Sec. V-D: "traction follows WVN",
//! Frey et al. 2023; WVN's `SupervisionGenerator.update_velocity_tracking`): the
//! velocity-tracking error between commanded and measured motion, smoothed by a 1-D Kalman
//! filter with Huber outlier down-weighting, mapped to a traversability by a falling sigmoid.
//!
//! Per synchronised row:
//! 1. error `e`, by the profile's [`TractionSpec`]:
//!    `Twist`: `|measured - commanded|_2` over the paired components (WVN uses the mean of
//!    squares; the norm keeps the unit of a velocity, m/s or rad/s);
//!    `SkidYaw`: `|(v_right - v_left) / track - gyro_z|` (yaw rate the wheels claim vs the
//!    yaw rate the IMU measures: skid-steer slip). Divided by `error_scale`.
//! 2. Kalman filter on a random-walk state `x`: `P- = P + Q`, `S = P- + R`, innovation
//!    `r = e - x`; Huber weight `w = min(1, delta / (|r| / sqrt S))`; `K = w P- / S`,
//!    `x += K r`, `P = (1 - K) P-`. A spike far outside the innovation's spread moves the
//!    state only `delta` standard deviations' worth.
//! 3. `traversability = clamp(sigmoid(-slope (x - cutoff)), 0.001, 1)` (WVN's form).
//!
//! The cost returned every `window.stride` rows is the mean of `1 - traversability` over
//! those rows (>= 0). Filter constants are per base-rate row; defaults are WVN's deployed
//! values (Q = 0.1, R = 10, delta = 0.5), the sigmoid puts half traversability at a 0.5 m/s
//! (rad/s) tracking error. No allocation after `new`.

use crate::profile::{Profile, TractionSpec};
use crate::source::ScoreSource;
use crate::CoreError;

/// Filter and sigmoid constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TractionParams {
    pub process_cov: f64,
    pub meas_cov: f64,
    /// Huber threshold on the normalised innovation; `f64::INFINITY` disables rejection.
    pub huber_delta: f64,
    pub sigmoid_slope: f64,
    pub sigmoid_cutoff: f64,
    /// The error is divided by this (WVN's `max_velocity`).
    pub error_scale: f64,
}

impl Default for TractionParams {
    fn default() -> Self {
        Self {
            process_cov: 0.1,
            meas_cov: 10.0,
            huber_delta: 0.5,
            sigmoid_slope: 10.0,
            sigmoid_cutoff: 0.5,
            error_scale: 1.0,
        }
    }
}

/// Largest number of commanded/measured component pairs (a twist has 6).
const MAX_PAIRS: usize = 6;

#[derive(Debug, Clone, Copy)]
enum ErrorModel {
    Twist {
        pairs: [(usize, usize); MAX_PAIRS],
        n: usize,
    },
    SkidYaw {
        left: usize,
        right: usize,
        gyro_z: usize,
        track_m: f64,
    },
}

/// WVN velocity-tracking traversability as a cost source.
#[derive(Debug, Clone)]
pub struct TractionSource {
    model: ErrorModel,
    params: TractionParams,
    stride: usize,
    state: f64,
    cov: f64,
    rows_since: usize,
    cost_sum: f64,
    last_error: f64,
    last_traversability: f64,
}

impl TractionSource {
    /// Initial state and covariance, as WVN.
    const INITIAL_COV: f64 = 0.1;

    pub fn new(profile: &Profile) -> Result<Self, CoreError> {
        Self::with_params(profile, TractionParams::default())
    }

    pub fn with_params(profile: &Profile, params: TractionParams) -> Result<Self, CoreError> {
        let bad = |reason: &str| CoreError::InvalidProfile {
            field: "sources.traction",
            reason: reason.into(),
        };
        let model = match &profile.sources.traction {
            None => return Err(bad("the profile has no traction spec")),
            Some(TractionSpec::Twist {
                commanded,
                measured,
            }) => {
                if commanded.len() != measured.len()
                    || commanded.is_empty()
                    || commanded.len() > MAX_PAIRS
                {
                    return Err(bad("1..=6 commanded/measured pairs"));
                }
                let mut pairs = [(0, 0); MAX_PAIRS];
                for (i, (c, m)) in commanded.iter().zip(measured).enumerate() {
                    pairs[i] = (profile.channel_index(c)?, profile.channel_index(m)?);
                }
                ErrorModel::Twist {
                    pairs,
                    n: commanded.len(),
                }
            }
            Some(TractionSpec::SkidYaw {
                left,
                right,
                track_m,
                gyro_z,
            }) => ErrorModel::SkidYaw {
                left: profile.channel_index(left)?,
                right: profile.channel_index(right)?,
                gyro_z: profile.channel_index(gyro_z)?,
                track_m: *track_m,
            },
        };
        let p = params;
        let positive = [p.process_cov, p.meas_cov, p.huber_delta, p.error_scale];
        if positive.iter().any(|x| x.is_nan() || *x <= 0.0)
            || !p.sigmoid_slope.is_finite()
            || !p.sigmoid_cutoff.is_finite()
        {
            return Err(bad("traction parameters must be > 0 and finite"));
        }
        Ok(Self {
            model,
            params,
            stride: profile.window.stride,
            state: 0.0,
            cov: Self::INITIAL_COV,
            rows_since: 0,
            cost_sum: 0.0,
            last_error: 0.0,
            last_traversability: 1.0,
        })
    }

    /// Raw (scaled) tracking error of the last row.
    pub fn last_error(&self) -> f64 {
        self.last_error
    }

    /// Kalman-filtered error.
    pub fn filtered_error(&self) -> f64 {
        self.state
    }

    /// WVN traversability of the last row, in [0.001, 1].
    pub fn traversability(&self) -> f32 {
        self.last_traversability as f32
    }

    fn tracking_error(&self, row: &[f32]) -> f64 {
        match self.model {
            ErrorModel::Twist { pairs, n } => pairs[..n]
                .iter()
                .map(|&(c, m)| (f64::from(row[m]) - f64::from(row[c])).powi(2))
                .sum::<f64>()
                .sqrt(),
            ErrorModel::SkidYaw {
                left,
                right,
                gyro_z,
                track_m,
            } => {
                let wheel_yaw = (f64::from(row[right]) - f64::from(row[left])) / track_m;
                (wheel_yaw - f64::from(row[gyro_z])).abs()
            }
        }
    }

    fn filter(&mut self, z: f64) {
        let p = &self.params;
        let p_pred = self.cov + p.process_cov;
        let s = p_pred + p.meas_cov;
        let innovation = z - self.state;
        let normalised = innovation.abs() / s.sqrt();
        let weight = if normalised <= p.huber_delta {
            1.0
        } else {
            p.huber_delta / normalised
        };
        let gain = weight * p_pred / s;
        self.state += gain * innovation;
        self.cov = (1.0 - gain) * p_pred;
    }
}

impl ScoreSource for TractionSource {
    fn name(&self) -> &'static str {
        "traction"
    }

    fn reset(&mut self) {
        self.state = 0.0;
        self.cov = Self::INITIAL_COV;
        self.rows_since = 0;
        self.cost_sum = 0.0;
        self.last_error = 0.0;
        self.last_traversability = 1.0;
    }

    fn push_row(&mut self, _t: f64, row: &[f32]) -> Option<f32> {
        let e = self.tracking_error(row) / self.params.error_scale;
        if !e.is_finite() {
            return None;
        }
        self.last_error = e;
        self.filter(e);
        let p = &self.params;
        let z = -p.sigmoid_slope * (self.state - p.sigmoid_cutoff);
        self.last_traversability = (1.0 / (1.0 + (-z).exp())).clamp(0.001, 1.0);
        self.cost_sum += 1.0 - self.last_traversability;
        self.rows_since += 1;
        if self.rows_since < self.stride {
            return None;
        }
        let cost = (self.cost_sum / self.rows_since as f64) as f32;
        self.rows_since = 0;
        self.cost_sum = 0.0;
        Some(cost.max(0.0))
    }
}
