//! All learned weights of the score VAE in one flat vector (paper, "Technical Approach":
//! encoder convolutions, mean / log-variance heads, decoder), with named views.
//!
//! One flat vector makes the optimizer, checkpointing and the weight double buffer trivial:
//! Adam walks one slice, a checkpoint is one `Vec<f32>`, and [`VaeParams::copy_from`] is a
//! `memcpy`. Gradients use the same [`ParamLayout`].
//!
//! Layouts (row-major), chosen so the convolutions are GEMMs without repacking:
//!
//! | tensor | layout | PyTorch equivalent |
//! |---|---|---|
//! | `Conv1W` | `[k1*S][c1]`, row `j*S + i` | `conv1.weight[o][i][j]` |
//! | `Conv2W` | `[k2*c1][c2]`, row `j*c1 + i` | `conv2.weight[o][i][j]` |
//! | `MuW`, `LogvarW` | `[L][c2]` | `fc_mu.weight` |
//! | `Dec1W` | `[c2][L]` | `dec1.weight[o][i][0]` |
//! | `Dec2W` | `[S][c2]` | `dec2.weight[o][i][0]` |
//!
//! Biases are plain vectors. Initialisation follows PyTorch's defaults for `Conv1d` and
//! `Linear` (Kaiming-uniform with `a = sqrt(5)`): `U(-1/sqrt(fan_in), 1/sqrt(fan_in))` for
//! weights and biases, drawn from a seeded ChaCha8 stream.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::VaeShape;
use crate::CoreError;

/// The learned tensors, in storage order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tensor {
    Conv1W,
    Conv1B,
    Conv2W,
    Conv2B,
    MuW,
    MuB,
    LogvarW,
    LogvarB,
    Dec1W,
    Dec1B,
    Dec2W,
    Dec2B,
}

impl Tensor {
    /// Every tensor, in storage order.
    pub const ALL: [Tensor; 12] = [
        Tensor::Conv1W,
        Tensor::Conv1B,
        Tensor::Conv2W,
        Tensor::Conv2B,
        Tensor::MuW,
        Tensor::MuB,
        Tensor::LogvarW,
        Tensor::LogvarB,
        Tensor::Dec1W,
        Tensor::Dec1B,
        Tensor::Dec2W,
        Tensor::Dec2B,
    ];

    /// Number of floats for a shape, and the fan-in used for initialisation.
    fn len_and_fan_in(self, sh: &VaeShape) -> (usize, usize) {
        match self {
            Tensor::Conv1W => (sh.k1 * sh.s * sh.c1, sh.k1 * sh.s),
            Tensor::Conv1B => (sh.c1, sh.k1 * sh.s),
            Tensor::Conv2W => (sh.k2 * sh.c1 * sh.c2, sh.k2 * sh.c1),
            Tensor::Conv2B => (sh.c2, sh.k2 * sh.c1),
            Tensor::MuW | Tensor::LogvarW => (sh.latent * sh.c2, sh.c2),
            Tensor::MuB | Tensor::LogvarB => (sh.latent, sh.c2),
            Tensor::Dec1W => (sh.c2 * sh.latent, sh.latent),
            Tensor::Dec1B => (sh.c2, sh.latent),
            Tensor::Dec2W => (sh.s * sh.c2, sh.c2),
            Tensor::Dec2B => (sh.s, sh.c2),
        }
    }
}

/// Offsets of every tensor in the flat vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamLayout {
    start: [usize; 13],
}

impl ParamLayout {
    pub fn new(shape: &VaeShape) -> Self {
        let mut start = [0usize; 13];
        for (i, t) in Tensor::ALL.iter().enumerate() {
            start[i + 1] = start[i] + t.len_and_fan_in(shape).0;
        }
        Self { start }
    }

    /// Range of `t` in the flat vector.
    pub fn range(&self, t: Tensor) -> core::ops::Range<usize> {
        let i = t as usize;
        self.start[i]..self.start[i + 1]
    }

    /// Total number of floats.
    pub fn len(&self) -> usize {
        self.start[12]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The two encoder convolutions (the part the trainer's shards accumulate).
    pub fn conv_range(&self) -> core::ops::Range<usize> {
        self.start[0]..self.start[4]
    }
}

/// The score VAE's weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VaeParams {
    shape: VaeShape,
    data: Vec<f32>,
}

impl VaeParams {
    /// PyTorch-default initialisation from `seed`.
    pub fn init(shape: VaeShape, seed: u64) -> Self {
        let layout = ParamLayout::new(&shape);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut data = vec![0.0f32; layout.len()];
        for t in Tensor::ALL {
            let bound = 1.0 / (t.len_and_fan_in(&shape).1 as f32).sqrt();
            for v in &mut data[layout.range(t)] {
                *v = rng.gen_range(-bound..bound);
            }
        }
        Self { shape, data }
    }

    /// All zeros (gradient accumulators, tests).
    pub fn zeros(shape: VaeShape) -> Self {
        Self {
            data: vec![0.0; ParamLayout::new(&shape).len()],
            shape,
        }
    }

    /// Rebuild from a flat vector (checkpoint load).
    pub fn from_vec(shape: VaeShape, data: Vec<f32>) -> Result<Self, CoreError> {
        let expected = ParamLayout::new(&shape).len();
        if data.len() != expected {
            return Err(CoreError::Shape {
                what: "VaeParams data",
                expected,
                got: data.len(),
            });
        }
        Ok(Self { shape, data })
    }

    pub fn shape(&self) -> VaeShape {
        self.shape
    }

    pub fn layout(&self) -> ParamLayout {
        ParamLayout::new(&self.shape)
    }

    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// One tensor.
    pub fn tensor(&self, t: Tensor) -> &[f32] {
        &self.data[self.layout().range(t)]
    }

    pub fn tensor_mut(&mut self, t: Tensor) -> &mut [f32] {
        let r = self.layout().range(t);
        &mut self.data[r]
    }

    /// Overwrite with `other`'s weights; no allocation (the weight double buffer).
    pub fn copy_from(&mut self, other: &VaeParams) -> Result<(), CoreError> {
        if other.shape != self.shape {
            return Err(CoreError::Shape {
                what: "VaeParams::copy_from",
                expected: self.data.len(),
                got: other.data.len(),
            });
        }
        self.data.copy_from_slice(&other.data);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vae_params_init_is_seeded_and_bounded() {
        let sh = VaeShape::paper_husky();
        let a = VaeParams::init(sh, 3);
        assert_eq!(a, VaeParams::init(sh, 3));
        assert_ne!(a, VaeParams::init(sh, 4));
        let bound = 1.0 / ((sh.k1 * sh.s) as f32).sqrt();
        let w = a.tensor(Tensor::Conv1W);
        assert!(w.iter().all(|v| v.abs() <= bound));
        let max = w.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(max > 0.9 * bound);
        assert_eq!(a.layout().len(), a.as_slice().len());
        let mut b = VaeParams::zeros(sh);
        b.copy_from(&a).unwrap();
        assert_eq!(a, b);
    }
}
