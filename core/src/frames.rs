//! The one windowing path: synchronised rows in, every `stride`-th full frame `X_t` out
//! (paper, Sec. III-A: "The synchronized data is partitioned into frames X_t"). The executive
//! and `score-eval` both cut their windows here, so a log and a labelled run give the same
//! frames for the same rows.
//!
//! [`StridedFrames::push_row`] appends a row to the [`WindowRing`] and says whether a frame
//! is due: not yet ([`Frame::NotDue`]: the ring is filling or fewer than `stride` rows passed
//! since the last frame), due but touching a gap ([`Frame::Invalid`]), or due and valid
//! ([`Frame::Ready`]: copy it out with [`StridedFrames::copy_window`]). Allocation-free after
//! `new`.
//!
//! ```
//! use cotrate_core::frames::{Frame, StridedFrames};
//! let mut frames = StridedFrames::new(3, 1, 2);
//! let due: Vec<Frame> = (0..7)
//!     .map(|k| frames.push_row(&[k as f32], k as f64, k != 5))
//!     .collect();
//! use Frame::*;
//! assert_eq!(due, [NotDue, NotDue, Ready, NotDue, Ready, NotDue, Invalid]);
//! let mut x = [0.0f32; 3];
//! frames.copy_window(&mut x);
//! assert_eq!(x, [4.0, 5.0, 6.0]);
//! ```

use serde::{Deserialize, Serialize};

use crate::profile::Profile;
use crate::window::WindowRing;

/// What one row did to the frame sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// No frame this row.
    NotDue,
    /// A frame was due but one of its rows is invalid (a gap beyond the hold limit).
    Invalid,
    /// A valid frame ends at this row.
    Ready,
}

/// The window ring and the stride counter that decides which rows end a frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StridedFrames {
    ring: WindowRing,
    stride: usize,
    rows_since_frame: usize,
}

impl StridedFrames {
    /// Frames of `rows` (W) rows of `channels` values, one every `stride` rows (>= 1).
    pub fn new(rows: usize, channels: usize, stride: usize) -> Self {
        StridedFrames {
            ring: WindowRing::new(rows, channels),
            stride: stride.max(1),
            rows_since_frame: 0,
        }
    }

    /// The VAE's frames of a profile: W rows of its VAE channels, its stride.
    pub fn for_profile(profile: &Profile) -> Self {
        Self::new(profile.w(), profile.vae_s(), profile.window.stride)
    }

    /// Appends a row (length S, panics otherwise) and says whether it ends a frame.
    pub fn push_row(&mut self, row: &[f32], t: f64, valid: bool) -> Frame {
        self.ring.push_row(row, t, valid);
        self.rows_since_frame += 1;
        if !self.ring.is_full() || self.rows_since_frame < self.stride {
            return Frame::NotDue;
        }
        self.rows_since_frame = 0;
        if self.ring.window_valid() {
            Frame::Ready
        } else {
            Frame::Invalid
        }
    }

    /// Writes the current frame oldest row first (see [`WindowRing::copy_window`]).
    pub fn copy_window(&self, out: &mut [f32]) -> usize {
        self.ring.copy_window(out)
    }

    /// Floats in one frame (`W * S`).
    pub fn window_len(&self) -> usize {
        self.ring.rows() * self.ring.channels()
    }

    /// Frames a run of `n_rows` rows can yield at most.
    pub fn max_frames(&self, n_rows: usize) -> usize {
        match n_rows.checked_sub(self.ring.rows()) {
            Some(extra) => extra / self.stride + 1,
            None => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_invalidates_every_frame_that_holds_it() {
        let mut frames = StridedFrames::new(4, 1, 1);
        let mut ready = 0;
        for k in 0..20 {
            match frames.push_row(&[0.0], k as f64, k != 8) {
                Frame::Ready => ready += 1,
                Frame::Invalid => assert!((8..12).contains(&k), "k={k}"),
                Frame::NotDue => assert!(k < 3, "k={k}"),
            }
        }
        assert_eq!(ready, 17 - 4);
        assert_eq!(frames.max_frames(20), 17);
        assert_eq!(StridedFrames::new(4, 1, 5).max_frames(14), 3);
        assert_eq!(frames.max_frames(3), 0);
    }
}
