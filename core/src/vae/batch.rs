//! One preallocated training batch of the score VAE: anchor windows, their temporal positives
//! for VICReg (paper: the window whose last reading is within `H` of the anchor's, else the
//! anchor itself) and, for replayed old windows, the latent stored when they were first
//! learned (INC).
//!
//! ```
//! use cotrate_core::vae::{TrainBatch, VaeShape};
//! let shape = VaeShape::new(20, 2, 4, 16, 16, 5, 3).unwrap();
//! let mut batch = TrainBatch::new(shape, 2);
//! let w = vec![0.0; shape.window_len()];
//! batch.push(&w, &w, None).unwrap();
//! batch.push(&w, &w, Some(&[0.0; 4])).unwrap();
//! assert!(batch.push(&w, &w, None).is_err()); // full
//! assert_eq!(batch.len, 2);
//! ```

use super::VaeShape;
use crate::CoreError;

/// `capacity` pairs; the first `len` are used. Fields are public so a sampler can fill the
/// buffers in place (e.g. copy straight from the sensor replay).
#[derive(Debug, Clone)]
pub struct TrainBatch {
    shape: VaeShape,
    capacity: usize,
    /// `capacity * W * S`: anchor windows, back to back.
    pub anchors: Vec<f32>,
    /// `capacity * W * S`: positive of each anchor (may equal the anchor).
    pub positives: Vec<f32>,
    /// `capacity * L`: stored latent of replayed old anchors.
    pub inc_target: Vec<f32>,
    /// `capacity`: whether anchor `i` is a replayed old window with an INC target.
    pub inc_mask: Vec<bool>,
    /// Pairs in use.
    pub len: usize,
}

impl TrainBatch {
    pub fn new(shape: VaeShape, capacity: usize) -> Self {
        let wl = shape.window_len();
        Self {
            shape,
            capacity,
            anchors: vec![0.0; capacity * wl],
            positives: vec![0.0; capacity * wl],
            inc_target: vec![0.0; capacity * shape.latent],
            inc_mask: vec![false; capacity],
            len: 0,
        }
    }

    pub fn shape(&self) -> VaeShape {
        self.shape
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Forget all pairs (no deallocation).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Append one pair; `inc` is the stored latent of a replayed old anchor.
    pub fn push(
        &mut self,
        anchor: &[f32],
        positive: &[f32],
        inc: Option<&[f32]>,
    ) -> Result<(), CoreError> {
        let wl = self.shape.window_len();
        let l = self.shape.latent;
        if self.len == self.capacity {
            return Err(CoreError::NotEnoughData {
                what: "TrainBatch capacity",
                have: self.capacity,
                need: self.len + 1,
            });
        }
        for (what, got) in [
            ("TrainBatch anchor", anchor.len()),
            ("TrainBatch positive", positive.len()),
        ] {
            if got != wl {
                return Err(CoreError::Shape {
                    what,
                    expected: wl,
                    got,
                });
            }
        }
        if let Some(t) = inc {
            if t.len() != l {
                return Err(CoreError::Shape {
                    what: "TrainBatch inc target",
                    expected: l,
                    got: t.len(),
                });
            }
        }
        let i = self.len;
        self.anchors[i * wl..(i + 1) * wl].copy_from_slice(anchor);
        self.positives[i * wl..(i + 1) * wl].copy_from_slice(positive);
        self.inc_mask[i] = inc.is_some();
        match inc {
            Some(t) => self.inc_target[i * l..(i + 1) * l].copy_from_slice(t),
            None => self.inc_target[i * l..(i + 1) * l].fill(0.0),
        }
        self.len += 1;
        Ok(())
    }
}
