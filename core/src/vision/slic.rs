//! SLIC superpixels (Achanta et al., "SLIC Superpixels Compared to State-of-the-Art
//! Superpixel Methods", TPAMI 2012): the segmentation WVN (Frey et al. 2023) spreads its
//! footprint labels over, here the alternative terrain mask `T_M` of the paper's mask
//! ablation ("Ablation Studies", the `T_S` and `T_M` table; [`crate::vision::MaskKind`]).
//!
//! [`Slic`] segments one camera frame for a patch grid `[h, w]`:
//!
//! 1. the frame is box-averaged to a thumbnail of [`PIXELS_PER_PATCH`] x
//!    [`PIXELS_PER_PATCH`] pixels per patch (the backbone stretches the frame over its input,
//!    so thumbnail blocks and patches cover the same ground) and converted to CIELAB (sRGB,
//!    D65);
//! 2. k-means in (L, a, b, x, y), each centre searching its `2S x 2S` window, distance
//!    `d_lab^2 + (d_xy / S)^2 m^2` with `S = sqrt(N / K)` and `m` the compactness; the
//!    centres start on a grid of step `S`, each moved to the lowest colour gradient of its
//!    3 x 3 neighbourhood; [`ITERATIONS`] = 10 rounds (the paper's);
//! 3. connectivity: a 4-connected component smaller than a quarter of the mean superpixel
//!    joins the segment it touches first in raster order (Achanta's
//!    `EnforceLabelConnectivity`);
//! 4. each patch takes the superpixel that covers most of its block (ties: the lower id);
//!    the patches' segment ids are renumbered `0..` in row-major order of first appearance.
//!
//! Every buffer is sized in [`Slic::new`]; [`Slic::segment_rgb8`] does not allocate.

use crate::CoreError;

/// Thumbnail pixels per patch side.
pub const PIXELS_PER_PATCH: usize = 4;
/// k-means rounds (Achanta et al.: 10 suffice for most images).
pub const ITERATIONS: usize = 10;

const NONE: u32 = u32::MAX;

/// The SLIC segmenter for one patch grid (see the module docs).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Slic {
    grid: [usize; 2],
    /// Thumbnail `[height, width]`.
    size: [usize; 2],
    /// Centres per axis `[rows, cols]`.
    centres_grid: [usize; 2],
    compactness: f32,
    lab: Vec<[f32; 3]>,
    centres: Vec<[f32; 5]>,
    sums: Vec<[f32; 6]>,
    label: Vec<u32>,
    dist: Vec<f32>,
    connected: Vec<u32>,
    queue: Vec<u32>,
    remap: Vec<u32>,
}

impl Slic {
    /// A segmenter into about `segments` superpixels for a `grid = [h, w]` patch grid, with
    /// compactness `m` (SLIC's and WVN's default: 10).
    pub fn new(grid: [usize; 2], segments: usize, compactness: f32) -> Result<Slic, CoreError> {
        let size = [grid[0] * PIXELS_PER_PATCH, grid[1] * PIXELS_PER_PATCH];
        let n = size[0] * size[1];
        if n == 0 {
            return Err(CoreError::Shape {
                what: "SLIC patch grid",
                expected: 1,
                got: 0,
            });
        }
        if segments < 1 || segments > n {
            return CoreError::invalid("vision.slic_segments", "must lie in 1..=thumbnail pixels");
        }
        if !(compactness.is_finite() && compactness > 0.0) {
            return CoreError::invalid("vision.slic_compactness", "must be finite and > 0");
        }
        let step = (n as f64 / segments as f64).sqrt();
        let along = |len: usize| ((len as f64 / step).round() as usize).clamp(1, len);
        let centres_grid = [along(size[0]), along(size[1])];
        let k = centres_grid[0] * centres_grid[1];
        Ok(Slic {
            grid,
            size,
            centres_grid,
            compactness,
            lab: vec![[0.0; 3]; n],
            centres: vec![[0.0; 5]; k],
            sums: vec![[0.0; 6]; k],
            label: vec![0; n],
            dist: vec![0.0; n],
            connected: vec![NONE; n],
            queue: vec![0; n],
            remap: vec![NONE; n],
        })
    }

    /// Thumbnail `[height, width]`.
    pub fn size(&self) -> [usize; 2] {
        self.size
    }

    /// The thumbnail's connected superpixel label per pixel (row-major) of the last call.
    pub fn pixel_labels(&self) -> &[u32] {
        &self.connected
    }

    /// Segments an rgb8 frame (`3 * width * height` bytes) and writes each patch's segment
    /// id into `patch_segments` (`h * w`); returns the number of distinct segments.
    pub fn segment_rgb8(
        &mut self,
        width: usize,
        height: usize,
        rgb: &[u8],
        patch_segments: &mut [u32],
    ) -> Result<usize, CoreError> {
        CoreError::check_len("SLIC frame bytes", 3 * width * height, rgb.len())?;
        CoreError::check_len(
            "SLIC patch segments",
            self.grid[0] * self.grid[1],
            patch_segments.len(),
        )?;
        if width == 0 || height == 0 {
            return Err(CoreError::Shape {
                what: "SLIC frame size",
                expected: 1,
                got: 0,
            });
        }
        self.thumbnail(width, height, rgb);
        self.seed();
        for _ in 0..ITERATIONS {
            self.assign();
            self.update();
        }
        self.enforce_connectivity();
        Ok(self.vote(patch_segments))
    }

    /// Box-average into the thumbnail, then CIELAB.
    fn thumbnail(&mut self, width: usize, height: usize, rgb: &[u8]) {
        let [th, tw] = self.size;
        let span = |i: usize, len: usize, t: usize| {
            let a = i * len / t;
            (a, ((i + 1) * len / t).max(a + 1).min(len))
        };
        for ty in 0..th {
            let (y0, y1) = span(ty, height, th);
            for tx in 0..tw {
                let (x0, x1) = span(tx, width, tw);
                let mut acc = [0u32; 3];
                for y in y0..y1 {
                    for x in x0..x1 {
                        let o = 3 * (y * width + x);
                        for (a, v) in acc.iter_mut().zip(&rgb[o..o + 3]) {
                            *a += u32::from(*v);
                        }
                    }
                }
                let count = ((y1 - y0) * (x1 - x0)) as f32;
                self.lab[ty * tw + tx] = srgb_to_lab(acc.map(|a| a as f32 / count / 255.0));
            }
        }
    }

    fn gradient(&self, y: usize, x: usize) -> f32 {
        let [th, tw] = self.size;
        let at = |y: usize, x: usize| self.lab[y * tw + x];
        let d =
            |a: [f32; 3], b: [f32; 3]| a.iter().zip(&b).map(|(p, q)| (p - q).powi(2)).sum::<f32>();
        let (xl, xr) = (x.saturating_sub(1), (x + 1).min(tw - 1));
        let (yu, yd) = (y.saturating_sub(1), (y + 1).min(th - 1));
        d(at(y, xr), at(y, xl)) + d(at(yd, x), at(yu, x))
    }

    /// Centres on the seed grid, each moved to its 3 x 3 neighbourhood's lowest gradient;
    /// every pixel starts in its grid cell's centre.
    fn seed(&mut self) {
        let ([th, tw], [cr, cc]) = (self.size, self.centres_grid);
        for r in 0..cr {
            for c in 0..cc {
                let y = ((2 * r + 1) * th / (2 * cr)).min(th - 1);
                let x = ((2 * c + 1) * tw / (2 * cc)).min(tw - 1);
                let mut best = (f32::INFINITY, y, x);
                for yy in y.saturating_sub(1)..=(y + 1).min(th - 1) {
                    for xx in x.saturating_sub(1)..=(x + 1).min(tw - 1) {
                        let g = self.gradient(yy, xx);
                        if g < best.0 {
                            best = (g, yy, xx);
                        }
                    }
                }
                let (_, y, x) = best;
                let l = self.lab[y * tw + x];
                self.centres[r * cc + c] = [l[0], l[1], l[2], x as f32, y as f32];
            }
        }
        for y in 0..th {
            for x in 0..tw {
                let (r, c) = (y * cr / th, x * cc / tw);
                self.label[y * tw + x] = (r * cc + c) as u32;
            }
        }
    }

    fn step(&self) -> f32 {
        ((self.size[0] * self.size[1]) as f32 / self.centres.len() as f32).sqrt()
    }

    fn assign(&mut self) {
        let [th, tw] = self.size;
        let s = self.step();
        let spatial = (self.compactness / s).powi(2);
        self.dist.fill(f32::INFINITY);
        for (k, ce) in self.centres.iter().enumerate() {
            let lo = |v: f32| (v - s).floor().max(0.0) as usize;
            let hi = |v: f32, len: usize| ((v + s).ceil() as usize).min(len - 1);
            for y in lo(ce[4])..=hi(ce[4], th) {
                for x in lo(ce[3])..=hi(ce[3], tw) {
                    let i = y * tw + x;
                    let l = self.lab[i];
                    let dc =
                        (l[0] - ce[0]).powi(2) + (l[1] - ce[1]).powi(2) + (l[2] - ce[2]).powi(2);
                    let ds = (x as f32 - ce[3]).powi(2) + (y as f32 - ce[4]).powi(2);
                    let d = dc + ds * spatial;
                    if d < self.dist[i] {
                        self.dist[i] = d;
                        self.label[i] = k as u32;
                    }
                }
            }
        }
    }

    fn update(&mut self) {
        let tw = self.size[1];
        self.sums.fill([0.0; 6]);
        for (i, (&k, l)) in self.label.iter().zip(&self.lab).enumerate() {
            let s = &mut self.sums[k as usize];
            let (x, y) = ((i % tw) as f32, (i / tw) as f32);
            for (a, v) in s.iter_mut().zip([l[0], l[1], l[2], x, y, 1.0]) {
                *a += v;
            }
        }
        for (c, s) in self.centres.iter_mut().zip(&self.sums) {
            if s[5] > 0.0 {
                for (cv, sv) in c.iter_mut().zip(s) {
                    *cv = sv / s[5];
                }
            }
        }
    }

    /// Relabels the pixels into 4-connected components; a component below a quarter of
    /// the mean superpixel size joins the component adjacent to its first pixel.
    fn enforce_connectivity(&mut self) {
        let [th, tw] = self.size;
        let n = th * tw;
        let min_size = (n / self.centres.len() / 4).max(1);
        self.connected.fill(NONE);
        let mut next = 0u32;
        for start in 0..n {
            if self.connected[start] != NONE {
                continue;
            }
            // Raster order: the left and upper neighbours are already relabelled.
            let [left, _, up, _] = neighbours4(start, [th, tw]);
            let adjacent = [left, up]
                .into_iter()
                .flatten()
                .map(|j| self.connected[j])
                .find(|&c| c != NONE);
            let own = self.label[start];
            self.connected[start] = next;
            self.queue[0] = start as u32;
            let (mut head, mut len) = (0usize, 1usize);
            while head < len {
                let i = self.queue[head] as usize;
                head += 1;
                for j in neighbours4(i, [th, tw]).into_iter().flatten() {
                    if self.connected[j] == NONE && self.label[j] == own {
                        self.connected[j] = next;
                        self.queue[len] = j as u32;
                        len += 1;
                    }
                }
            }
            match adjacent {
                Some(a) if len < min_size => {
                    for q in &self.queue[..len] {
                        self.connected[*q as usize] = a;
                    }
                }
                _ => next += 1,
            }
        }
    }

    /// Each patch's majority superpixel, renumbered in order of first appearance.
    fn vote(&mut self, out: &mut [u32]) -> usize {
        let ([gh, gw], tw, p) = (self.grid, self.size[1], PIXELS_PER_PATCH);
        self.remap.fill(NONE);
        let mut distinct = 0u32;
        for r in 0..gh {
            for c in 0..gw {
                let px = |k: usize| self.connected[(r * p + k / p) * tw + c * p + k % p];
                let mut best = (0usize, NONE);
                for a in 0..p * p {
                    let la = px(a);
                    let count = (0..p * p).filter(|&b| px(b) == la).count();
                    if count > best.0 || (count == best.0 && la < best.1) {
                        best = (count, la);
                    }
                }
                let m = &mut self.remap[best.1 as usize];
                if *m == NONE {
                    *m = distinct;
                    distinct += 1;
                }
                out[r * gw + c] = *m;
            }
        }
        distinct as usize
    }
}

/// The 4-neighbours (left, right, up, down) of pixel `i` in a row-major `[height, width]`
/// image, `None` past an edge.
fn neighbours4(i: usize, [h, w]: [usize; 2]) -> [Option<usize>; 4] {
    let (y, x) = (i / w, i % w);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < w).then(|| i + 1),
        (y > 0).then(|| i - w),
        (y + 1 < h).then(|| i + w),
    ]
}

/// sRGB in [0, 1] to CIELAB (D65 white).
fn srgb_to_lab(rgb: [f32; 3]) -> [f32; 3] {
    let lin = rgb.map(|c| {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    });
    let [r, g, b] = lin;
    let xyz = [
        (0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b) / 0.950_47,
        0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b,
        (0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b) / 1.088_83,
    ];
    let f = xyz.map(|t| {
        if t > 0.008_856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    });
    [
        116.0 * f[1] - 16.0,
        500.0 * (f[0] - f[1]),
        200.0 * (f[1] - f[2]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w x h` frame of two colours split at column `split`, with mild noise.
    fn two_colour_frame(w: usize, h: usize, split: usize) -> Vec<u8> {
        let mut rgb = Vec::with_capacity(3 * w * h);
        for y in 0..h {
            for x in 0..w {
                let n = ((x * 7 + y * 13) % 5) as u8;
                let c = if x < split {
                    [40 + n, 120 + n, 40]
                } else {
                    [200, 180 + n, 120 + n]
                };
                rgb.extend_from_slice(&c);
            }
        }
        rgb
    }

    #[test]
    fn vision_slic_superpixels_follow_a_colour_edge_and_stay_connected() {
        // A 6 x 8 patch grid (24 x 32 thumbnail); the frame's colour edge lies between
        // patch columns 2 and 3, off the seed grid.
        let (grid, w, h) = ([6, 8], 160, 120);
        let rgb = two_colour_frame(w, h, 60);
        let mut slic = Slic::new(grid, 12, 10.0).unwrap();
        let mut seg = vec![0u32; 48];
        let n = slic.segment_rgb8(w, h, &rgb, &mut seg).unwrap();
        assert!((2..=48).contains(&n), "{n} segments");
        // No segment holds patches from both sides of the edge.
        for (p, &s) in seg.iter().enumerate() {
            for (q, &t) in seg.iter().enumerate() {
                if s == t {
                    assert_eq!(
                        p % 8 < 3,
                        q % 8 < 3,
                        "patches {p} and {q} share segment {s}"
                    );
                }
            }
        }
        // Ids are dense, in order of first appearance.
        assert_eq!(seg[0], 0);
        assert_eq!(*seg.iter().max().unwrap() as usize + 1, n);
        // Every pixel label is one 4-connected region.
        let [th, tw] = slic.size();
        let labels = slic.pixel_labels().to_vec();
        let regions = *labels.iter().max().unwrap() as usize + 1;
        for r in 0..regions as u32 {
            let pixels: Vec<usize> = (0..th * tw).filter(|&i| labels[i] == r).collect();
            let mut seen = vec![false; th * tw];
            let mut stack = vec![pixels[0]];
            seen[pixels[0]] = true;
            let mut reached = 0;
            while let Some(i) = stack.pop() {
                reached += 1;
                for j in neighbours4(i, [th, tw]).into_iter().flatten() {
                    if labels[j] == r && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            assert_eq!(reached, pixels.len(), "superpixel {r} is not connected");
        }
        // A uniform frame: compact superpixels on the seed grid, about K of them.
        let flat = vec![90u8; 3 * w * h];
        let n = slic.segment_rgb8(w, h, &flat, &mut seg).unwrap();
        assert!((6..=24).contains(&n), "{n} segments on a flat frame");
        // Bad shapes are errors, not panics.
        assert!(slic.segment_rgb8(w, h, &rgb[1..], &mut seg).is_err());
        assert!(slic.segment_rgb8(w, h, &rgb, &mut seg[1..]).is_err());
        assert!(Slic::new(grid, 0, 10.0).is_err());
        assert!(Slic::new(grid, 12, f32::NAN).is_err());
    }

    #[test]
    fn vision_slic_lab_matches_reference_values() {
        // sRGB white, black and pure red (CIE reference values).
        let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(&b).all(|(p, q)| (p - q).abs() < 0.2);
        assert!(close(srgb_to_lab([1.0; 3]), [100.0, 0.0, 0.0]));
        assert!(close(srgb_to_lab([0.0; 3]), [0.0, 0.0, 0.0]));
        assert!(close(srgb_to_lab([1.0, 0.0, 0.0]), [53.24, 80.09, 67.20]));
    }
}
