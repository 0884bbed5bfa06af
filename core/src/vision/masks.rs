//! Terrain masks `T_M` and the visual label `T_V` (paper, "Visual Traversability Estimation
//! Model": "grouping footprint features with cosine similarity greater than threshold `c`
//! into segments ... We compute the final traversability mask `T_V` by averaging `T_F`
//! within each segment of `T_M`").
//!
//! On one keyframe's patch grid: the footprint patches (weight > 0) whose features have
//! cosine > `c` to each other form one segment (union-find, so similarity chains join); an
//! unlabelled patch joins the segment of its most similar footprint patch if that cosine
//! exceeds `c`, else stays unlabelled. `T_V` of a segment is its area-weighted mean `T_F`
//! (`sum score_sum / sum weight` over its footprint patches). Cost `O(F * hw * D)` for `F`
//! footprint patches; everything is preallocated for the full grid in `new`.
//!
//! [`mask_quality`] scores the joined patches against a ground-truth terrain grid (to choose
//! `c` per backbone).

use crate::CoreError;

/// No segment / no source patch.
pub const UNLABELLED: u32 = u32::MAX;

/// Counts of one [`TerrainMasks::build`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MaskStats {
    pub footprint_patches: u32,
    /// Unlabelled patches that joined a segment.
    pub joined_patches: u32,
    pub segments: u32,
}

/// Precision and recall of the joined patches against ground truth (see [`mask_quality`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaskQuality {
    pub precision: f64,
    pub recall: f64,
    /// Joined patches (precision's denominator).
    pub joined: u32,
    /// Non-footprint patches whose terrain some footprint patch has (recall's denominator).
    pub relevant: u32,
}

/// The mask builder for one patch-grid size.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TerrainMasks {
    patches: usize,
    dim: usize,
    unit: Vec<f32>,
    footprints: Vec<u32>,
    parent: Vec<u32>,
    seg_sum: Vec<f32>,
    seg_weight: Vec<f32>,
    source: Vec<u32>,
    t_v: Vec<f32>,
}

impl TerrainMasks {
    pub fn new(patches: usize, dim: usize) -> TerrainMasks {
        TerrainMasks {
            patches,
            dim,
            unit: vec![0.0; patches * dim],
            footprints: Vec::with_capacity(patches),
            parent: vec![0; patches],
            seg_sum: vec![0.0; patches],
            seg_weight: vec![0.0; patches],
            source: vec![UNLABELLED; patches],
            t_v: vec![f32::NAN; patches],
        }
    }

    /// `T_V` per patch (NaN = unlabelled) of the last build.
    pub fn t_v(&self) -> &[f32] {
        &self.t_v
    }

    /// Per patch, the footprint patch it took its label through (itself for footprint
    /// patches), or [`UNLABELLED`].
    pub fn source(&self) -> &[u32] {
        &self.source
    }

    fn root(&self, mut p: u32) -> u32 {
        while self.parent[p as usize] != p {
            p = self.parent[p as usize];
        }
        p
    }

    fn cos(&self, a: usize, b: usize) -> f32 {
        let d = self.dim;
        let (x, y) = (
            &self.unit[a * d..(a + 1) * d],
            &self.unit[b * d..(b + 1) * d],
        );
        x.iter().zip(y).map(|(p, q)| p * q).sum()
    }

    /// Builds `T_M` / `T_V` from a keyframe's `features` `[hw][D]` and footprint
    /// accumulators (`score_sum`, `weight` per patch) with threshold `c`.
    pub fn build(
        &mut self,
        features: &[f32],
        score_sum: &[f32],
        weight: &[f32],
        c: f32,
    ) -> Result<MaskStats, CoreError> {
        let (n, d) = (self.patches, self.dim);
        for (what, len, want) in [
            ("mask features", features.len(), n * d),
            ("mask score sums", score_sum.len(), n),
            ("mask weights", weight.len(), n),
        ] {
            if len != want {
                return Err(CoreError::Shape {
                    what,
                    expected: want,
                    got: len,
                });
            }
        }
        for (u, f) in self.unit.chunks_exact_mut(d).zip(features.chunks_exact(d)) {
            let norm = f.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
            for (a, b) in u.iter_mut().zip(f) {
                *a = b / norm;
            }
        }
        self.footprints.clear();
        self.footprints
            .extend((0..n as u32).filter(|&p| weight[p as usize] > 0.0));
        for (p, parent) in self.parent.iter_mut().enumerate() {
            *parent = p as u32;
        }
        let mut stats = MaskStats {
            footprint_patches: self.footprints.len() as u32,
            ..MaskStats::default()
        };
        for i in 0..self.footprints.len() {
            for j in 0..i {
                let (a, b) = (self.footprints[i], self.footprints[j]);
                if self.cos(a as usize, b as usize) > c {
                    let (ra, rb) = (self.root(a), self.root(b));
                    self.parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
        self.seg_sum.fill(0.0);
        self.seg_weight.fill(0.0);
        for &p in &self.footprints {
            let r = self.root(p) as usize;
            stats.segments += u32::from(r == p as usize);
            self.seg_sum[r] += score_sum[p as usize];
            self.seg_weight[r] += weight[p as usize];
        }
        for (p, &wp) in weight.iter().enumerate() {
            let best = if wp > 0.0 {
                Some(p as u32)
            } else {
                let mut best = (c, None);
                for &f in &self.footprints {
                    let s = self.cos(p, f as usize);
                    if s > best.0 {
                        best = (s, Some(f));
                    }
                }
                stats.joined_patches += u32::from(best.1.is_some());
                best.1
            };
            self.source[p] = best.unwrap_or(UNLABELLED);
            self.t_v[p] = best.map_or(f32::NAN, |f| {
                let r = self.root(f) as usize;
                self.seg_sum[r] / self.seg_weight[r]
            });
        }
        Ok(stats)
    }
}

impl TerrainMasks {
    /// Builds `T_M` / `T_V` from superpixels instead of feature cosine (the mask ablation's
    /// SLIC row): `segments` holds a segment id `< h * w` per patch ([`crate::vision::Slic`]);
    /// every patch of a segment that footprints hit takes the segment's area-weighted mean
    /// `T_F` through the segment's first footprint patch (its [`TerrainMasks::source`]); the
    /// other patches stay unlabelled.
    pub fn build_segments(
        &mut self,
        segments: &[u32],
        score_sum: &[f32],
        weight: &[f32],
    ) -> Result<MaskStats, CoreError> {
        let n = self.patches;
        for (what, len) in [
            ("mask segments", segments.len()),
            ("mask score sums", score_sum.len()),
            ("mask weights", weight.len()),
        ] {
            CoreError::check_len(what, n, len)?;
        }
        if let Some(&bad) = segments.iter().find(|&&s| s as usize >= n) {
            return Err(CoreError::Shape {
                what: "mask segment id",
                expected: n,
                got: bad as usize,
            });
        }
        self.seg_sum.fill(0.0);
        self.seg_weight.fill(0.0);
        // `parent[segment]`: the segment's first footprint patch.
        self.parent.fill(UNLABELLED);
        let mut stats = MaskStats::default();
        for (p, (&s, &w)) in segments.iter().zip(weight).enumerate() {
            if w > 0.0 {
                let s = s as usize;
                stats.footprint_patches += 1;
                if self.parent[s] == UNLABELLED {
                    self.parent[s] = p as u32;
                    stats.segments += 1;
                }
                self.seg_sum[s] += score_sum[p];
                self.seg_weight[s] += w;
            }
        }
        for (p, &s) in segments.iter().enumerate() {
            let s = s as usize;
            let labelled = self.seg_weight[s] > 0.0;
            stats.joined_patches += u32::from(labelled && weight[p] <= 0.0);
            self.source[p] = if weight[p] > 0.0 {
                p as u32
            } else {
                self.parent[s]
            };
            self.t_v[p] = if labelled {
                self.seg_sum[s] / self.seg_weight[s]
            } else {
                f32::NAN
            };
        }
        Ok(stats)
    }
}

/// Precision: the fraction of joined patches (labelled through a footprint patch other than
/// themselves) whose ground-truth terrain equals their source footprint patch's. Recall: of
/// the non-footprint patches whose terrain some footprint patch has, the fraction joined
/// with the right terrain. `gt` holds one terrain id per patch; `source` and `weight` are
/// [`TerrainMasks::source`] and the keyframe's footprint weights. Empty denominators give 1.
pub fn mask_quality(source: &[u32], weight: &[f32], gt: &[u32]) -> MaskQuality {
    let (mut correct, mut joined, mut hit, mut relevant) = (0u32, 0u32, 0u32, 0u32);
    for p in 0..gt.len() {
        if weight[p] > 0.0 {
            continue;
        }
        let reachable = (0..gt.len()).any(|f| weight[f] > 0.0 && gt[f] == gt[p]);
        let right = source[p] != UNLABELLED && gt[source[p] as usize] == gt[p];
        joined += u32::from(source[p] != UNLABELLED);
        correct += u32::from(right);
        relevant += u32::from(reachable);
        hit += u32::from(right && reachable);
    }
    let ratio = |a: u32, b: u32| {
        if b == 0 {
            1.0
        } else {
            f64::from(a) / f64::from(b)
        }
    };
    MaskQuality {
        precision: ratio(correct, joined),
        recall: ratio(hit, relevant),
        joined,
        relevant,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::tests::two_cluster_features;

    #[test]
    fn vision_masks_spread_footprints_over_their_cluster_only() {
        // 4 x 4 grid; the left half is cluster 0, the right half cluster 1 (D = 8).
        let (grid, dim) = ([4, 4], 8);
        let (features, gt) = two_cluster_features(grid, dim, 0.05, 3);
        let mut sums = vec![0.0; 16];
        let mut weight = vec![0.0; 16];
        // Two footprints on cluster 0 (scores 0.9 with area 0.3, 0.6 with area 0.1), none on
        // cluster 1.
        for (p, s, a) in [(4usize, 0.9f32, 0.3f32), (9, 0.6, 0.1)] {
            sums[p] += s * a;
            weight[p] += a;
        }
        assert_eq!((gt[4], gt[9]), (0, 0));
        let mut masks = TerrainMasks::new(16, dim);
        let stats = masks.build(&features, &sums, &weight, 0.95).unwrap();
        assert_eq!(stats.footprint_patches, 2);
        assert_eq!(stats.segments, 1, "both footprints are one terrain");
        let t_v = (0.9 * 0.3 + 0.6 * 0.1) / 0.4;
        for (p, &terrain) in gt.iter().enumerate() {
            if terrain == 0 {
                assert!((masks.t_v()[p] - t_v).abs() < 1e-6, "patch {p}");
            } else {
                assert!(masks.t_v()[p].is_nan(), "patch {p} of the other terrain");
            }
        }
        assert_eq!(stats.joined_patches, 6);
        let q = mask_quality(masks.source(), &weight, &gt);
        assert_eq!(
            (q.precision, q.recall, q.joined, q.relevant),
            (1.0, 1.0, 6, 6)
        );
        // A threshold below the clusters' mutual cosine merges everything: precision drops.
        masks.build(&features, &sums, &weight, -1.0).unwrap();
        let q = mask_quality(masks.source(), &weight, &gt);
        assert_eq!(q.joined, 14);
        assert!((q.precision - 6.0 / 14.0).abs() < 1e-12 && q.recall == 1.0);
        assert!(masks.build(&features[1..], &sums, &weight, 0.9).is_err());
    }

    #[test]
    fn vision_superpixel_masks_spread_footprints_over_their_segment_only() {
        // 4 x 4 grid in three segments: left half 0, top right 1, bottom right 2.
        let seg: Vec<u32> = (0..16u32)
            .map(|p| match (p % 4 < 2, p / 4 < 2) {
                (true, _) => 0,
                (false, true) => 1,
                (false, false) => 2,
            })
            .collect();
        let mut sums = vec![0.0; 16];
        let mut weight = vec![0.0; 16];
        // Footprints in segment 0 (patches 4, 9) and segment 1 (patch 3); none in 2.
        for (p, s, a) in [(4usize, 0.9f32, 0.3f32), (9, 0.6, 0.1), (3, 0.2, 0.5)] {
            sums[p] += s * a;
            weight[p] += a;
        }
        let mut masks = TerrainMasks::new(16, 8);
        let stats = masks.build_segments(&seg, &sums, &weight).unwrap();
        assert_eq!(
            (
                stats.footprint_patches,
                stats.segments,
                stats.joined_patches
            ),
            (3, 2, 8 - 2 + 4 - 1)
        );
        let t0 = (0.9 * 0.3 + 0.6 * 0.1) / 0.4;
        for (p, (&t, &s)) in masks.t_v().iter().zip(&seg).enumerate() {
            match s {
                0 => assert!((t - t0).abs() < 1e-6, "patch {p}"),
                1 => assert!((t - 0.2).abs() < 1e-6, "patch {p}"),
                _ => assert!(t.is_nan() && masks.source()[p] == UNLABELLED, "patch {p}"),
            }
        }
        assert_eq!(
            (masks.source()[0], masks.source()[9], masks.source()[2]),
            (4, 9, 3)
        );
        let mut bad = seg.clone();
        bad[0] = 16;
        assert!(masks.build_segments(&bad, &sums, &weight).is_err());
        assert!(masks.build_segments(&seg[1..], &sums, &weight).is_err());
    }
}
