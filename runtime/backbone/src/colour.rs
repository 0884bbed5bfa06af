//! Per-patch colour statistics (issue 9, "Backbone for evaluation": the colour-statistics
//! baseline, and colour statistics concatenated to the backbone's patch features; paper,
//! "Visual Traversability Estimation Model": the head sees one feature per patch).
//!
//! For each 16 x 16 patch of the preprocessed input (resized, ImageNet-normalised NCHW, as
//! the model sees it), the mean and the population standard deviation of each channel:
//! [`COLOUR_FEATURES`] = 6 values `[mean R, G, B, std R, G, B]`, times a weight (so that
//! their share of a cosine similarity against the backbone's D values is a setting). The
//! normalised values are zero-centred on ImageNet's mean, so grey, dark and bright patches
//! point in different directions. Allocation-free.
//!
//! ```
//! use cotrate_backbone::colour::{patch_colour_stats, COLOUR_FEATURES};
//! // A 16 x 32 input (1 x 2 patches): left patch all 1.0 in R, right patch alternating 0 / 2.
//! let (h, w) = (16, 32);
//! let mut px = vec![0.0f32; 3 * h * w];
//! for y in 0..h {
//!     for x in 0..w {
//!         px[y * w + x] = if x < 16 { 1.0 } else { 2.0 * (x % 2) as f32 };
//!     }
//! }
//! let mut out = vec![0.0; 2 * COLOUR_FEATURES];
//! patch_colour_stats(&px, h, w, 1.0, &mut out, COLOUR_FEATURES, 0);
//! assert_eq!(&out[..6], &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
//! assert_eq!(&out[6..], &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
//! ```

use crate::PATCH_SIZE;

/// Values per patch: mean and standard deviation of R, G, B.
pub const COLOUR_FEATURES: usize = 6;

/// Writes the colour statistics of every patch of `pixels` (NCHW, `3 x height x width`,
/// whole patches) times `weight` into `out[p * stride + offset ..][..6]` for patch `p`
/// (row-major over the `height/16 x width/16` grid).
pub fn patch_colour_stats(
    pixels: &[f32],
    height: usize,
    width: usize,
    weight: f32,
    out: &mut [f32],
    stride: usize,
    offset: usize,
) {
    let (gh, gw) = (height / PATCH_SIZE, width / PATCH_SIZE);
    let plane = height * width;
    let n = (PATCH_SIZE * PATCH_SIZE) as f64;
    for r in 0..gh {
        for c in 0..gw {
            let o = (r * gw + c) * stride + offset;
            for ch in 0..3 {
                let (mut s, mut sq) = (0.0f64, 0.0f64);
                for y in r * PATCH_SIZE..(r + 1) * PATCH_SIZE {
                    let row = &pixels[ch * plane + y * width + c * PATCH_SIZE..][..PATCH_SIZE];
                    for &v in row {
                        s += f64::from(v);
                        sq += f64::from(v) * f64::from(v);
                    }
                }
                let mean = s / n;
                let std = (sq / n - mean * mean).max(0.0).sqrt();
                out[o + ch] = weight * mean as f32;
                out[o + 3 + ch] = weight * std as f32;
            }
        }
    }
}
