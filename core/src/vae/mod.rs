//! # Score VAE (paper, "Technical Approach": proprioceptive traversability scores)
//!
//! A small variational auto-encoder over windows `X_t in R^{W x S}` of normalised
//! proprioceptive/inertial rows, written by hand over preallocated buffers.
//!
//! **Encoder** (exactly the paper): `Conv1d(S->c1, k1) + ReLU`, `Conv1d(c1->c2, k2) + ReLU`
//! (valid padding, stride 1), adaptive average pooling over time, and two parallel
//! `Linear(c2->L)` heads giving the mean `P_t` (`mu`) and the log-variance.
//!
//! **Decoder**: "two CNN layers with ReLU reconstructing `y_t in R^{1 x S}`". The latent is a
//! single vector, so we read it as a length-1 sequence with `L` channels:
//! `Conv1d(L->c2, k=1) + ReLU`, then `Conv1d(c2->S, k=1)`. A kernel-1 convolution over a
//! length-1 sequence is exactly a linear layer, which is how [`linear`] implements it. The output is compared with
//! the window's last row `x_{t,W}` (REC).
//!
//! **Losses** ([`losses`]): `L = a*KL + b*REC + g*VIC + (a+b+g)/3 * INC` (paper, eq. 1) with
//! KL the standard Gaussian KL (sum over latent, mean over windows), REC the MSE to the last
//! row, VIC = VICReg between the means of each anchor window and its temporal positive
//! (chosen by the caller: the window ending within H = 1.6 s, or the anchor itself), INC the
//! masked MSE between the current mean of replayed old windows and their stored latent.
//! Both windows of every pair go forward and backward and both get KL + REC.
//!
//! **Layout**: rows are time, columns channels (`x[t*S + s]`). The im2col matrix of a
//! convolution is then a zero-copy strided view (row `t` = `x[t*S .. (t+k)*S]`), so every
//! convolution, forward and backward, is a GEMM over views ([`gemm`]).
//!
//! **Allocation**: [`VaeEncoder::encode`] and [`VaeTrainer::step`] never allocate; all buffers
//! are made in `new`. The trainer splits every batch into two fixed shards (anchors,
//! positives) reduced in a fixed order, so results are bit-identical run to run and for one
//! or two threads.
//!
//! ```
//! use cotrate_core::vae::{Adam, TrainBatch, VaeEncoder, VaeParams, VaeShape, VaeTrainer};
//! use rand::SeedableRng;
//! let shape = VaeShape::new(24, 3, 4, 8, 8, 5, 3).unwrap();
//! let mut params = VaeParams::init(shape, 7);
//! let mut adam = Adam::new(&params);
//! let mut batch = TrainBatch::new(shape, 4);
//! let window: Vec<f32> = (0..shape.window_len()).map(|i| (i as f32 * 0.1).sin()).collect();
//! for _ in 0..4 {
//!     batch.push(&window, &window, None).unwrap();
//! }
//! let spec = cotrate_core::vae::paper_spec();
//! let mut trainer = VaeTrainer::new(shape, 4).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let report = trainer.step(&mut params, &mut adam, &batch, 1e-3, &spec, &mut rng).unwrap();
//! assert!(report.total.is_finite());
//! let mut enc = VaeEncoder::new(shape);
//! let mut mu = vec![0.0; shape.latent];
//! enc.encode(&params, &window, &mut mu).unwrap();
//! ```

pub mod adam;
pub mod batch;
pub mod conv1d;
pub mod encoder;
mod encoder_pass;
pub mod gemm;
pub mod linear;
pub mod losses;
pub mod params;
pub mod pool;
pub mod shape;
mod shard;
pub mod trainer;

pub use adam::Adam;
pub use batch::TrainBatch;
pub use encoder::VaeEncoder;
pub use params::{Tensor, VaeParams};
pub use shape::{paper_spec, VaeShape};
pub use trainer::{LossReport, VaeTrainer};

#[cfg(test)]
pub(crate) mod tests;
