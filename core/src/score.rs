//! Traversability scores from latents and costs (paper, Sec. III-A, Eq. 2:
//! `P_A = 1/M_A sum_m P_{A,m}`, `T_{S,t} = <P_A, P_t> / (|P_A| |P_t|)`; DESIGN.md "Scores":
//! cosine mapped to `[0, 1]`, then the minimum over a trailing window of 2.5 s (Spot) / 10 s
//! (Husky)).
//!
//! * [`ReferenceLatent`]: the mean latent `P_A` over the reference terrain's windows and
//!   their spread; scores a latent with the profile's metric.
//! * [`cosine_score`]: `(cos(P_A, P_t) + 1) / 2` (the paper's Eq. 2, profile default).
//! * [`distance_score`]: `exp(-|P_t - P_A|^2 / (2 b^2))`, `b` = `score.scale` reference
//!   spreads (profiles opt in with `[score] metric = "distance"`). Why: the KL term centres
//!   the latent of the base data on the origin, and when the reference terrain is most of
//!   that data (the 5-minute reference drive) `P_A` lies near the origin, so the cosine
//!   only tells which side of it a window falls on: every other terrain scores ~0
//!   (BENCHMARKS.md, "Score metric").
//! * [`TrailingMin`]: minimum over the last `window_s` seconds, time passed in, fixed
//!   capacity, O(1) amortised, allocation-free.
//! * [`CostCalibration`]: maps a baseline source's cost (vibration power, traction error,
//!   motor current) to a score in `[0, 1]` against the reference terrain's costs, so that the
//!   baselines go through the same trailing minimum and metrics as the VAE score.
//!
//! ```
//! use cotrate_core::score::{cosine_score, ReferenceLatent, TrailingMin};
//! let mut reference = ReferenceLatent::new(2);
//! reference.push(&[1.0, 0.0]);
//! reference.push(&[1.0, 0.2]);
//! assert_eq!(reference.mean().unwrap(), &[1.0, 0.1]);
//! assert!((reference.spread() - 0.1).abs() < 1e-6); // both windows 0.1 from P_A
//! assert!((cosine_score(&[1.0, 0.0], &[-1.0, 0.0])).abs() < 1e-6);
//! let mut tmin = TrailingMin::new(1.0, 8).unwrap();
//! assert_eq!(tmin.push(0.0, 0.5), 0.5);
//! assert_eq!(tmin.push(0.5, 0.9), 0.5);
//! assert_eq!(tmin.push(1.2, 0.8), 0.8); // 0.5 at t=0 left the window
//! ```

use serde::{Deserialize, Serialize};

use crate::fixed_deque::FixedDeque;
use crate::profile::{Profile, ScoreMetric, ScoreSpec};
use crate::CoreError;

/// `(cos(p_a, p_t) + 1) / 2` in [0, 1], accumulated in f64. A zero vector has no direction:
/// the score is then the neutral 0.5. NaN inputs give NaN.
pub fn cosine_score(p_a: &[f32], p_t: &[f32]) -> f32 {
    debug_assert_eq!(p_a.len(), p_t.len());
    let (mut dot, mut na, mut nt) = (0.0f64, 0.0f64, 0.0f64);
    for (&a, &t) in p_a.iter().zip(p_t) {
        let (a, t) = (f64::from(a), f64::from(t));
        dot += a * t;
        na += a * a;
        nt += t * t;
    }
    if na.is_nan() || nt.is_nan() {
        return f32::NAN;
    }
    if na == 0.0 || nt == 0.0 {
        return 0.5;
    }
    let cos = (dot / (na.sqrt() * nt.sqrt())).clamp(-1.0, 1.0);
    ((cos + 1.0) / 2.0) as f32
}

/// `exp(-|p_t - p_a|^2 / (2 bandwidth^2))` in [0, 1]: 1 at the reference, 0.61 one
/// bandwidth away, accumulated in f64. A bandwidth <= 0 is floored at 1e-6. NaN inputs give
/// NaN.
pub fn distance_score(p_a: &[f32], bandwidth: f32, p_t: &[f32]) -> f32 {
    debug_assert_eq!(p_a.len(), p_t.len());
    let d2: f64 = p_a
        .iter()
        .zip(p_t)
        .map(|(&a, &t)| (f64::from(t) - f64::from(a)).powi(2))
        .sum();
    let bw = f64::from(bandwidth).max(1e-6);
    (-d2 / (2.0 * bw * bw)).exp() as f32
}

/// The reference terrain in latent space: `P_A`, the mean latent over its windows, and
/// their spread (RMS distance to `P_A`), accumulated window by window. It scores a latent
/// with the profile's [`ScoreSpec`]: the paper's cosine, or the distance kernel whose
/// bandwidth is `scale` spreads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceLatent {
    sum: Vec<f64>,
    sum_sq: f64,
    count: u64,
    mean: Vec<f32>,
    spread: f32,
}

impl ReferenceLatent {
    /// An empty reference of latent size L.
    pub fn new(latent: usize) -> Self {
        Self {
            sum: vec![0.0; latent],
            sum_sq: 0.0,
            count: 0,
            mean: vec![0.0; latent],
            spread: 0.0,
        }
    }

    /// A reference with a given mean and spread (e.g. commanded at runtime), count 1.
    pub fn from_mean(mean: &[f32], spread: f32) -> Self {
        let mut r = Self::new(mean.len());
        r.push(mean);
        r.spread = spread.max(0.0);
        r
    }

    pub fn latent(&self) -> usize {
        self.sum.len()
    }

    /// Windows accumulated (M_A).
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Adds the latent mean `P_{A,m}` of one reference window (length L, panics otherwise).
    /// Non-finite latents are ignored (returns false).
    pub fn push(&mut self, latent: &[f32]) -> bool {
        assert_eq!(
            latent.len(),
            self.sum.len(),
            "ReferenceLatent::push: latent length"
        );
        if !latent.iter().all(|x| x.is_finite()) {
            return false;
        }
        self.count += 1;
        let n = self.count as f64;
        let mut mean_sq = 0.0f64;
        for ((s, m), &x) in self.sum.iter_mut().zip(&mut self.mean).zip(latent) {
            let x = f64::from(x);
            *s += x;
            self.sum_sq += x * x;
            let mean = *s / n;
            mean_sq += mean * mean;
            *m = mean as f32;
        }
        // E|z - m|^2 = E|z|^2 - |m|^2.
        self.spread = (self.sum_sq / n - mean_sq).max(0.0).sqrt() as f32;
        true
    }

    /// Copy `other` into `self` without allocating (same latent size, panics otherwise).
    pub fn copy_from(&mut self, other: &ReferenceLatent) {
        self.sum.copy_from_slice(&other.sum);
        self.mean.copy_from_slice(&other.mean);
        self.sum_sq = other.sum_sq;
        self.count = other.count;
        self.spread = other.spread;
    }

    /// Forget all windows (a new reference terrain).
    pub fn clear(&mut self) {
        self.sum.iter_mut().for_each(|s| *s = 0.0);
        self.mean.iter_mut().for_each(|m| *m = 0.0);
        self.sum_sq = 0.0;
        self.count = 0;
        self.spread = 0.0;
    }

    /// `P_A`, once at least one window was added.
    pub fn mean(&self) -> Option<&[f32]> {
        (self.count > 0).then_some(self.mean.as_slice())
    }

    /// RMS distance of the reference windows' latents to `P_A` (0 before any window).
    pub fn spread(&self) -> f32 {
        self.spread
    }

    /// `T_S` of latent `p_t` (before the trailing minimum), once the reference is set.
    pub fn score(&self, spec: &ScoreSpec, p_t: &[f32]) -> Option<f32> {
        let p_a = self.mean()?;
        Some(match spec.metric {
            ScoreMetric::Cosine => cosine_score(p_a, p_t),
            ScoreMetric::Distance => distance_score(p_a, spec.scale as f32 * self.spread, p_t),
        })
    }
}

/// Minimum of the values pushed within the trailing `window_s` seconds (inclusive:
/// `t_i >= t - window_s`), by a monotonic deque of fixed capacity.
///
/// Time is an argument; a time earlier than the previous one is treated as equal to it.
/// NaN values are not inserted (the current minimum is returned). The deque holds at most
/// `capacity` entries; if more than `capacity` pushes fall inside the window with rising
/// values, the oldest entry is evicted early and counted in [`TrailingMin::overflows`]
/// (size the capacity as `window_s * push rate + 2`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrailingMin {
    window_s: f64,
    deque: FixedDeque<(f64, f32)>,
    last_t: f64,
    overflows: u64,
}

impl TrailingMin {
    pub fn new(window_s: f64, capacity: usize) -> Result<Self, CoreError> {
        if !(window_s.is_finite() && window_s >= 0.0) {
            return Err(CoreError::InvalidProfile {
                field: "trailing_min_s",
                reason: "must be finite and >= 0".into(),
            });
        }
        Ok(Self {
            window_s,
            deque: FixedDeque::new(capacity.max(1)),
            last_t: f64::NEG_INFINITY,
            overflows: 0,
        })
    }

    /// The profile's trailing window: `trailing_min_s`, sized for one score per
    /// `window.stride` grid rows (the one capacity rule; the executive and every
    /// `score-eval` source use it).
    pub fn for_profile(profile: &Profile) -> Result<Self, CoreError> {
        Self::new(profile.trailing_min_s, Self::profile_capacity(profile))
    }

    /// Scores that fall inside the profile's trailing window, plus a margin of 4 for
    /// stamps that do not land exactly on the grid.
    pub fn profile_capacity(profile: &Profile) -> usize {
        let scores_per_s = profile.window.base_rate_hz / profile.window.stride as f64;
        (profile.trailing_min_s * scores_per_s).ceil() as usize + 4
    }

    pub fn window_s(&self) -> f64 {
        self.window_s
    }

    /// Entries evicted early because the deque was full.
    pub fn overflows(&self) -> u64 {
        self.overflows
    }

    pub fn reset(&mut self) {
        self.deque.clear();
        self.last_t = f64::NEG_INFINITY;
    }

    /// Current minimum over the window ending at the last push time.
    pub fn current(&self) -> Option<f32> {
        self.deque.front().map(|(_, v)| v)
    }

    /// Pushes `(t, value)` and returns the trailing minimum (NaN only while nothing valid was
    /// pushed in the window).
    pub fn push(&mut self, t: f64, value: f32) -> f32 {
        if t.is_nan() {
            return self.current().unwrap_or(f32::NAN);
        }
        let t = t.max(self.last_t);
        self.last_t = t;
        while self
            .deque
            .front()
            .is_some_and(|(ti, _)| ti < t - self.window_s)
        {
            self.deque.pop_front();
        }
        if !value.is_nan() {
            while self.deque.back().is_some_and(|(_, v)| v >= value) {
                self.deque.pop_back();
            }
            if self.deque.is_full() {
                self.deque.pop_front();
                self.overflows += 1;
            }
            // Cannot fail: there is room after the eviction above.
            let _ = self.deque.push_back((t, value));
        }
        self.current().unwrap_or(f32::NAN)
    }
}

/// Cost -> score calibration of a baseline source against the reference terrain A.
///
/// `score(c) = exp(-ln 2 * max(c - median_A, 0) / scale_A) = 2^(-(c - median_A)/scale_A)`:
/// costs at or below the reference's median are fully traversable (1), and every further
/// `scale_A` of cost halves the score. `median_A` is the median of the reference costs and
/// `scale_A` their robust standard deviation (1.4826 x median absolute deviation), floored at
/// 10% of `|median_A|` so that a very steady reference does not make every other terrain 0.
/// So "one reference-noise unit harder than usual" reads as half as traversable: the map is
/// unit-free, monotone, robust to outliers in the reference, and the same for all sources.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostCalibration {
    pub median: f32,
    pub scale: f32,
}

impl CostCalibration {
    /// Smallest scale, relative to `|median|`, and absolute.
    pub const MIN_RELATIVE_SCALE: f32 = 0.1;
    pub const MIN_SCALE: f32 = 1e-9;

    pub fn from_parts(median: f32, scale: f32) -> Self {
        Self {
            median,
            scale: scale.max(Self::MIN_SCALE),
        }
    }

    /// Fits on the reference terrain's costs (non-finite costs ignored). Copies the input.
    pub fn fit(reference_costs: &[f32]) -> Result<Self, CoreError> {
        let mut costs = reference_costs.to_vec();
        Self::fit_in_place(&mut costs)
    }

    /// Fits reusing `costs` as scratch (its content is destroyed); allocation-free.
    pub fn fit_in_place(costs: &mut [f32]) -> Result<Self, CoreError> {
        let mut n = 0;
        for i in 0..costs.len() {
            if costs[i].is_finite() {
                costs[n] = costs[i];
                n += 1;
            }
        }
        let costs = &mut costs[..n];
        if costs.is_empty() {
            return Err(CoreError::NotEnoughData {
                what: "cost calibration reference",
                have: 0,
                need: 1,
            });
        }
        let median = median_in_place(costs);
        costs.iter_mut().for_each(|c| *c = (*c - median).abs());
        let mad = median_in_place(costs);
        let scale = (1.4826 * mad).max(Self::MIN_RELATIVE_SCALE * median.abs());
        Ok(Self::from_parts(median, scale))
    }

    /// Traversability score in [0, 1] of one cost (NaN stays NaN).
    pub fn score(&self, cost: f32) -> f32 {
        if cost.is_nan() {
            return f32::NAN;
        }
        let excess = (cost - self.median).max(0.0) / self.scale;
        (-std::f32::consts::LN_2 * excess).exp()
    }
}

/// Median of finite values (sorts `xs`).
fn median_in_place(xs: &mut [f32]) -> f32 {
    xs.sort_unstable_by(f32::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

#[cfg(test)]
#[path = "score_tests.rs"]
mod tests;
