//! The keyframe store (paper, "Visual Traversability Estimation Model": footprints are
//! projected "onto image coordinates using odometry ... and camera calibration", into the
//! past frames that saw the ground the robot later walked on; DESIGN.md "Footprints and
//! terrain masks").
//!
//! A bounded, preallocated ring of the most recent keyframes. Each holds the backbone patch
//! features `[h, w, D]` (row-major, copied into the ring), the camera pose `odom <- optical`
//! at the image stamp, the stamp, and the footprint labels written into it so far (per patch
//! an area-weighted score sum and the area, see [`crate::vision::FootprintProjector`]). The
//! intrinsics are the profile camera's, rescaled once to the backbone input; one store
//! serves one camera. Pushing never allocates; when full the oldest keyframe is overwritten.

use nalgebra::Isometry3;

use crate::camera::CameraSpec;
use crate::vision::{MaskKind, VisionConfig};
use crate::CoreError;

/// What [`KeyframeStore::push`] did with a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PushOutcome {
    /// Stored (possibly overwriting the oldest keyframe).
    Stored,
    /// Too close to the last keyframe in time and space (the spacing rule).
    TooClose,
    /// Dropped and counted: stamp not after the last keyframe, non-finite stamp, pose or
    /// features.
    Dropped,
}

/// One stored keyframe, borrowed from the store.
#[derive(Debug, Clone, Copy)]
pub struct Keyframe<'a> {
    pub stamp: f64,
    /// `odom <- optical` at `stamp`.
    pub odom_from_camera: &'a Isometry3<f64>,
    /// Patch features, `[h * w][D]` row-major.
    pub features: &'a [f32],
    /// Per patch: sum of `area * T_F` of the footprints that hit it.
    pub score_sum: &'a [f32],
    /// Per patch: footprint area that hit it (m^2); 0 = unlabelled.
    pub weight: &'a [f32],
    /// Per patch: footprint area of every window, scored or not (m^2): where the robot
    /// walked, also before scores exist (the reference interval's terrain for `F_A`).
    pub coverage: &'a [f32],
    /// Per patch: its superpixel id (`masks = "slic"`, written by
    /// [`crate::vision::FrameLabeller`]); empty under the cosine masks.
    pub segments: &'a [u32],
}

/// `(stamp, odom <- optical, patch-unit camera, [score sums, weights, coverage])` of one
/// keyframe.
pub(crate) type LabelsMut<'a> = (f64, Isometry3<f64>, &'a CameraSpec, [&'a mut [f32]; 3]);

/// The bounded ring of keyframes.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct KeyframeStore {
    grid: [usize; 2],
    dim: usize,
    camera: CameraSpec,
    grid_camera: CameraSpec,
    spacing_s: f64,
    spacing_m: f64,
    stamps: Vec<f64>,
    poses: Vec<Isometry3<f64>>,
    features: Vec<f32>,
    score_sum: Vec<f32>,
    weight: Vec<f32>,
    coverage: Vec<f32>,
    /// Per slot and patch the superpixel id (`masks = "slic"` only, else empty).
    segments: Vec<u32>,
    /// Slot of the oldest keyframe.
    head: usize,
    len: usize,
    dropped: u64,
}

impl KeyframeStore {
    /// A store for a backbone with a `grid = [h, w]` patch grid of `dim`-wide features,
    /// whose input image is `input = [width, height]` px; `camera` is the profile camera
    /// (at any resolution: it is rescaled to the backbone input here).
    pub fn new(
        cfg: &VisionConfig,
        camera: &CameraSpec,
        input: [u32; 2],
        grid: [usize; 2],
        dim: usize,
    ) -> Result<KeyframeStore, CoreError> {
        cfg.validate()?;
        if let Some((field, reason)) = camera.problem() {
            return Err(CoreError::InvalidProfile {
                field,
                reason: reason.into(),
            });
        }
        if grid[0] == 0 || grid[1] == 0 || dim == 0 || input[0] == 0 || input[1] == 0 {
            return Err(CoreError::Shape {
                what: "keyframe grid, feature width and input size",
                expected: 1,
                got: 0,
            });
        }
        let camera = camera.scaled_to(input[0], input[1]);
        // Intrinsics in patch units: patch (row, col) spans pixels [col, col + 1) x [row, row + 1).
        let grid_camera = camera.scaled_to(grid[1] as u32, grid[0] as u32);
        let (cap, patches) = (cfg.keyframe_capacity, grid[0] * grid[1]);
        Ok(KeyframeStore {
            grid,
            dim,
            camera,
            grid_camera,
            spacing_s: cfg.keyframe_spacing_s,
            spacing_m: cfg.keyframe_spacing_m,
            stamps: vec![0.0; cap],
            poses: vec![Isometry3::identity(); cap],
            features: vec![0.0; cap * patches * dim],
            score_sum: vec![0.0; cap * patches],
            weight: vec![0.0; cap * patches],
            coverage: vec![0.0; cap * patches],
            segments: match cfg.masks {
                MaskKind::Slic => vec![0; cap * patches],
                MaskKind::Cosine => Vec::new(),
            },
            head: 0,
            len: 0,
            dropped: 0,
        })
    }

    /// `[h, w]` of the patch grid.
    pub fn grid(&self) -> [usize; 2] {
        self.grid
    }

    /// Feature width `D`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The camera at the backbone input resolution.
    pub fn camera(&self) -> &CameraSpec {
        &self.camera
    }

    /// The camera in patch units (`u` = column, `v` = row of the patch grid).
    pub fn grid_camera(&self) -> &CameraSpec {
        &self.grid_camera
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn capacity(&self) -> usize {
        self.stamps.len()
    }

    /// Frames dropped as bad input since `new`.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    fn slot(&self, i: usize) -> usize {
        (self.head + i) % self.capacity()
    }

    fn patches(&self) -> usize {
        self.grid[0] * self.grid[1]
    }

    /// Offers a frame: `features` `[h * w][D]`, `odom <- optical` at `stamp`. Stored if it
    /// keeps the spacing rule (at least `keyframe_spacing_s` after, or `keyframe_spacing_m`
    /// away from, the newest keyframe). A wrong feature length is an error (a model/profile
    /// mismatch); non-finite or out-of-order input is a counted drop.
    pub fn push(
        &mut self,
        stamp: f64,
        odom_from_camera: &Isometry3<f64>,
        features: &[f32],
    ) -> Result<PushOutcome, CoreError> {
        let n = self.patches() * self.dim;
        if features.len() != n {
            return Err(CoreError::Shape {
                what: "keyframe features",
                expected: n,
                got: features.len(),
            });
        }
        let pose_finite = odom_from_camera
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && odom_from_camera
                .rotation
                .coords
                .iter()
                .all(|v| v.is_finite());
        let newest = self.len.checked_sub(1).map(|i| self.slot(i));
        let in_order = newest.is_none_or(|s| stamp > self.stamps[s]);
        if !(stamp.is_finite() && pose_finite && in_order && features.iter().all(|v| v.is_finite()))
        {
            self.dropped += 1;
            return Ok(PushOutcome::Dropped);
        }
        if let Some(s) = newest {
            let moved =
                (odom_from_camera.translation.vector - self.poses[s].translation.vector).norm();
            if stamp - self.stamps[s] < self.spacing_s && moved < self.spacing_m {
                return Ok(PushOutcome::TooClose);
            }
        }
        let slot = if self.len < self.capacity() {
            self.len += 1;
            self.slot(self.len - 1)
        } else {
            let s = self.head;
            self.head = self.slot(1);
            s
        };
        let p = self.patches();
        self.stamps[slot] = stamp;
        self.poses[slot] = *odom_from_camera;
        self.features[slot * n..(slot + 1) * n].copy_from_slice(features);
        self.score_sum[slot * p..(slot + 1) * p].fill(0.0);
        self.weight[slot * p..(slot + 1) * p].fill(0.0);
        self.coverage[slot * p..(slot + 1) * p].fill(0.0);
        Ok(PushOutcome::Stored)
    }

    /// Keyframe `i` (0 = oldest).
    pub fn get(&self, i: usize) -> Option<Keyframe<'_>> {
        (i < self.len).then(|| {
            let (s, n, p) = (self.slot(i), self.patches() * self.dim, self.patches());
            Keyframe {
                stamp: self.stamps[s],
                odom_from_camera: &self.poses[s],
                features: &self.features[s * n..(s + 1) * n],
                score_sum: &self.score_sum[s * p..(s + 1) * p],
                weight: &self.weight[s * p..(s + 1) * p],
                coverage: &self.coverage[s * p..(s + 1) * p],
                segments: self.segments.get(s * p..(s + 1) * p).unwrap_or(&[]),
            }
        })
    }

    /// The newest keyframe's superpixel ids, to be written after a [`PushOutcome::Stored`]
    /// (`None` when empty or under the cosine masks).
    pub fn newest_segments_mut(&mut self) -> Option<&mut [u32]> {
        let (s, p) = (self.slot(self.len.checked_sub(1)?), self.patches());
        self.segments.get_mut(s * p..(s + 1) * p)
    }

    /// Stamp, pose, patch-unit camera and the label accumulators of keyframe `i` (for the
    /// projector).
    pub(crate) fn labels_mut(&mut self, i: usize) -> Option<LabelsMut<'_>> {
        (i < self.len).then(|| {
            let (s, p) = (self.slot(i), self.patches());
            (
                self.stamps[s],
                self.poses[s],
                &self.grid_camera,
                [
                    &mut self.score_sum[s * p..(s + 1) * p],
                    &mut self.weight[s * p..(s + 1) * p],
                    &mut self.coverage[s * p..(s + 1) * p],
                ],
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::tests::ground_camera;

    #[test]
    fn vision_keyframes_keep_spacing_and_overwrite_the_oldest() {
        let cfg = VisionConfig {
            keyframe_capacity: 3,
            ..VisionConfig::default()
        };
        let mut store = KeyframeStore::new(&cfg, &ground_camera(), [64, 48], [4, 3], 2).unwrap();
        let feats = |v: f32| vec![v; 4 * 3 * 2];
        let at = |x: f64| Isometry3::translation(x, 0.0, 0.0);
        assert_eq!(
            store.push(0.0, &at(0.0), &feats(0.0)),
            Ok(PushOutcome::Stored)
        );
        // 0.1 s and 0.1 m later: too close in both.
        assert_eq!(
            store.push(0.1, &at(0.1), &feats(1.0)),
            Ok(PushOutcome::TooClose)
        );
        // Far enough in space.
        assert_eq!(
            store.push(0.2, &at(0.7), &feats(2.0)),
            Ok(PushOutcome::Stored)
        );
        // Far enough in time.
        assert_eq!(
            store.push(0.8, &at(0.7), &feats(3.0)),
            Ok(PushOutcome::Stored)
        );
        assert_eq!(
            store.push(0.5, &at(9.0), &feats(4.0)),
            Ok(PushOutcome::Dropped)
        );
        assert_eq!(
            store.push(9.0, &at(9.0), &[f32::NAN; 24]),
            Ok(PushOutcome::Dropped)
        );
        assert_eq!(store.dropped(), 2);
        assert!(store.push(9.0, &at(9.0), &feats(1.0)[..3]).is_err());
        assert_eq!(
            store.push(2.0, &at(0.7), &feats(5.0)),
            Ok(PushOutcome::Stored)
        );
        assert_eq!(store.len(), 3);
        let stamps: Vec<f64> = (0..3).map(|i| store.get(i).unwrap().stamp).collect();
        assert_eq!(stamps, [0.2, 0.8, 2.0]);
        assert_eq!(store.get(2).unwrap().features[0], 5.0);
        assert!(store.get(3).is_none());
        // Intrinsics follow the backbone input and the patch grid.
        assert_eq!(store.camera().width, 64);
        assert_eq!(
            (store.grid_camera().width, store.grid_camera().height),
            (3, 4)
        );
    }
}
