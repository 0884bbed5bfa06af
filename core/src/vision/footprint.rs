//! Footprint projection (paper, "Visual Traversability Estimation Model": "we convert the
//! experienced traversability into visual footprints `T_F` by projecting `T_S` onto image
//! coordinates using odometry ... and camera calibration", as in WVN).
//!
//! For a scored window at base pose `odom <- base_link`, the robot footprint (a rectangle
//! `footprint_length_m x footprint_width_m`, axis-aligned in base_link, centred under it in
//! the plane `z = footprint_ground_z_m`) is **sub-sampled** on an `n x n` grid of cell
//! centres (`n = footprint_samples`), each sample carrying `1/n^2` of the area. Every sample
//! is moved into the optical frame of each stored keyframe and projected with the one
//! pinhole model ([`CameraSpec::project_optical`]) in patch units; the patch it lands in
//! gains `area * T_S` in its score sum and `area` in its weight. So where several footprints
//! hit one patch, `T_F = score_sum / weight` is their mean weighted by the area each put
//! there. Sub-sampling instead of polygon clipping: the projected quadrilateral is not
//! convex-safe near the horizon and `n = 8` already bounds the area error per patch to one
//! sample row; cost is `n^2` projections per keyframe, no allocation.
//!
//! Keyframes that cannot see the footprint are skipped: taken after the window (the robot
//! is already there), older than `label_horizon_s`, or with no sample in front of the
//! camera and inside the image.

use nalgebra::{Isometry3, Point3};

use crate::camera::CameraSpec;
use crate::vision::{KeyframeStore, VisionConfig};
use crate::CoreError;

/// What one [`FootprintProjector::project`] call labelled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ProjectionStats {
    /// Keyframes at least one footprint sample landed in.
    pub keyframes_labelled: u32,
    /// Footprint samples that landed on a patch, over all keyframes.
    pub samples_landed: u32,
    /// Keyframes skipped for age (older than the horizon, or newer than the window).
    pub out_of_horizon: u32,
    /// Keyframes in the horizon that saw none of the footprint.
    pub not_seen: u32,
}

/// Projects footprints into keyframes; holds the footprint geometry only.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FootprintProjector {
    length: f64,
    width: f64,
    ground_z: f64,
    samples: usize,
    horizon_s: f64,
}

impl FootprintProjector {
    pub fn new(cfg: &VisionConfig) -> Result<FootprintProjector, CoreError> {
        cfg.validate()?;
        Ok(FootprintProjector {
            length: cfg.footprint_length_m,
            width: cfg.footprint_width_m,
            ground_z: cfg.footprint_ground_z_m,
            samples: cfg.footprint_samples,
            horizon_s: cfg.label_horizon_s,
        })
    }

    /// Footprint area (m^2).
    pub fn area(&self) -> f64 {
        self.length * self.width
    }

    /// Labels every keyframe that sees the footprint of the window scored `score` (`T_S`)
    /// at `stamp` with base pose `odom_from_base`; `None`: a window without a score yet
    /// (before the reference exists), which only marks where the robot walked (the
    /// keyframes' `coverage`). A non-finite score, stamp or pose is an error and labels
    /// nothing.
    pub fn project(
        &self,
        store: &mut KeyframeStore,
        stamp: f64,
        odom_from_base: &Isometry3<f64>,
        score: Option<f32>,
    ) -> Result<ProjectionStats, CoreError> {
        let finite = odom_from_base
            .translation
            .vector
            .iter()
            .all(|v| v.is_finite())
            && odom_from_base.rotation.coords.iter().all(|v| v.is_finite());
        if !(score.is_none_or(f32::is_finite) && stamp.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "footprint score or stamp",
            });
        }
        if !finite {
            return Err(CoreError::NonFinite {
                what: "footprint base pose",
            });
        }
        let [h, w] = store.grid();
        let mut stats = ProjectionStats::default();
        for i in 0..store.len() {
            let Some((kf_stamp, odom_from_camera, camera, labels)) = store.labels_mut(i) else {
                continue;
            };
            let age = stamp - kf_stamp;
            if !(0.0..=self.horizon_s).contains(&age) {
                stats.out_of_horizon += 1;
                continue;
            }
            let camera_from_base = odom_from_camera.inverse() * odom_from_base;
            let landed = self.rasterise(camera, &camera_from_base, [h, w], score, labels);
            if landed == 0 {
                stats.not_seen += 1;
            } else {
                stats.keyframes_labelled += 1;
                stats.samples_landed += landed;
            }
        }
        Ok(stats)
    }

    /// Sub-samples the footprint into one keyframe; returns the samples that landed.
    fn rasterise(
        &self,
        camera: &CameraSpec,
        camera_from_base: &Isometry3<f64>,
        [h, w]: [usize; 2],
        score: Option<f32>,
        [sums, weights, coverage]: [&mut [f32]; 3],
    ) -> u32 {
        let n = self.samples;
        let cell_area = (self.area() / (n * n) as f64) as f32;
        let mut landed = 0;
        for a in 0..n {
            let x = ((a as f64 + 0.5) / n as f64 - 0.5) * self.length;
            for b in 0..n {
                let y = ((b as f64 + 0.5) / n as f64 - 0.5) * self.width;
                let c = camera_from_base.transform_point(&Point3::new(x, y, self.ground_z));
                let Some([u, v]) = camera.project_optical(&c) else {
                    continue;
                };
                let (col, row) = ((u as usize).min(w - 1), (v as usize).min(h - 1));
                let k = row * w + col;
                coverage[k] += cell_area;
                if let Some(score) = score {
                    sums[k] += cell_area * score;
                    weights[k] += cell_area;
                }
                landed += 1;
            }
        }
        landed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::tests::{down_camera, ground_camera};

    fn setup(camera: &CameraSpec) -> (KeyframeStore, FootprintProjector) {
        let cfg = VisionConfig {
            footprint_length_m: 0.2,
            footprint_width_m: 0.2,
            label_horizon_s: 5.0,
            ..VisionConfig::default()
        };
        let mut store = KeyframeStore::new(&cfg, camera, [64, 64], [8, 8], 2).unwrap();
        // The keyframe is taken with the robot at the odom origin.
        store
            .push(10.0, &camera.base_from_camera(), &[1.0; 8 * 8 * 2])
            .unwrap();
        (store, FootprintProjector::new(&cfg).unwrap())
    }

    fn labelled(store: &KeyframeStore) -> Vec<usize> {
        let kf = store.get(0).unwrap();
        (0..64).filter(|&p| kf.weight[p] > 0.0).collect()
    }

    #[test]
    fn vision_footprint_ahead_lands_on_the_expected_patch() {
        let (mut store, proj) = setup(&ground_camera());
        // 2.5 m ahead, 0.4 m right: v = 32 + 32/2.5 = 44.8 px (row 5), u = 32 + 32*0.4/2.5
        // = 37.1 px +- 1.3 (column 4) of 8 px patches.
        let pose = Isometry3::translation(2.5, -0.4, 0.0);
        let stats = proj.project(&mut store, 11.0, &pose, Some(0.7)).unwrap();
        assert_eq!(stats.keyframes_labelled, 1);
        assert_eq!(stats.samples_landed, 64);
        assert_eq!(labelled(&store), [5 * 8 + 4]);
        let kf = store.get(0).unwrap();
        assert!((kf.weight[44] - 0.04).abs() < 1e-6);
        assert!((kf.score_sum[44] / kf.weight[44] - 0.7).abs() < 1e-6);
    }

    #[test]
    fn vision_footprint_behind_outside_or_too_old_is_skipped() {
        let (mut store, proj) = setup(&ground_camera());
        let behind = Isometry3::translation(-2.0, 0.0, 0.0);
        let outside = Isometry3::translation(2.5, 5.0, 0.0);
        let ahead = Isometry3::translation(2.5, -0.4, 0.0);
        for pose in [behind, outside] {
            let stats = proj.project(&mut store, 11.0, &pose, Some(0.5)).unwrap();
            assert_eq!((stats.keyframes_labelled, stats.not_seen), (0, 1), "{pose}");
        }
        // Older than the 5 s horizon, or a keyframe taken after the window.
        for stamp in [15.5, 9.0] {
            let stats = proj.project(&mut store, stamp, &ahead, Some(0.5)).unwrap();
            assert_eq!((stats.keyframes_labelled, stats.out_of_horizon), (0, 1));
        }
        assert!(labelled(&store).is_empty());
        assert!(proj
            .project(&mut store, 11.0, &ahead, Some(f32::NAN))
            .is_err());
        assert!(labelled(&store).is_empty());
    }

    /// A window without a score marks coverage only: no label, the same patches covered.
    #[test]
    fn vision_unscored_footprint_marks_coverage_only() {
        let (mut store, proj) = setup(&ground_camera());
        let ahead = Isometry3::translation(2.5, -0.4, 0.0);
        let stats = proj.project(&mut store, 11.0, &ahead, None).unwrap();
        assert_eq!(stats.keyframes_labelled, 1);
        let kf = store.get(0).unwrap();
        assert!(kf.weight.iter().all(|w| *w == 0.0));
        assert!((kf.coverage[44] - 0.04).abs() < 1e-6, "{}", kf.coverage[44]);
        proj.project(&mut store, 11.0, &ahead, Some(0.7)).unwrap();
        let kf = store.get(0).unwrap();
        assert!((kf.coverage[44] - 0.08).abs() < 1e-6 && (kf.weight[44] - 0.04).abs() < 1e-6);
        assert_eq!(labelled(&store), vec![44]);
    }

    #[test]
    fn vision_overlapping_footprints_weight_by_area() {
        let (mut store, proj) = setup(&down_camera());
        // A: x, y in [0.025, 0.225] x [-0.225, -0.025]: all in patch (row 4, col 4).
        // B: shifted 0.125 m in x: half in column 4, half in column 5.
        let a = Isometry3::translation(0.125, -0.125, 0.0);
        let b = Isometry3::translation(0.25, -0.125, 0.0);
        proj.project(&mut store, 11.0, &a, Some(0.8)).unwrap();
        proj.project(&mut store, 11.0, &b, Some(0.2)).unwrap();
        assert_eq!(labelled(&store), [4 * 8 + 4, 4 * 8 + 5]);
        let kf = store.get(0).unwrap();
        assert!((kf.weight[36] - 0.06).abs() < 1e-6 && (kf.weight[37] - 0.02).abs() < 1e-6);
        let t_f = kf.score_sum[36] / kf.weight[36];
        assert!(
            (t_f - (0.04 * 0.8 + 0.02 * 0.2) / 0.06).abs() < 1e-6,
            "{t_f}"
        );
        assert!((kf.score_sum[37] / kf.weight[37] - 0.2).abs() < 1e-6);
    }
}
