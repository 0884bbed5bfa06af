//! The window ring: the last W synchronised rows of S channels, i.e. the frame
//! `X_t in R^{W x S}` of the paper (Sec. III-A, "The synchronized data is partitioned into
//! frames X_t").
//!
//! [`WindowRing::push_row`] overwrites the oldest row once the ring is full;
//! [`WindowRing::copy_window`] writes the frame oldest row first, row-major (`out[r * S + c]`).
//! A frame is valid only if all W rows are present and none of them was marked invalid by
//! [`crate::sync::ChannelSync`] (a gap beyond the hold limit). Storage is allocated in `new`.
//!
//! ```
//! use cotrate_core::window::WindowRing;
//! let mut ring = WindowRing::new(3, 2);
//! for k in 0..4 {
//!     ring.push_row(&[k as f32, -(k as f32)], k as f64 * 0.01, true);
//! }
//! let mut x = [0.0f32; 6];
//! ring.copy_window(&mut x);
//! assert_eq!(x, [1.0, -1.0, 2.0, -2.0, 3.0, -3.0]);
//! assert!(ring.window_valid());
//! ```

/// Ring buffer of W rows x S channels with per-row time and validity.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct WindowRing {
    rows: usize,
    channels: usize,
    data: Vec<f32>,
    times: Vec<f64>,
    valid: Vec<bool>,
    /// Slot the next row goes into.
    head: usize,
    len: usize,
    invalid_inside: usize,
    pushed: u64,
}

impl WindowRing {
    /// A ring of `rows` (W >= 1) rows of `channels` (S >= 1) values.
    pub fn new(rows: usize, channels: usize) -> Self {
        let (rows, channels) = (rows.max(1), channels.max(1));
        Self {
            rows,
            channels,
            data: vec![0.0; rows * channels],
            times: vec![0.0; rows],
            valid: vec![true; rows],
            head: 0,
            len: 0,
            invalid_inside: 0,
            pushed: 0,
        }
    }

    /// W.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// S.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Rows currently held (W once full).
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn is_full(&self) -> bool {
        self.len == self.rows
    }

    /// Rows pushed since construction or [`WindowRing::clear`] (for stride scheduling).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Forget all rows.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.invalid_inside = 0;
        self.pushed = 0;
    }

    /// Appends a row (length S, panics otherwise), evicting the oldest when full.
    pub fn push_row(&mut self, row: &[f32], t: f64, valid: bool) {
        assert_eq!(row.len(), self.channels, "WindowRing::push_row: row length");
        if self.is_full() && !self.valid[self.head] {
            self.invalid_inside -= 1;
        }
        let s = self.channels;
        self.data[self.head * s..(self.head + 1) * s].copy_from_slice(row);
        self.times[self.head] = t;
        self.valid[self.head] = valid;
        if !valid {
            self.invalid_inside += 1;
        }
        self.head = (self.head + 1) % self.rows;
        self.len = (self.len + 1).min(self.rows);
        self.pushed += 1;
    }

    /// Writes the held rows oldest first, row-major, into `out[..len * S]`; returns the
    /// number of rows written. `out` must hold at least `len * S` values (panics otherwise).
    pub fn copy_window(&self, out: &mut [f32]) -> usize {
        let s = self.channels;
        assert!(
            out.len() >= self.len * s,
            "WindowRing::copy_window: output too short"
        );
        let oldest = self.slot(0);
        let first = (self.rows - oldest).min(self.len);
        out[..first * s].copy_from_slice(&self.data[oldest * s..(oldest + first) * s]);
        let rest = self.len - first;
        out[first * s..self.len * s].copy_from_slice(&self.data[..rest * s]);
        self.len
    }

    /// Row `i` counted from the oldest (0) to the newest (`len - 1`).
    pub fn row(&self, i: usize) -> Option<&[f32]> {
        (i < self.len).then(|| {
            let k = self.slot(i);
            &self.data[k * self.channels..(k + 1) * self.channels]
        })
    }

    /// True when the ring is full and no row inside is invalid.
    pub fn window_valid(&self) -> bool {
        self.is_full() && self.invalid_inside == 0
    }

    /// Time of the newest row (the frame's time `t`: its last sensor reading).
    pub fn end_time(&self) -> Option<f64> {
        (self.len > 0).then(|| self.times[self.slot(self.len - 1)])
    }

    /// Time of the oldest row.
    pub fn start_time(&self) -> Option<f64> {
        (self.len > 0).then(|| self.times[self.slot(0)])
    }

    fn slot(&self, i: usize) -> usize {
        (self.head + self.rows - self.len + i) % self.rows
    }
}

#[cfg(test)]
mod tests {
    use super::WindowRing;

    #[test]
    fn ordering_oldest_first_across_wraparound() {
        let (w, s) = (5, 3);
        let mut ring = WindowRing::new(w, s);
        let mut out = vec![0.0; w * s];
        for k in 0..23usize {
            let row: Vec<f32> = (0..s).map(|c| (k * 10 + c) as f32).collect();
            ring.push_row(&row, k as f64, true);
            let n = ring.copy_window(&mut out);
            assert_eq!(n, (k + 1).min(w));
            let oldest = (k + 1).saturating_sub(w);
            for r in 0..n {
                for c in 0..s {
                    assert_eq!(out[r * s + c], ((oldest + r) * 10 + c) as f32);
                }
                assert_eq!(ring.row(r).unwrap()[0], ((oldest + r) * 10) as f32);
            }
            assert_eq!(ring.end_time(), Some(k as f64));
            assert_eq!(ring.start_time(), Some(oldest as f64));
            assert_eq!(ring.is_full(), k + 1 >= w);
        }
        assert_eq!(ring.pushed(), 23);
    }

    #[test]
    fn invalid_row_invalidates_the_window_until_it_leaves() {
        let mut ring = WindowRing::new(4, 1);
        for k in 0..12 {
            ring.push_row(&[k as f32], k as f64, k != 5);
            let invalid_inside = (5..=k).contains(&5) && k < 9;
            assert_eq!(ring.window_valid(), k >= 3 && !invalid_inside, "k={k}");
        }
        ring.clear();
        assert!(ring.is_empty() && !ring.window_valid() && ring.end_time().is_none());
    }
}
