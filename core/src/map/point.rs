//! Traversability per LiDAR point (paper, "Traversability-Aware Navigation": "project the
//! time-synchronized LiDAR scans into the camera-based traversability prediction `T_V` ...
//! and obtain point-wise traversability scores `T_P` via bilinear interpolation").
//!
//! A [`PointTraversability`] is bound once per cloud to the prediction closest in time: the
//! camera pose `odom <- optical` at that prediction's stamp, the camera's intrinsics
//! ([`CameraSpec`], the project's one pinhole model) and the prediction image. A point in
//! `odom` is moved into the optical frame, projected, and reads the image bilinearly.
//! Points behind the camera or outside the image, and every point when the prediction is
//! older than `max_prediction_age_s`, get `None`: they still give geometry.
//!
//! The image may be smaller than the camera (a patch-level prediction): pixel coordinates
//! are scaled per axis. Pixel `(i, j)` holds the value at its centre `(i + 0.5, j + 0.5)`;
//! between the outermost centres and the border the value is clamped.
//!
//! ```
//! use cotrate_core::map::TravImage;
//! let img = TravImage::new(&[0.0, 1.0, 2.0, 3.0], 2, 2).unwrap();
//! assert_eq!(img.bilinear(1.0, 1.0), Some(1.5)); // the middle of the four centres
//! assert_eq!(img.bilinear(2.5, 1.0), None); // outside
//! ```

use nalgebra::{Isometry3, Point3};

use crate::camera::CameraSpec;
use crate::CoreError;

/// A borrowed, row-major traversability image (`data[row * width + col]`).
#[derive(Debug, Clone, Copy)]
pub struct TravImage<'a> {
    data: &'a [f32],
    width: usize,
    height: usize,
}

impl<'a> TravImage<'a> {
    /// `data.len()` must be `width * height`, both > 0.
    pub fn new(data: &'a [f32], width: usize, height: usize) -> Result<Self, CoreError> {
        if width == 0 || height == 0 || data.len() != width * height {
            return Err(CoreError::Shape {
                what: "traversability image (width * height, both > 0)",
                expected: width * height,
                got: data.len(),
            });
        }
        Ok(TravImage {
            data,
            width,
            height,
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// The bilinearly interpolated value at pixel coordinates `(u, v)` (`u` along the row),
    /// `None` outside `[0, width) x [0, height)` or where the image is not finite.
    pub fn bilinear(&self, u: f64, v: f64) -> Option<f32> {
        if !((0.0..self.width as f64).contains(&u) && (0.0..self.height as f64).contains(&v)) {
            return None;
        }
        // Sample positions are pixel centres: shift by half a pixel, clamp at the border.
        let x = (u - 0.5).clamp(0.0, (self.width - 1) as f64);
        let y = (v - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let at = |c: usize, r: usize| f64::from(self.data[r * self.width + c]);
        let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
        let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
        let value = top * (1.0 - fy) + bottom * fy;
        value.is_finite().then_some(value as f32)
    }
}

/// One cloud's view of its closest prediction (or of none: geometry only).
#[derive(Debug, Clone, Copy)]
pub struct PointTraversability<'a> {
    /// `None` = geometry only.
    bound: Option<Bound<'a>>,
}

#[derive(Debug, Clone, Copy)]
struct Bound<'a> {
    camera: &'a CameraSpec,
    optical_from_odom: Isometry3<f64>,
    image: TravImage<'a>,
    /// Camera pixels -> image pixels, per axis.
    scale: [f64; 2],
}

impl<'a> PointTraversability<'a> {
    /// Binds a prediction taken `age_s` from the cloud (either side; NaN = unknown) with the
    /// camera at `odom_from_optical`. Older than `max_age_s` (or a degenerate camera size):
    /// geometry only.
    pub fn new(
        camera: &'a CameraSpec,
        odom_from_optical: &Isometry3<f64>,
        image: TravImage<'a>,
        age_s: f64,
        max_age_s: f64,
    ) -> Self {
        let fresh = age_s.abs() <= max_age_s && camera.width > 0 && camera.height > 0;
        PointTraversability {
            bound: fresh.then(|| Bound {
                camera,
                optical_from_odom: odom_from_optical.inverse(),
                image,
                scale: [
                    image.width as f64 / f64::from(camera.width),
                    image.height as f64 / f64::from(camera.height),
                ],
            }),
        }
    }

    /// No prediction: every point gives geometry only.
    pub fn geometry_only() -> Self {
        PointTraversability { bound: None }
    }

    /// Whether points can get a traversability at all.
    pub fn has_prediction(&self) -> bool {
        self.bound.is_some()
    }

    /// The traversability of a point given in `odom`, if it projects into the image.
    pub fn at(&self, p_odom: &Point3<f64>) -> Option<f32> {
        let b = self.bound.as_ref()?;
        let c = b.optical_from_odom.transform_point(p_odom);
        let [u, v] = b.camera.project_optical(&c)?;
        b.image.bilinear(u * b.scale[0], v * b.scale[1])
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    use super::*;

    /// `f(u, v) = 0.1 + 0.02 u + 0.05 v` sampled at pixel centres.
    fn linear(width: usize, height: usize) -> Vec<f32> {
        (0..width * height)
            .map(|k| {
                let (c, r) = ((k % width) as f64 + 0.5, (k / width) as f64 + 0.5);
                (0.1 + 0.02 * c + 0.05 * r) as f32
            })
            .collect()
    }

    #[test]
    fn bilinear_is_exact_on_a_linear_image() {
        let data = linear(8, 6);
        let img = TravImage::new(&data, 8, 6).unwrap();
        for &(u, v) in &[(0.5, 0.5), (3.2, 2.7), (7.5, 5.5), (4.0, 1.0), (6.99, 0.51)] {
            let want = 0.1 + 0.02 * u + 0.05 * v;
            let got = f64::from(img.bilinear(u, v).unwrap());
            assert!((got - want).abs() < 1e-6, "({u}, {v}): {got} vs {want}");
        }
        // Clamped between the border and the outermost centres, None outside.
        assert_eq!(img.bilinear(0.0, 0.0), img.bilinear(0.5, 0.5));
        assert_eq!(img.bilinear(8.0, 1.0), None);
        assert_eq!(img.bilinear(-0.1, 1.0), None);
        assert_eq!(img.bilinear(f64::NAN, 1.0), None);
        assert!(TravImage::new(&data, 8, 5).is_err());
    }

    fn camera() -> CameraSpec {
        CameraSpec {
            image_topic: "/cam".into(),
            info_topic: "/cam_info".into(),
            frame: "cam".into(),
            width: 160,
            height: 120,
            fx: 100.0,
            fy: 100.0,
            cx: 80.0,
            cy: 60.0,
            translation: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    #[test]
    fn points_read_the_prediction_they_project_into() {
        let cam = camera();
        // Camera at (1, 2, 0.5) in odom, optical z along odom x (forward), x along -y,
        // y along -z: the usual forward-looking camera.
        let rot = UnitQuaternion::from_basis_unchecked(&[
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
        ]);
        let pose = Isometry3::from_parts(Translation3::new(1.0, 2.0, 0.5), rot);
        // A half-resolution prediction: pixel coordinates scale by 1/2.
        let data = linear(80, 60);
        let img = TravImage::new(&data, 80, 60).unwrap();
        let pt = PointTraversability::new(&cam, &pose, img, 0.1, 0.5);
        // 4 m ahead, 0.4 m right (odom -y), 0.2 m below: optical (0.4, 0.2, 4).
        let p = Point3::new(5.0, 1.6, 0.3);
        let (u, v) = ((100.0 * 0.1 + 80.0) / 2.0, (100.0 * 0.05 + 60.0) / 2.0);
        let want = 0.1 + 0.02 * u + 0.05 * v;
        assert!((f64::from(pt.at(&p).unwrap()) - want).abs() < 1e-5);
        assert_eq!(pt.at(&Point3::new(-3.0, 2.0, 0.5)), None, "behind");
        assert_eq!(pt.at(&Point3::new(1.5, 10.0, 0.5)), None, "outside");
        // Too old: geometry only, whatever the point.
        let old = PointTraversability::new(&cam, &pose, img, -0.6, 0.5);
        assert!(!old.has_prediction());
        assert_eq!(old.at(&p), None);
        let unknown_age = PointTraversability::new(&cam, &pose, img, f64::NAN, 0.5);
        assert_eq!(unknown_age.at(&p), None);
    }
}
