//! Traversability per LiDAR point (paper, "Traversability-Aware Navigation": "project the
//! time-synchronized LiDAR scans into the camera-based traversability prediction `T_V` ...
//! and obtain point-wise traversability scores `T_P` via bilinear interpolation").
//!
//! A [`PointTraversability`] is bound once per cloud to the prediction closest in time: the
//! camera pose `odom <- optical` at that prediction's stamp, the camera's intrinsics
//! ([`CameraSpec`], the project's one pinhole model) and the prediction image. A point in
//! `odom` is moved into the optical frame, projected, and reads the image bilinearly.
//! Points behind the camera or outside the image, and every point when the prediction is
//! older than `max_prediction_age_s`, get `None`: they still give geometry. So do points
//! farther from the camera than the optional range limit ([`PointTraversability::within`]).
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
//!
//! Tests: `tests/map.rs` (exact on a linear image; a forward camera at half resolution).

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
    /// Squared range limit (m^2); infinite = none.
    max_range_sq: f64,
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
                max_range_sq: f64::INFINITY,
            }),
        }
    }

    /// Only points within `max_range_m` of the camera (`None`: any distance) take a
    /// traversability.
    pub fn within(mut self, max_range_m: Option<f64>) -> Self {
        if let (Some(b), Some(r)) = (self.bound.as_mut(), max_range_m) {
            b.max_range_sq = r * r;
        }
        self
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
        if c.coords.norm_squared() > b.max_range_sq {
            return None;
        }
        let [u, v] = b.camera.project_optical(&c)?;
        b.image.bilinear(u * b.scale[0], v * b.scale[1])
    }
}
