//! The fixed shape of the score VAE (paper, supplementary Tab. "Hyperparameters for score
//! creation VAE": `W`, `S`, kernel sizes, channels, latent dimension).

use serde::{Deserialize, Serialize};

use crate::profile::Profile;
use crate::CoreError;

/// Every size the score VAE is built from. Decoder hidden width is `c2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct VaeShape {
    /// W: rows (time steps) per window.
    pub w: usize,
    /// S: channels per row.
    pub s: usize,
    /// L: latent dimension.
    pub latent: usize,
    /// Output channels of the first and second encoder convolution.
    pub c1: usize,
    pub c2: usize,
    /// Kernel sizes of the first and second encoder convolution.
    pub k1: usize,
    pub k2: usize,
}

impl VaeShape {
    /// A checked shape.
    pub fn new(
        w: usize,
        s: usize,
        latent: usize,
        c1: usize,
        c2: usize,
        k1: usize,
        k2: usize,
    ) -> Result<Self, CoreError> {
        let shape = Self {
            w,
            s,
            latent,
            c1,
            c2,
            k1,
            k2,
        };
        shape.check()?;
        Ok(shape)
    }

    /// The shape a profile asks for.
    pub fn from_profile(profile: &Profile) -> Result<Self, CoreError> {
        let v = &profile.vae;
        Self::new(
            profile.w(),
            profile.vae_s(),
            v.latent,
            v.channels[0],
            v.channels[1],
            v.kernels[0],
            v.kernels[1],
        )
    }

    /// The paper's Spot shape (W = 100, S = 129).
    pub fn paper_spot() -> Self {
        Self {
            w: 100,
            s: 129,
            latent: 16,
            c1: 64,
            c2: 64,
            k1: 11,
            k2: 7,
        }
    }

    /// The paper's Husky shape (W = 1000, S = 33).
    pub fn paper_husky() -> Self {
        Self {
            w: 1000,
            s: 33,
            latent: 16,
            c1: 64,
            c2: 64,
            k1: 11,
            k2: 7,
        }
    }

    fn check(&self) -> Result<(), CoreError> {
        let bad = |field: &'static str, reason: &str| CoreError::InvalidProfile {
            field,
            reason: reason.to_string(),
        };
        if [self.s, self.latent, self.c1, self.c2, self.k1, self.k2].contains(&0) {
            return Err(bad("vae", "S, latent, channels and kernels must be >= 1"));
        }
        if self.w + 2 < self.k1 + self.k2 {
            return Err(bad("window.rows", "W must be >= k1 + k2 - 1"));
        }
        Ok(())
    }

    /// Time steps after the first convolution.
    pub fn t1(&self) -> usize {
        self.w - self.k1 + 1
    }

    /// Time steps after the second convolution.
    pub fn t2(&self) -> usize {
        self.t1() - self.k2 + 1
    }

    /// Floats in one window (`W * S`).
    pub fn window_len(&self) -> usize {
        self.w * self.s
    }
}

/// The paper's score-VAE hyper-parameters (supplementary table, Husky learning rates), for
/// tests, benches and examples that have no profile at hand: [`VaeSpec::default`].
///
/// [`VaeSpec::default`]: crate::profile::VaeSpec
pub fn paper_spec() -> crate::profile::VaeSpec {
    crate::profile::VaeSpec::default()
}
