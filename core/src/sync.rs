//! Channel synchronisation onto the uniform base-rate grid (paper, Sec. III-A "Traversability
//! score (T_S)": "we first temporally align sensor readings ... and linearly interpolate
//! lower-frequency sensors").
//!
//! [`ChannelSync`] takes per-channel timestamped scalar samples ([`ChannelSync::push`]) and
//! emits rows of S values on the grid `g_k = k / base_rate_hz` ([`ChannelSync::pop_row`]).
//! Storage (one fixed-capacity sample queue per channel) is allocated in `new`; `push` and
//! `pop_row` never allocate.
//!
//! # Semantics
//!
//! * **Accepted samples.** A sample is dropped and counted ([`DropCounters`]) when its channel
//!   index is out of range, its time or value is NaN/inf, its time is not strictly later than
//!   the previous accepted sample of the same channel ("time backwards", equal times
//!   included), or the channel's queue is full. Dropped samples change nothing else: good data
//!   around them is kept.
//! * **Grid start.** The first row is at the first grid time at or after the moment every
//!   channel has a sample: `k0 = ceil(max_c first_c * base_rate)`. If some channel has still
//!   produced nothing when the newest time seen on any channel is more than `hold_limit_s`
//!   past the earliest first sample, the grid starts at that earliest first sample instead and
//!   the rows are invalid until the missing channel appears (value 0.0 before its first
//!   sample). So a missing channel delays rows by the hold limit, then yields invalid rows.
//! * **Row emission.** A row at `g` is emitted once `g` is not past the newest time seen on
//!   any channel, and every channel either has a sample at or after `g` or is *silent*: its
//!   last sample is more than `hold_limit_s` older than the newest time seen on any channel
//!   (this assumes cross-channel delivery lag below the hold limit, true for time-ordered logs).
//! * **Values.** With samples `a <= g <= b` bracketing `g`: if `b.t - a.t <= hold_limit_s`
//!   the value is the linear interpolation (exact for lower-rate channels and for short gaps);
//!   otherwise it is a gap and `a`'s value is held. A held value (gap, or silent channel) keeps
//!   the row valid while `g - a.t <= hold_limit_s`; beyond that the row is marked invalid.
//!   Times within `1e-4` grid periods of `g` count as exactly at `g`.
//! * **End of data.** Rows after the last sample of the slowest channel stay pending until
//!   that channel delivers or goes silent (then they come out held, invalid beyond the hold
//!   limit); [`sync_streams`] ends where the data does.
//!
//! The caller must pop rows after pushing (a cycle drains its input, then pops until `None`);
//! queues only shrink when rows are emitted. Queue capacity from a profile covers twice the
//! hold limit plus the slowest channel's period at the fastest channel's rate.
//!
//! ```
//! use cotrate_core::sync::ChannelSync;
//! let mut sync = ChannelSync::with_capacity(2, 10.0, 1.0, 64).unwrap();
//! for i in 0..=10 {
//!     let t = i as f64 * 0.1;
//!     sync.push(0, t, t as f32).unwrap(); // 10 Hz
//!     if i % 5 == 0 { sync.push(1, t, 2.0 * t as f32).unwrap(); } // 2 Hz
//! }
//! let mut row = [0.0f32; 2];
//! let meta = sync.pop_row(&mut row).unwrap();
//! assert_eq!((meta.t, meta.valid), (0.0, true));
//! let meta = sync.pop_row(&mut row).unwrap(); // g = 0.1: channel 1 interpolated
//! assert!(meta.valid && (row[1] - 0.2).abs() < 1e-6);
//! ```

use crate::fixed_deque::FixedDeque;
use crate::profile::Profile;
use crate::CoreError;

/// Fraction of a grid period within which two times are considered equal.
const TIME_EPS_PERIODS: f64 = 1e-4;

/// Why a sample was rejected by [`ChannelSync::push`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleDrop {
    /// Channel index not below `n_channels`.
    UnknownChannel,
    /// Time or value is NaN or infinite.
    NonFinite,
    /// Time not strictly after the channel's previous accepted sample.
    TimeBackwards,
    /// The channel's queue is full (rows are not being popped, or a channel is far behind).
    QueueFull,
}

/// Drop counters by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DropCounters {
    pub unknown_channel: u64,
    pub non_finite: u64,
    pub time_backwards: u64,
    pub queue_full: u64,
}

impl DropCounters {
    pub fn total(&self) -> u64 {
        self.unknown_channel + self.non_finite + self.time_backwards + self.queue_full
    }

    fn count(&mut self, reason: SampleDrop) {
        match reason {
            SampleDrop::UnknownChannel => self.unknown_channel += 1,
            SampleDrop::NonFinite => self.non_finite += 1,
            SampleDrop::TimeBackwards => self.time_backwards += 1,
            SampleDrop::QueueFull => self.queue_full += 1,
        }
    }
}

/// Time and validity of an emitted row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowMeta {
    /// Grid time, seconds (same clock as the pushed samples).
    pub t: f64,
    /// False if any channel was held past the hold limit or has no data yet.
    pub valid: bool,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Sample {
    t: f64,
    v: f32,
}

/// Resamples per-channel scalar streams onto the uniform base-rate grid. See the module docs.
/// Serialisable so checkpoints can carry the executive's in-flight samples.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ChannelSync {
    period: f64,
    hold_limit: f64,
    eps: f64,
    queues: Vec<FixedDeque<Sample>>,
    next_k: Option<i64>,
    now: f64,
    drops: DropCounters,
}

impl ChannelSync {
    /// Sync for a profile's channels, grid rate and hold limit; queue capacity sized from the
    /// channels' nominal rates (see module docs).
    pub fn new(profile: &Profile) -> Result<Self, CoreError> {
        let rates = profile.channels.iter().map(|c| c.rate_hz);
        let max_rate = rates.clone().fold(profile.window.base_rate_hz, f64::max);
        let min_rate = rates.fold(f64::INFINITY, f64::min);
        let span = profile.window.hold_limit_s + 1.0 / min_rate + 2.0 / profile.window.base_rate_hz;
        let capacity = (2.0 * span * max_rate).ceil() as usize + 16;
        Self::with_capacity(
            profile.s(),
            profile.window.base_rate_hz,
            profile.window.hold_limit_s,
            capacity,
        )
    }

    /// Sync with explicit shape: `capacity` samples per channel queue (at least 2).
    pub fn with_capacity(
        n_channels: usize,
        base_rate_hz: f64,
        hold_limit_s: f64,
        capacity: usize,
    ) -> Result<Self, CoreError> {
        let bad = |field, reason: &str| CoreError::InvalidProfile {
            field,
            reason: reason.into(),
        };
        if n_channels == 0 {
            return Err(bad("channels", "at least one channel"));
        }
        if !(base_rate_hz.is_finite() && base_rate_hz > 0.0) {
            return Err(bad("window.base_rate_hz", "must be finite and > 0"));
        }
        if !(hold_limit_s.is_finite() && hold_limit_s > 0.0) {
            return Err(bad("window.hold_limit_s", "must be finite and > 0"));
        }
        if capacity < 2 {
            return Err(bad("sync capacity", "must be >= 2"));
        }
        let period = 1.0 / base_rate_hz;
        Ok(Self {
            period,
            hold_limit: hold_limit_s,
            eps: TIME_EPS_PERIODS * period,
            queues: (0..n_channels).map(|_| FixedDeque::new(capacity)).collect(),
            next_k: None,
            now: f64::NEG_INFINITY,
            drops: DropCounters::default(),
        })
    }

    pub fn n_channels(&self) -> usize {
        self.queues.len()
    }

    /// Grid period, seconds.
    pub fn period_s(&self) -> f64 {
        self.period
    }

    pub fn hold_limit_s(&self) -> f64 {
        self.hold_limit
    }

    /// Samples each channel queue holds.
    pub fn capacity(&self) -> usize {
        self.queues[0].capacity()
    }

    /// Samples currently queued for `channel`.
    pub fn queued(&self, channel: usize) -> usize {
        self.queues.get(channel).map_or(0, FixedDeque::len)
    }

    /// Time of the next row to be emitted, once the grid has started.
    pub fn next_row_time(&self) -> Option<f64> {
        self.next_k.map(|k| k as f64 * self.period)
    }

    /// Counts of rejected samples since construction.
    pub fn drops(&self) -> DropCounters {
        self.drops
    }

    /// Forgets all samples and the grid (a new run). Drop counters are kept.
    pub fn reset(&mut self) {
        self.queues.iter_mut().for_each(FixedDeque::clear);
        self.next_k = None;
        self.now = f64::NEG_INFINITY;
    }

    /// Offers one sample. Rejected samples are counted and returned as the reason.
    pub fn push(&mut self, channel: usize, t: f64, value: f32) -> Result<(), SampleDrop> {
        let result = self.try_push(channel, t, value);
        if let Err(reason) = result {
            self.drops.count(reason);
        }
        result
    }

    fn try_push(&mut self, channel: usize, t: f64, value: f32) -> Result<(), SampleDrop> {
        let queue = self
            .queues
            .get_mut(channel)
            .ok_or(SampleDrop::UnknownChannel)?;
        if !(t.is_finite() && value.is_finite()) {
            return Err(SampleDrop::NonFinite);
        }
        if queue.back().is_some_and(|last| t <= last.t) {
            return Err(SampleDrop::TimeBackwards);
        }
        queue
            .push_back(Sample { t, v: value })
            .map_err(|_| SampleDrop::QueueFull)?;
        self.now = self.now.max(t);
        Ok(())
    }

    /// Emits the next grid row into `out` (length `n_channels`, panics otherwise), or `None`
    /// if the data does not yet determine it.
    pub fn pop_row(&mut self, out: &mut [f32]) -> Option<RowMeta> {
        assert_eq!(
            out.len(),
            self.queues.len(),
            "ChannelSync::pop_row: row length"
        );
        let k = match self.next_k {
            Some(k) => k,
            None => self.start()?,
        };
        let g = k as f64 * self.period;
        if g > self.now + self.eps {
            return None;
        }
        let ready = self.queues.iter().all(|q| match q.back() {
            None => true,
            Some(last) => last.t >= g - self.eps || self.now - last.t > self.hold_limit,
        });
        if !ready {
            return None;
        }
        let mut valid = true;
        for (c, slot) in out.iter_mut().enumerate() {
            let (v, ok) = self.value_at(c, g);
            *slot = v;
            valid &= ok;
        }
        let eps = self.eps;
        for q in &mut self.queues {
            while q.get(1).is_some_and(|s| s.t <= g + eps) {
                q.pop_front();
            }
        }
        self.next_k = Some(k + 1);
        Some(RowMeta { t: g, valid })
    }

    /// Decides the first grid index (module docs, "Grid start").
    fn start(&mut self) -> Option<i64> {
        let mut all_present = true;
        let (mut earliest, mut latest) = (f64::INFINITY, f64::NEG_INFINITY);
        for q in &self.queues {
            match q.front() {
                Some(s) => {
                    earliest = earliest.min(s.t);
                    latest = latest.max(s.t);
                }
                None => all_present = false,
            }
        }
        let t0 = if all_present {
            latest
        } else if earliest.is_finite() && self.now - earliest > self.hold_limit {
            earliest
        } else {
            return None;
        };
        let k0 = (t0 / self.period - TIME_EPS_PERIODS).ceil() as i64;
        self.next_k = Some(k0);
        Some(k0)
    }

    /// Value of channel `c` at grid time `g` and whether it is within the hold limit.
    fn value_at(&self, c: usize, g: f64) -> (f32, bool) {
        let q = &self.queues[c];
        let (mut before, mut after) = (None, None);
        for i in 0..q.len() {
            let Some(s) = q.get(i) else { break };
            if s.t <= g + self.eps {
                before = Some(s);
            }
            if after.is_none() && s.t >= g - self.eps {
                after = Some(s);
            }
        }
        match (before, after) {
            (Some(a), _) if (a.t - g).abs() <= self.eps => (a.v, true),
            (_, Some(b)) if (b.t - g).abs() <= self.eps => (b.v, true),
            (Some(a), Some(b)) if b.t - a.t <= self.hold_limit => {
                let w = (g - a.t) / (b.t - a.t);
                let v = f64::from(a.v) + w * (f64::from(b.v) - f64::from(a.v));
                (v as f32, true)
            }
            (Some(a), _) => (a.v, g - a.t <= self.hold_limit),
            (None, Some(b)) => (b.v, false),
            (None, None) => (0.0, false),
        }
    }
}

/// Result of [`sync_streams`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SyncedRows {
    /// Row-major rows, S values each.
    pub rows: Vec<f32>,
    /// Grid time of each row, seconds.
    pub times: Vec<f64>,
    /// Validity of each row (see [`RowMeta::valid`]).
    pub valid: Vec<bool>,
    /// Samples the sync rejected (NaN, time backwards, ...).
    pub drops: DropCounters,
}

impl SyncedRows {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

/// Offline synchronisation of whole streams (score-eval on CSV runs): `streams[c]` holds
/// channel `c`'s `(t, value)` samples in the profile's channel order (`streams.len()` must be
/// S). Samples are fed in merged time order through a [`ChannelSync`] built from the profile,
/// so the result is exactly what the realtime path produces.
pub fn sync_streams(
    profile: &Profile,
    streams: &[Vec<(f64, f32)>],
) -> Result<SyncedRows, CoreError> {
    if streams.len() != profile.s() {
        return Err(CoreError::Shape {
            what: "sync_streams streams",
            expected: profile.s(),
            got: streams.len(),
        });
    }
    let mut sync = ChannelSync::new(profile)?;
    let mut out = SyncedRows::default();
    feed_merged(&mut sync, streams, |row, meta| {
        out.rows.extend_from_slice(row);
        out.times.push(meta.t);
        out.valid.push(meta.valid);
    });
    out.drops = sync.drops();
    Ok(out)
}

/// Pushes all samples in merged time order (ties: lower channel first; non-finite times go
/// first and are dropped), popping every row that becomes available into `sink`.
pub(crate) fn feed_merged(
    sync: &mut ChannelSync,
    streams: &[Vec<(f64, f32)>],
    mut sink: impl FnMut(&[f32], RowMeta),
) {
    let mut next = vec![0usize; streams.len()];
    let mut row = vec![0.0f32; sync.n_channels()];
    loop {
        let mut pick: Option<(usize, f64)> = None;
        for (c, s) in streams.iter().enumerate() {
            if let Some(&(t, _)) = s.get(next[c]) {
                let key = if t.is_finite() { t } else { f64::NEG_INFINITY };
                if pick.is_none_or(|(_, best)| key < best) {
                    pick = Some((c, key));
                }
            }
        }
        let Some((c, _)) = pick else { break };
        let (t, v) = streams[c][next[c]];
        next[c] += 1;
        // Rejections are counted inside the sync.
        let _ = sync.push(c, t, v);
        while let Some(meta) = sync.pop_row(&mut row) {
            sink(&row, meta);
        }
    }
}

#[cfg(test)]
#[path = "sync_tests.rs"]
mod tests;
