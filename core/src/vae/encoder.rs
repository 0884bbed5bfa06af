//! The score VAE's encoder, forward only, for one window: the realtime path that turns every
//! new window into its latent mean `P_t` (paper, "Technical Approach"; `T_S = cos(P_A, P_t)`
//! is computed from it in `score`).
//!
//! ```
//! use cotrate_core::vae::{VaeEncoder, VaeParams, VaeShape};
//! let shape = VaeShape::new(20, 2, 4, 16, 16, 5, 3).unwrap();
//! let params = VaeParams::init(shape, 1);
//! let mut enc = VaeEncoder::new(shape);
//! let mut mu = [0.0f32; 4];
//! enc.encode(&params, &vec![0.5; shape.window_len()], &mut mu).unwrap();
//! assert!(mu.iter().all(|v| v.is_finite()));
//! ```

use super::conv1d::{relu_inplace, Conv1d};
use super::params::Tensor;
use super::{linear, pool, VaeParams, VaeShape};
use crate::CoreError;

/// The two encoder convolutions of a shape.
pub(crate) fn convs(shape: &VaeShape) -> (Conv1d, Conv1d) {
    let c1 = Conv1d {
        t_in: shape.w,
        c_in: shape.s,
        c_out: shape.c1,
        k: shape.k1,
    };
    let c2 = Conv1d {
        t_in: shape.t1(),
        c_in: shape.c1,
        c_out: shape.c2,
        k: shape.k2,
    };
    (c1, c2)
}

/// Encoder forward for one window into caller buffers: `y1 [t1 x c1]`, `y2 [t2 x c2]`
/// (both after ReLU, kept for backward), pooled `h [c2]`, `mu [L]` and, if given, `lv [L]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forward_window(
    shape: &VaeShape,
    p: &VaeParams,
    x: &[f32],
    y1: &mut [f32],
    y2: &mut [f32],
    h: &mut [f32],
    mu: &mut [f32],
    lv: Option<&mut [f32]>,
) {
    let (conv1, conv2) = convs(shape);
    conv1.forward(x, p.tensor(Tensor::Conv1W), p.tensor(Tensor::Conv1B), y1);
    relu_inplace(y1);
    conv2.forward(y1, p.tensor(Tensor::Conv2W), p.tensor(Tensor::Conv2B), y2);
    relu_inplace(y2);
    pool::forward(y2, shape.c2, h);
    linear::forward(p.tensor(Tensor::MuW), p.tensor(Tensor::MuB), h, mu);
    if let Some(lv) = lv {
        linear::forward(p.tensor(Tensor::LogvarW), p.tensor(Tensor::LogvarB), h, lv);
    }
}

/// Forward-only workspace for one window. `new` allocates; `encode` never does.
#[derive(Debug, Clone)]
pub struct VaeEncoder {
    shape: VaeShape,
    y1: Vec<f32>,
    y2: Vec<f32>,
    h: Vec<f32>,
}

impl VaeEncoder {
    pub fn new(shape: VaeShape) -> Self {
        Self {
            shape,
            y1: vec![0.0; shape.t1() * shape.c1],
            y2: vec![0.0; shape.t2() * shape.c2],
            h: vec![0.0; shape.c2],
        }
    }

    pub fn shape(&self) -> VaeShape {
        self.shape
    }

    /// Latent mean `P_t` of one normalised window (`W*S` floats, row-major time x channel).
    pub fn encode(
        &mut self,
        params: &VaeParams,
        window: &[f32],
        mu_out: &mut [f32],
    ) -> Result<(), CoreError> {
        let sh = self.shape;
        if params.shape() != sh {
            return Err(CoreError::Shape {
                what: "VaeEncoder params",
                expected: sh.window_len(),
                got: params.shape().window_len(),
            });
        }
        if window.len() != sh.window_len() {
            return Err(CoreError::Shape {
                what: "VaeEncoder window",
                expected: sh.window_len(),
                got: window.len(),
            });
        }
        if mu_out.len() != sh.latent {
            return Err(CoreError::Shape {
                what: "VaeEncoder mu_out",
                expected: sh.latent,
                got: mu_out.len(),
            });
        }
        forward_window(
            &sh,
            params,
            window,
            &mut self.y1,
            &mut self.y2,
            &mut self.h,
            mu_out,
            None,
        );
        Ok(())
    }
}
