//! From camera frames and scored windows to training images (paper, "Visual Traversability
//! Estimation Model": footprints `T_F` of the windows the robot experienced, projected into
//! the past frames that saw that ground, grown into terrain masks `T_M` and averaged into the
//! visual label `T_V`).
//!
//! [`FrameLabeller`] owns the [`KeyframeStore`], the [`FootprintProjector`] and the
//! [`TerrainMasks`]. Frames are offered with their camera pose, scored windows with the base
//! pose at their stamp; a keyframe is *finished* once no later window can still label it
//! (it is older than `label_horizon_s`), and [`FrameLabeller::next_finished`] then builds its
//! masks and hands out its features with `T_V` on the patch grid ([`LabelledFrame`]). A
//! finished keyframe that no footprint reached is skipped (counted). All buffers come from
//! `new`; nothing allocates per call.

use nalgebra::Isometry3;

use crate::camera::CameraSpec;
use crate::vision::{
    FootprintProjector, KeyframeStore, MaskStats, ProjectionStats, PushOutcome, TerrainMasks,
    VisionConfig,
};
use crate::CoreError;

/// A finished keyframe: features `[h*w][D]`, `T_V` per patch (NaN = unlabelled) and the
/// footprint weight per patch (the area of footprints that hit it; for mask quality).
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledFrame {
    pub stamp: f64,
    pub features: Vec<f32>,
    pub t_v: Vec<f32>,
    pub footprint: Vec<f32>,
    pub mask: MaskStats,
}

impl LabelledFrame {
    pub fn new(patches: usize, dim: usize) -> LabelledFrame {
        LabelledFrame {
            stamp: 0.0,
            features: vec![0.0; patches * dim],
            t_v: vec![f32::NAN; patches],
            footprint: vec![0.0; patches],
            mask: MaskStats::default(),
        }
    }

    /// Copies `other` in (same sizes; no allocation).
    pub fn copy_from(&mut self, other: &LabelledFrame) {
        self.stamp = other.stamp;
        self.features.copy_from_slice(&other.features);
        self.t_v.copy_from_slice(&other.t_v);
        self.footprint.copy_from_slice(&other.footprint);
        self.mask = other.mask;
    }
}

/// Keyframes, footprints and masks of one camera.
#[derive(Debug, Clone)]
pub struct FrameLabeller {
    store: KeyframeStore,
    projector: FootprintProjector,
    masks: TerrainMasks,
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
        Ok(FrameLabeller {
            store,
            projector: FootprintProjector::new(cfg)?,
            masks: TerrainMasks::new(grid[0] * grid[1], dim),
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

    /// Offers a frame (`odom <- optical` at `stamp`) to the keyframe store.
    pub fn push_frame(
        &mut self,
        stamp: f64,
        odom_from_camera: &Isometry3<f64>,
        features: &[f32],
    ) -> Result<PushOutcome, CoreError> {
        self.store.push(stamp, odom_from_camera, features)
    }

    /// Projects the footprint of the window scored `score` at `stamp` (base pose
    /// `odom_from_base`) into every keyframe that sees it.
    pub fn label(
        &mut self,
        stamp: f64,
        odom_from_base: &Isometry3<f64>,
        score: f32,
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
            if kf.weight.iter().all(|w| *w <= 0.0) {
                self.unlabelled += 1;
                continue;
            }
            out.mask = self
                .masks
                .build(kf.features, kf.score_sum, kf.weight, self.threshold)?;
            out.stamp = kf.stamp;
            out.features.copy_from_slice(kf.features);
            out.t_v.copy_from_slice(self.masks.t_v());
            out.footprint.copy_from_slice(kf.weight);
            return Ok(true);
        }
        Ok(false)
    }
}
