//! The robot's pose history in `odom` (paper, "Visual Traversability Estimation Model" and
//! "Traversability-Aware Navigation": footprints are projected into past keyframes at the
//! poses of their windows, LiDAR clouds are placed in `odom` at their stamps).
//!
//! [`PoseBuffer`] keeps the last `capacity` odometry poses (`odom <- base_link`) in a ring
//! allocated in `new`, and answers the pose at any stamp inside its span by interpolation:
//! linear in translation, spherical-linear in rotation. Stamps must strictly increase; a
//! pose that goes back in time or holds a non-finite value is refused with a typed error
//! (the caller counts the drop) and the buffer keeps what it had. Beyond the newest pose the
//! buffer extrapolates nothing: it holds the newest pose for at most `max_hold_s`, then
//! answers `None` (a stale pose is worse than none: the caller drops the frame, counted).
//!
//! ```
//! use cotrate_core::pose::PoseBuffer;
//! use nalgebra::{Isometry3, Vector3};
//! let mut poses = PoseBuffer::new(64, 0.1);
//! poses.push(0.0, &Isometry3::translation(0.0, 0.0, 0.0)).unwrap();
//! poses.push(1.0, &Isometry3::translation(2.0, 0.0, 0.0)).unwrap();
//! let mid = poses.at(0.25).unwrap();
//! assert!((mid.translation.vector - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-12);
//! assert!(poses.at(-0.1).is_none() && poses.at(1.2).is_none());
//! assert!(poses.push(0.5, &Isometry3::identity()).is_err()); // time went backwards
//! ```

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::fixed_deque::FixedDeque;
use crate::CoreError;

/// One stamped pose, stored flat: `t`, translation xyz, rotation quaternion xyzw.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Stamped {
    t: f64,
    p: [f64; 7],
}

impl Stamped {
    fn new(t: f64, pose: &Isometry3<f64>) -> Self {
        let v = pose.translation.vector;
        let q = pose.rotation.quaternion().coords; // x, y, z, w
        Stamped {
            t,
            p: [v.x, v.y, v.z, q.x, q.y, q.z, q.w],
        }
    }

    fn iso(&self) -> Isometry3<f64> {
        let p = &self.p;
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::new_unchecked(Quaternion::new(p[6], p[3], p[4], p[5])),
        )
    }
}

/// A bounded history of `odom <- base_link` poses with interpolation by stamp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseBuffer {
    poses: FixedDeque<Stamped>,
    max_hold_s: f64,
}

impl PoseBuffer {
    /// Room for `capacity` poses (at least 2); the newest pose answers for stamps up to
    /// `max_hold_s` after it.
    pub fn new(capacity: usize, max_hold_s: f64) -> Self {
        PoseBuffer {
            poses: FixedDeque::new(capacity.max(2)),
            max_hold_s: max_hold_s.max(0.0),
        }
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.len() == 0
    }

    /// Forget every pose (a new log, a relocalisation).
    pub fn clear(&mut self) {
        self.poses.clear();
    }

    /// Append the pose at `t`; the oldest is overwritten when full. Refused (buffer
    /// unchanged): a non-finite stamp or pose, a stamp not after the newest.
    pub fn push(&mut self, t: f64, pose: &Isometry3<f64>) -> Result<(), CoreError> {
        let s = Stamped::new(t, pose);
        if !t.is_finite() || s.p.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::NonFinite {
                what: "odometry pose",
            });
        }
        if let Some(last) = self.poses.back() {
            if t <= last.t {
                return Err(CoreError::TimeBackwards {
                    what: "odometry pose",
                    t,
                    last: last.t,
                });
            }
        }
        if self.poses.is_full() {
            self.poses.pop_front();
        }
        // Cannot fail: there is room now.
        let _ = self.poses.push_back(s);
        Ok(())
    }

    /// The newest pose and its stamp.
    pub fn latest(&self) -> Option<(f64, Isometry3<f64>)> {
        self.poses.back().map(|s| (s.t, s.iso()))
    }

    /// Stamp of the oldest pose kept.
    pub fn oldest_t(&self) -> Option<f64> {
        self.poses.front().map(|s| s.t)
    }

    /// The pose at `t`, interpolated between the two poses around it; the newest pose for
    /// `t` up to `max_hold_s` after it; `None` before the oldest pose or beyond the hold.
    pub fn at(&self, t: f64) -> Option<Isometry3<f64>> {
        let n = self.poses.len();
        let last = self.poses.back()?;
        if !t.is_finite() || t < self.poses.front()?.t {
            return None;
        }
        if t >= last.t {
            return (t - last.t <= self.max_hold_s).then(|| last.iso());
        }
        // Binary search for the first pose after t (stamps strictly increase).
        let (mut lo, mut hi) = (0usize, n - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.poses.get(mid)?.t <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (a, b) = (self.poses.get(lo)?, self.poses.get(hi)?);
        let u = (t - a.t) / (b.t - a.t);
        let (ia, ib) = (a.iso(), b.iso());
        let tr = ia.translation.vector.lerp(&ib.translation.vector, u);
        let rot = ia
            .rotation
            .try_slerp(&ib.rotation, u, 1e-9)
            .unwrap_or(ia.rotation);
        Some(Isometry3::from_parts(Translation3::from(tr), rot))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn interpolates_rotation_and_overwrites_the_oldest() {
        let mut b = PoseBuffer::new(3, 0.0);
        for k in 0..5 {
            let yaw = k as f64 * 0.2;
            let iso = Isometry3::new(Vector3::new(k as f64, 0.0, 0.0), Vector3::z() * yaw);
            b.push(k as f64, &iso).unwrap();
        }
        assert_eq!(b.len(), 3);
        assert_eq!(b.oldest_t(), Some(2.0));
        assert!(b.at(1.5).is_none());
        let p = b.at(3.5).unwrap();
        assert!((p.translation.vector.x - 3.5).abs() < 1e-12);
        assert!((p.rotation.angle() - 0.7).abs() < 1e-9);
        assert!(b.at(4.0).is_some() && b.at(4.01).is_none());
    }

    #[test]
    fn refuses_bad_poses_and_keeps_the_good_ones() {
        let mut b = PoseBuffer::new(8, 0.5);
        b.push(1.0, &Isometry3::identity()).unwrap();
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            b.push(2.0, &nan),
            Err(CoreError::NonFinite { .. })
        ));
        assert!(matches!(
            b.push(1.0, &Isometry3::identity()),
            Err(CoreError::TimeBackwards { .. })
        ));
        assert!(b.push(f64::NAN, &Isometry3::identity()).is_err());
        assert_eq!(b.len(), 1);
        assert!(b.at(1.4).is_some());
    }
}
