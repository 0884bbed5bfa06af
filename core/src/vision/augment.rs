//! The paper's training augmentations (paper, "Experimental Settings": "augmentations
//! (horizontal flip, color jitter, Gaussian blur, grayscale)") on an `rgb8` camera frame,
//! before the backbone.
//!
//! The learner stores backbone features, not images, so an augmentation acts where the
//! image still exists: a keyframe's image is augmented and run through the backbone once
//! more, giving an augmented copy of the frame's features; its labels are the frame's own,
//! mirrored with the image ([`flip_patch_rows`]). The strengths are SimCLR's, as torchvision
//! writes them (the paper names the operations, not their strengths):
//!
//! | operation | probability | strength |
//! |---|---|---|
//! | horizontal flip | 0.5 | - |
//! | colour jitter | 0.8 | brightness, contrast, saturation x U(0.6, 1.4); hue rotated by U(-0.1, 0.1) turns |
//! | grayscale | 0.2 | ITU-R 601 luma |
//! | Gaussian blur | 0.5 | sigma U(0.1, 2.0) px at 224 px width, scaled with the image width |
//!
//! [`ImageAugment::new`] allocates everything for one image size; [`ImageAugment::apply`]
//! allocates nothing.

use rand::Rng;

use crate::CoreError;

/// Probability of the horizontal flip.
pub const FLIP_P: f64 = 0.5;
/// Probability of the colour jitter.
pub const JITTER_P: f64 = 0.8;
/// Brightness, contrast and saturation factors are drawn from `1 +- JITTER`.
pub const JITTER: f32 = 0.4;
/// Hue rotation drawn from `+- HUE` turns.
pub const HUE: f32 = 0.1;
/// Probability of the grayscale conversion.
pub const GREY_P: f64 = 0.2;
/// Probability of the Gaussian blur.
pub const BLUR_P: f64 = 0.5;
/// Blur sigma range (px) at an image width of [`BLUR_REFERENCE_WIDTH`].
pub const BLUR_SIGMA: [f32; 2] = [0.1, 2.0];
/// The width the blur sigma is given at (torchvision's SimCLR crops).
pub const BLUR_REFERENCE_WIDTH: f32 = 224.0;
/// Largest blur radius (px) in [`ImageAugment`]'s kernel buffer: 3 sigma.
const MAX_RADIUS_SIGMAS: f32 = 3.0;

const LUMA: [f32; 3] = [0.299, 0.587, 0.114];

/// What one [`ImageAugment::apply`] drew.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AugmentDraw {
    pub flipped: bool,
    /// `[brightness, contrast, saturation, hue turns]`, `None` without colour jitter.
    pub jitter: Option<[f32; 4]>,
    pub grey: bool,
    /// Blur sigma (px), `None` without blur.
    pub blur_sigma: Option<f32>,
}

/// Preallocated buffers for augmenting `width x height` rgb8 frames.
#[derive(Debug, Clone)]
pub struct ImageAugment {
    width: usize,
    height: usize,
    /// Scales the jitter ranges, the hue range, the largest blur sigma and the grayscale
    /// probability (1 = the table in the module docs).
    strength: f32,
    /// `[h][w][3]` in [0, 1].
    pixels: Vec<f32>,
    scratch: Vec<f32>,
    kernel: Vec<f32>,
}

fn luma(p: &[f32]) -> f32 {
    LUMA[0] * p[0] + LUMA[1] * p[1] + LUMA[2] * p[2]
}

impl ImageAugment {
    pub fn new(width: usize, height: usize) -> Result<ImageAugment, CoreError> {
        ImageAugment::with_strength(width, height, 1.0)
    }

    /// [`ImageAugment::new`] with the ranges scaled by `strength` in (0, 1].
    pub fn with_strength(
        width: usize,
        height: usize,
        strength: f32,
    ) -> Result<ImageAugment, CoreError> {
        if width == 0 || height == 0 {
            return CoreError::invalid("augmented image size", "must be at least 1 x 1");
        }
        if !(strength > 0.0 && strength <= 1.0) {
            return CoreError::invalid("augmentation strength", "must lie in (0, 1]");
        }
        let n = 3 * width * height;
        let max_sigma = BLUR_SIGMA[1] * width as f32 / BLUR_REFERENCE_WIDTH;
        let radius = (MAX_RADIUS_SIGMAS * max_sigma).ceil() as usize;
        Ok(ImageAugment {
            width,
            height,
            strength,
            pixels: vec![0.0; n],
            scratch: vec![0.0; n],
            kernel: vec![0.0; 2 * radius + 1],
        })
    }

    /// `[width, height]` this augmenter was made for.
    pub fn size(&self) -> [usize; 2] {
        [self.width, self.height]
    }

    /// Augments `rgb` (`3 * width * height` bytes, row-major) into `out` with draws from
    /// `rng` (see the module docs); returns what was drawn.
    pub fn apply(
        &mut self,
        rgb: &[u8],
        out: &mut [u8],
        rng: &mut impl Rng,
    ) -> Result<AugmentDraw, CoreError> {
        let n = 3 * self.width * self.height;
        for (what, len) in [("augment input", rgb.len()), ("augment output", out.len())] {
            if len != n {
                return Err(CoreError::Shape {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        let k = self.strength;
        let (jitter, hue) = (JITTER * k, HUE * k);
        let sigma_max = BLUR_SIGMA[0].max(BLUR_SIGMA[1] * k);
        let draw = AugmentDraw {
            flipped: rng.gen_bool(FLIP_P),
            jitter: rng.gen_bool(JITTER_P).then(|| {
                let mut f = || rng.gen_range(1.0 - jitter..=1.0 + jitter);
                [f(), f(), f(), rng.gen_range(-hue..=hue)]
            }),
            grey: rng.gen_bool(GREY_P * f64::from(k)),
            blur_sigma: rng.gen_bool(BLUR_P).then(|| {
                let s = rng.gen_range(BLUR_SIGMA[0]..=sigma_max);
                s * self.width as f32 / BLUR_REFERENCE_WIDTH
            }),
        };
        self.apply_draw(rgb, out, &draw);
        Ok(draw)
    }

    /// Applies a given draw (sizes checked by [`ImageAugment::apply`]).
    pub fn apply_draw(&mut self, rgb: &[u8], out: &mut [u8], draw: &AugmentDraw) {
        let (w, h) = (self.width, self.height);
        for y in 0..h {
            for x in 0..w {
                let sx = if draw.flipped { w - 1 - x } else { x };
                for k in 0..3 {
                    self.pixels[(y * w + x) * 3 + k] = f32::from(rgb[(y * w + sx) * 3 + k]) / 255.0;
                }
            }
        }
        if let Some([b, c, s, hue]) = draw.jitter {
            self.jitter(b, c, s, hue);
        }
        if draw.grey {
            for p in self.pixels.chunks_exact_mut(3) {
                let g = luma(p);
                p.fill(g);
            }
        }
        if let Some(sigma) = draw.blur_sigma {
            self.blur(sigma);
        }
        for (o, v) in out.iter_mut().zip(&self.pixels) {
            *o = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        }
    }

    /// torchvision's order: brightness, contrast, saturation, hue, clamped after each.
    fn jitter(&mut self, brightness: f32, contrast: f32, saturation: f32, hue: f32) {
        for v in &mut self.pixels {
            *v = (*v * brightness).clamp(0.0, 1.0);
        }
        let mean =
            self.pixels.chunks_exact(3).map(luma).sum::<f32>() / (self.width * self.height) as f32;
        for v in &mut self.pixels {
            *v = ((*v - mean) * contrast + mean).clamp(0.0, 1.0);
        }
        let (cos, sin) = (
            (hue * std::f32::consts::TAU).cos(),
            (hue * std::f32::consts::TAU).sin(),
        );
        for p in self.pixels.chunks_exact_mut(3) {
            let g = luma(p);
            for v in p.iter_mut() {
                *v = ((*v - g) * saturation + g).clamp(0.0, 1.0);
            }
            // Hue: rotate the chroma plane of YIQ.
            let y = luma(p);
            let i = 0.596 * p[0] - 0.274 * p[1] - 0.322 * p[2];
            let q = 0.211 * p[0] - 0.523 * p[1] + 0.312 * p[2];
            let (i, q) = (i * cos - q * sin, i * sin + q * cos);
            p[0] = (y + 0.956 * i + 0.621 * q).clamp(0.0, 1.0);
            p[1] = (y - 0.272 * i - 0.647 * q).clamp(0.0, 1.0);
            p[2] = (y - 1.106 * i + 1.703 * q).clamp(0.0, 1.0);
        }
    }

    /// Separable Gaussian blur, edges clamped; the radius is bounded by the kernel buffer.
    fn blur(&mut self, sigma: f32) {
        let (w, h) = (self.width, self.height);
        let max_r = (self.kernel.len() - 1) / 2;
        let r = ((MAX_RADIUS_SIGMAS * sigma).ceil() as usize).min(max_r);
        if r == 0 {
            return;
        }
        let kernel = &mut self.kernel[..2 * r + 1];
        for (i, k) in kernel.iter_mut().enumerate() {
            let d = i as f32 - r as f32;
            *k = (-0.5 * d * d / (sigma * sigma)).exp();
        }
        let total: f32 = kernel.iter().sum();
        kernel.iter_mut().for_each(|k| *k /= total);
        // Rows into scratch, then columns back into pixels.
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (i, k) in kernel.iter().enumerate() {
                    let sx = (x + i).saturating_sub(r).min(w - 1);
                    for (c, a) in acc.iter_mut().enumerate() {
                        *a += k * self.pixels[(y * w + sx) * 3 + c];
                    }
                }
                self.scratch[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&acc);
            }
        }
        for y in 0..h {
            for x in 0..w {
                let mut acc = [0.0f32; 3];
                for (i, k) in kernel.iter().enumerate() {
                    let sy = (y + i).saturating_sub(r).min(h - 1);
                    for (c, a) in acc.iter_mut().enumerate() {
                        *a += k * self.scratch[(sy * w + x) * 3 + c];
                    }
                }
                self.pixels[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&acc);
            }
        }
    }
}

/// Mirrors each row of a `[rows][cols][per]` grid in place (a frame's per-patch labels after
/// a horizontal flip of its image).
pub fn flip_patch_rows<T>(grid: &mut [T], cols: usize, per: usize) {
    let row = cols * per;
    if row == 0 {
        return;
    }
    for r in grid.chunks_exact_mut(row) {
        for c in 0..cols / 2 {
            for k in 0..per {
                r.swap(c * per + k, (cols - 1 - c) * per + k);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn image(w: usize, h: usize) -> Vec<u8> {
        (0..3 * w * h).map(|i| ((i * 37) % 251) as u8).collect()
    }

    #[test]
    fn vision_augment_identity_flip_grey_and_blur() {
        let (w, h) = (8, 5);
        let rgb = image(w, h);
        let mut aug = ImageAugment::new(w, h).unwrap();
        let mut out = vec![0u8; rgb.len()];
        aug.apply_draw(&rgb, &mut out, &AugmentDraw::default());
        assert_eq!(out, rgb, "no operation drawn: the image as it was");
        let flip = AugmentDraw {
            flipped: true,
            ..AugmentDraw::default()
        };
        aug.apply_draw(&rgb, &mut out, &flip);
        let mut back = vec![0u8; rgb.len()];
        aug.apply_draw(&out, &mut back, &flip);
        assert_eq!(back, rgb, "two flips");
        assert_eq!(out[..3], rgb[(w - 1) * 3..w * 3]);
        // The same mirror of a grid of 3 values per cell.
        let mut grid: Vec<u8> = rgb.clone();
        flip_patch_rows(&mut grid, w, 3);
        assert_eq!(grid, out);
        let grey = AugmentDraw {
            grey: true,
            ..AugmentDraw::default()
        };
        aug.apply_draw(&rgb, &mut out, &grey);
        assert!(out.chunks_exact(3).all(|p| p[0] == p[1] && p[1] == p[2]));
        // A blur of a constant image keeps it; of a varied one it lowers the spread.
        let flat = vec![120u8; rgb.len()];
        let blur = AugmentDraw {
            blur_sigma: Some(1.0),
            ..AugmentDraw::default()
        };
        aug.apply_draw(&flat, &mut out, &blur);
        assert!(out.iter().all(|&v| v == 120), "{out:?}");
        aug.apply_draw(&rgb, &mut out, &blur);
        let spread = |v: &[u8]| {
            let m = v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
            v.iter().map(|&x| (f64::from(x) - m).powi(2)).sum::<f64>()
        };
        assert!(spread(&out) < 0.5 * spread(&rgb));
    }

    #[test]
    fn vision_augment_jitter_scales_brightness_and_keeps_grey_under_hue() {
        let (w, h) = (4, 4);
        let mut aug = ImageAugment::new(w, h).unwrap();
        let grey = vec![100u8; 3 * w * h];
        let mut out = vec![0u8; grey.len()];
        let draw = AugmentDraw {
            jitter: Some([1.2, 1.0, 1.0, 0.1]),
            ..AugmentDraw::default()
        };
        aug.apply_draw(&grey, &mut out, &draw);
        // A grey pixel has no chroma: brightness 1.2 and any hue give grey 120.
        assert!(
            out.iter().all(|&v| (i32::from(v) - 120).abs() <= 1),
            "{out:?}"
        );
        // A hue of a whole turn is the identity on a coloured image.
        let rgb = image(w, h);
        let turn = AugmentDraw {
            jitter: Some([1.0, 1.0, 1.0, 1.0]),
            ..AugmentDraw::default()
        };
        aug.apply_draw(&rgb, &mut out, &turn);
        let worst = out
            .iter()
            .zip(&rgb)
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .max()
            .unwrap();
        assert!(worst <= 3, "hue turn off by {worst}");
        // Random draws are deterministic per seed and checked for size.
        let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut o2 = vec![0u8; rgb.len()];
        let d1 = aug.apply(&rgb, &mut out, &mut r1).unwrap();
        let d2 = aug.apply(&rgb, &mut o2, &mut r2).unwrap();
        assert_eq!((d1, &out), (d2, &o2));
        assert!(aug.apply(&rgb[1..], &mut o2, &mut r2).is_err());
    }
}
