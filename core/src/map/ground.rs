//! The ground plane under the 2.5-D map (paper, "Traversability-Aware Navigation": voxels
//! are projected "between the ground plane, estimated via RANSAC, and a maximum height
//! `h_max`").
//!
//! RANSAC with a fixed number of hypotheses from a seeded ChaCha8 stream (re-seeded on every
//! fit, so a fit depends only on its points: bit-identical on replay), inliers by vertical
//! distance, hypotheses steeper than `ground_max_tilt_deg` rejected, and the best consensus
//! refined by least squares on its inliers. Cost: `iterations x points`, no allocation.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::MapConfig;
use crate::CoreError;

/// The plane `z = a x + b y + c` in `odom` (ground is never vertical).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plane {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl Plane {
    /// Ground height under `(x, y)`.
    pub fn z_at(&self, x: f64, y: f64) -> f64 {
        self.a * x + self.b * y + self.c
    }

    /// Vertical height of `p` above the plane.
    pub fn height_of(&self, p: [f64; 3]) -> f64 {
        p[2] - self.z_at(p[0], p[1])
    }

    /// Through three points, if they span a plane no steeper than `min_nz` (the cosine of the
    /// tilt).
    fn through(p: [[f64; 3]; 3], min_nz: f64) -> Option<Plane> {
        let [p0, p1, p2] = p.map(Vector3::from);
        let n = (p1 - p0).cross(&(p2 - p0));
        let norm = n.norm();
        if norm.is_nan() || norm <= 1e-12 || (n.z / norm).abs() < min_nz {
            return None;
        }
        let (a, b) = (-n.x / n.z, -n.y / n.z);
        Some(Plane {
            a,
            b,
            c: p0.z - a * p0.x - b * p0.y,
        })
    }
}

/// Seeded, bounded RANSAC for the ground plane.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct GroundPlane {
    iterations: u32,
    threshold: f64,
    seed: u64,
    min_nz: f64,
}

impl GroundPlane {
    pub fn new(cfg: &MapConfig) -> Result<Self, CoreError> {
        cfg.validate()?;
        Ok(GroundPlane {
            iterations: cfg.ransac_iterations,
            threshold: cfg.ransac_threshold_m,
            seed: cfg.ransac_seed,
            min_nz: cfg.ground_max_tilt_deg.to_radians().cos(),
        })
    }

    /// The plane with the most inliers among `points` (least-squares refined), or
    /// `NotEnoughData` with fewer than 3 points or no acceptable hypothesis.
    pub fn fit(&self, points: &[[f64; 3]]) -> Result<Plane, CoreError> {
        let not_enough = |have| CoreError::NotEnoughData {
            what: "ground plane inliers",
            have,
            need: 3,
        };
        if points.len() < 3 {
            return Err(not_enough(points.len()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut best: Option<(usize, Plane)> = None;
        for _ in 0..self.iterations {
            let pick = [0; 3].map(|_| points[rng.gen_range(0..points.len())]);
            let Some(plane) = Plane::through(pick, self.min_nz) else {
                continue;
            };
            let inliers = self.inliers(points, &plane).count();
            if best.is_none_or(|(n, _)| inliers > n) {
                best = Some((inliers, plane));
            }
        }
        let (_, plane) = best.ok_or(not_enough(0))?;
        Ok(self.refine(points, plane).unwrap_or(plane))
    }

    fn inliers<'p>(
        &self,
        points: &'p [[f64; 3]],
        plane: &Plane,
    ) -> impl Iterator<Item = &'p [f64; 3]> + 'p {
        let (plane, threshold) = (*plane, self.threshold);
        points
            .iter()
            .filter(move |p| plane.height_of(**p).abs() <= threshold)
    }

    /// Least squares `z = a x + b y + c` over the inliers of `plane` (centred for
    /// conditioning), if they determine a plane no steeper than the limit.
    fn refine(&self, points: &[[f64; 3]], plane: Plane) -> Option<Plane> {
        let (mut n, mut mean) = (0.0, Vector3::zeros());
        for p in self.inliers(points, &plane) {
            n += 1.0;
            mean += Vector3::from(*p);
        }
        if n < 3.0 {
            return None;
        }
        mean /= n;
        let (mut ata, mut atz) = (Matrix3::zeros(), Vector3::zeros());
        for p in self.inliers(points, &plane) {
            let d = Vector3::from(*p) - mean;
            let row = Vector3::new(d.x, d.y, 1.0);
            ata += row * row.transpose();
            atz += row * d.z;
        }
        let s = ata.lu().solve(&atz)?;
        let tilt_ok = 1.0 / (1.0 + s.x * s.x + s.y * s.y).sqrt() >= self.min_nz;
        (s.iter().all(|v| v.is_finite()) && tilt_ok).then(|| Plane {
            a: s.x,
            b: s.y,
            c: mean.z + s.z - s.x * mean.x - s.y * mean.y,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ransac_recovers_a_tilted_plane_among_outliers() {
        let truth = Plane {
            a: 0.15,
            b: -0.08,
            c: 0.7,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut points: Vec<[f64; 3]> = (0..600)
            .map(|_| {
                let (x, y) = (rng.gen_range(-10.0..10.0), rng.gen_range(-10.0..10.0));
                [x, y, truth.z_at(x, y) + rng.gen_range(-0.03..0.03)]
            })
            .collect();
        // 40 % outliers: bushes, walls, a person, up to 2 m above and 1 m below.
        points.extend((0..400).map(|_| {
            let (x, y) = (rng.gen_range(-10.0..10.0), rng.gen_range(-10.0..10.0));
            [x, y, truth.z_at(x, y) + rng.gen_range(-1.0..2.0)]
        }));
        let ground = GroundPlane::new(&MapConfig::default()).unwrap();
        let fit = ground.fit(&points).unwrap();
        assert!((fit.a - truth.a).abs() < 0.005, "{fit:?}");
        assert!((fit.b - truth.b).abs() < 0.005, "{fit:?}");
        assert!((fit.c - truth.c).abs() < 0.02, "{fit:?}");
        // Deterministic: the same points give the same plane.
        assert_eq!(ground.fit(&points).unwrap(), fit);
        assert!(ground.fit(&points[..2]).is_err());
        // A wall only (vertical points) is no ground.
        let wall: Vec<[f64; 3]> = (0..50)
            .map(|i| [1.0, f64::from(i % 10), f64::from(i / 10)])
            .collect();
        assert!(ground.fit(&wall).is_err());
    }
}
