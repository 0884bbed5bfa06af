//! From camera frames and scored windows to training images (paper, "Visual Traversability
//! Estimation Model": footprints `T_F` of the windows the robot experienced, projected into
//! the past frames that saw that ground, grown into terrain masks `T_M` and averaged into the
//! visual label `T_V`).
//!
//! [`FrameLabeller`] owns the [`KeyframeStore`], the [`FootprintProjector`] and the
//! [`TerrainMasks`]. Frames are offered with their camera pose, scored windows with the base
//! pose at their stamp; a keyframe is *finished* once no later window can still label it
//! (it is older than `label_horizon_s`), and [`FrameLabeller::next_finished`] then builds its
//! masks and hands out its features with `T_V` on the patch grid ([`LabelledFrame`]).
//! Windows offered before scores exist (the VAE's reference interval, before base training)
//! only mark where the robot walked: a keyframe that only such footprints reached is handed
//! out without labels, with its terrain region (those footprints grown by the same masks),
//! which is what `F_A` needs from the reference interval's images. A finished keyframe that
//! no footprint reached is skipped (counted). All buffers come from `new`; nothing allocates
//! per call.

use nalgebra::Isometry3;

use crate::camera::CameraSpec;
use crate::vision::{
    FootprintProjector, Keyframe, KeyframeStore, MaskKind, MaskStats, ProjectionStats, PushOutcome,
    Slic, TerrainMasks, VisionConfig,
};
use crate::CoreError;

/// A finished keyframe: features `[h*w][D]`, `T_V` per patch (NaN = unlabelled), the
/// footprint weight per patch (the area of scored footprints that hit it; for mask quality)
/// and the terrain region per patch (in a segment grown from any footprint, scored or not).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LabelledFrame {
    pub stamp: f64,
    pub features: Vec<f32>,
    pub t_v: Vec<f32>,
    pub footprint: Vec<f32>,
    pub terrain: Vec<bool>,
    pub mask: MaskStats,
}

impl LabelledFrame {
    pub fn new(patches: usize, dim: usize) -> LabelledFrame {
        LabelledFrame {
            stamp: 0.0,
            features: vec![0.0; patches * dim],
            t_v: vec![f32::NAN; patches],
            footprint: vec![0.0; patches],
            terrain: vec![false; patches],
            mask: MaskStats::default(),
        }
    }

    /// Whether any patch has a label (a frame of only unscored footprints has none).
    pub fn has_labels(&self) -> bool {
        self.t_v.iter().any(|v| v.is_finite())
    }

    /// Copies `other` in (same sizes; no allocation).
    pub fn copy_from(&mut self, other: &LabelledFrame) {
        self.stamp = other.stamp;
        self.features.copy_from_slice(&other.features);
        self.t_v.copy_from_slice(&other.t_v);
        self.footprint.copy_from_slice(&other.footprint);
        self.terrain.copy_from_slice(&other.terrain);
        self.mask = other.mask;
    }
}

/// Keyframes, footprints and masks of one camera.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FrameLabeller {
    store: KeyframeStore,
    projector: FootprintProjector,
    masks: TerrainMasks,
    /// The superpixel segmenter under `masks = "slic"`.
    slic: Option<Slic>,
    threshold: f32,
    horizon_s: f64,
    /// Stamp of the last finished keyframe.
    last_finished: f64,
    /// Finished keyframes no footprint reached.
    unlabelled: u64,
}

impl FrameLabeller {
    /// For a backbone with input `[width, height]` px and a `grid` of `dim`-wide features.
    pub fn new(
        cfg: &VisionConfig,
        camera: &CameraSpec,
        input: [u32; 2],
        grid: [usize; 2],
        dim: usize,
    ) -> Result<FrameLabeller, CoreError> {
        let store = KeyframeStore::new(cfg, camera, input, grid, dim)?;
        let patches = grid[0] * grid[1];
        let slic = match cfg.masks {
            MaskKind::Cosine => None,
            MaskKind::Slic => {
                let k = match cfg.slic_segments {
                    0 => (patches / 16).max(2),
                    k => k,
                };
                Some(Slic::new(grid, k, cfg.slic_compactness)?)
            }
        };
        Ok(FrameLabeller {
            store,
            projector: FootprintProjector::new(cfg)?,
            masks: TerrainMasks::new(patches, dim),
            slic,
            threshold: cfg.mask_threshold,
            horizon_s: cfg.label_horizon_s,
            last_finished: f64::NEG_INFINITY,
            unlabelled: 0,
        })
    }

    pub fn store(&self) -> &KeyframeStore {
        &self.store
    }

    /// The masks of the last finished keyframe (for [`crate::vision::mask_quality`]).
    pub fn masks(&self) -> &TerrainMasks {
        &self.masks
    }

    /// Finished keyframes that no footprint reached.
    pub fn unlabelled(&self) -> u64 {
        self.unlabelled
    }

    /// Offers a frame (`odom <- optical` at `stamp`) to the keyframe store; `image` is the
    /// frame itself (`(width, height, rgb8)`), which the superpixel masks segment when it
    /// becomes a keyframe (required under `masks = "slic"`, unused otherwise).
    pub fn push_frame(
        &mut self,
        stamp: f64,
        odom_from_camera: &Isometry3<f64>,
        features: &[f32],
        image: Option<(usize, usize, &[u8])>,
    ) -> Result<PushOutcome, CoreError> {
        if self.slic.is_some() && image.is_none() {
            return Err(CoreError::NotEnoughData {
                what: "keyframe images for the SLIC masks",
                have: 0,
                need: 1,
            });
        }
        let outcome = self.store.push(stamp, odom_from_camera, features)?;
        if let (PushOutcome::Stored, Some(slic), Some((w, h, rgb))) =
            (outcome, self.slic.as_mut(), image)
        {
            if let Some(segments) = self.store.newest_segments_mut() {
                slic.segment_rgb8(w, h, rgb, segments)?;
            }
        }
        Ok(outcome)
    }

    /// `T_M` / `T_V` of keyframe `kf` from the per-patch accumulators `sums` / `weights`.
    fn build_masks(
        masks: &mut TerrainMasks,
        kf: &Keyframe<'_>,
        sums: &[f32],
        weights: &[f32],
        c: f32,
    ) -> Result<MaskStats, CoreError> {
        if kf.segments.is_empty() {
            masks.build(kf.features, sums, weights, c)
        } else {
            masks.build_segments(kf.segments, sums, weights)
        }
    }

    /// Projects the footprint of the window scored `score` at `stamp` (base pose
    /// `odom_from_base`) into every keyframe that sees it (`None`: not scored yet, coverage
    /// only).
    pub fn label(
        &mut self,
        stamp: f64,
        odom_from_base: &Isometry3<f64>,
        score: Option<f32>,
    ) -> Result<ProjectionStats, CoreError> {
        self.projector
            .project(&mut self.store, stamp, odom_from_base, score)
    }

    /// The oldest keyframe older than `now - label_horizon_s` not handed out yet, with its
    /// masks built into `out`; `false` if none is finished. Keyframes without footprints are
    /// skipped (counted in [`FrameLabeller::unlabelled`]).
    pub fn next_finished(&mut self, now: f64, out: &mut LabelledFrame) -> Result<bool, CoreError> {
        for i in 0..self.store.len() {
            let Some(kf) = self.store.get(i) else { break };
            if kf.stamp <= self.last_finished {
                continue;
            }
            if kf.stamp >= now - self.horizon_s {
                return Ok(false);
            }
            self.last_finished = kf.stamp;
            if kf.coverage.iter().all(|w| *w <= 0.0) {
                self.unlabelled += 1;
                continue;
            }
            out.stamp = kf.stamp;
            out.features.copy_from_slice(kf.features);
            out.footprint.copy_from_slice(kf.weight);
            // The terrain region: every footprint grown by the masks. With unscored
            // footprints the masks are grown from the coverage first (T_F = 1 stands in for
            // the score; only membership is kept); otherwise it is the labelled region. The
            // scored build comes last: it is what `masks()` shows.
            let unscored = kf.coverage != kf.weight;
            if unscored {
                Self::build_masks(
                    &mut self.masks,
                    &kf,
                    kf.coverage,
                    kf.coverage,
                    self.threshold,
                )?;
                for (r, v) in out.terrain.iter_mut().zip(self.masks.t_v()) {
                    *r = v.is_finite();
                }
            }
            if kf.weight.iter().any(|w| *w > 0.0) {
                out.mask = Self::build_masks(
                    &mut self.masks,
                    &kf,
                    kf.score_sum,
                    kf.weight,
                    self.threshold,
                )?;
                out.t_v.copy_from_slice(self.masks.t_v());
            } else {
                out.t_v.fill(f32::NAN);
                out.mask = MaskStats::default();
            }
            if !unscored {
                for (r, v) in out.terrain.iter_mut().zip(&out.t_v) {
                    *r = v.is_finite();
                }
            }
            return Ok(true);
        }
        Ok(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::tests::ground_camera;
    use crate::vision::{HeadLearner, HeadShape, ReplayMode};

    /// Footprints from before scores exist (the reference interval before base training)
    /// hand out a frame with a terrain region and no labels: enough for `F_A`, not a
    /// training step; a scored footprint labels the same patch.
    #[test]
    fn vision_unscored_footprints_give_a_terrain_region_for_f_a_and_no_labels() {
        let cfg = VisionConfig {
            footprint_length_m: 0.2,
            footprint_width_m: 0.2,
            label_horizon_s: 5.0,
            ..VisionConfig::default()
        };
        let camera = ground_camera();
        let (grid, dim) = ([8, 8], 2);
        let features: Vec<f32> = (0..64).flat_map(|p| [1.0, (p % 8) as f32 * 0.01]).collect();
        let run = |score: Option<f32>| {
            let mut l = FrameLabeller::new(&cfg, &camera, [64, 64], grid, dim).unwrap();
            l.push_frame(10.0, &camera.base_from_camera(), &features, None)
                .unwrap();
            let ahead = Isometry3::translation(2.5, -0.4, 0.0);
            l.label(11.0, &ahead, score).unwrap();
            let mut f = LabelledFrame::new(64, dim);
            assert!(l.next_finished(100.0, &mut f).unwrap());
            (f, l.unlabelled())
        };
        let (unscored, skipped) = run(None);
        assert_eq!(skipped, 0);
        assert!(!unscored.has_labels());
        assert!(unscored.terrain[44], "the footprint's patch is terrain");
        assert!(unscored.footprint.iter().all(|w| *w == 0.0));
        let (scored, _) = run(Some(0.6));
        assert!((scored.t_v[44] - 0.6).abs() < 1e-6);
        assert_eq!(scored.terrain, unscored.terrain);

        let shape = HeadShape::new(&cfg, grid, dim).unwrap();
        let mut learner = HeadLearner::new(&cfg, shape, ReplayMode::Features, 1).unwrap();
        assert!(learner.learn(&unscored, true).unwrap().is_none());
        assert!(
            learner.predictor.ready,
            "F_A from the unlabelled reference frame"
        );
        assert_eq!(learner.steps(), 0);
    }
}
