//! The planner's input (paper, "Path Evaluation": A* "on the 2.5D elevation map"): borrowed
//! `elevation` and `traversability` layers of a `width x height` grid, row-major
//! `layer[row * width + col]`, `col` along +x and `row` along +y of `odom` from the minimum
//! corner `origin` (m); NaN = unknown. [`crate::map::ElevationMap::grid`] gives one; tests
//! and benches build their own with [`GridView::new`].

use crate::CoreError;

/// A cell `[col, row]`.
pub type Cell = [u32; 2];

/// Borrowed 2.5-D layers.
#[derive(Debug, Clone, Copy)]
pub struct GridView<'a> {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) resolution: f64,
    pub(crate) origin: [f64; 2],
    pub(crate) elevation: &'a [f32],
    pub(crate) traversability: &'a [f32],
}

impl<'a> GridView<'a> {
    /// Both layers must hold `width * height` cells; `resolution` finite and > 0.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
        elevation: &'a [f32],
        traversability: &'a [f32],
    ) -> Result<Self, CoreError> {
        for (what, layer) in [
            ("elevation layer (width * height)", elevation),
            ("traversability layer (width * height)", traversability),
        ] {
            if layer.len() != width * height || width == 0 || height == 0 {
                return Err(CoreError::Shape {
                    what,
                    expected: width * height,
                    got: layer.len(),
                });
            }
        }
        if !(resolution.is_finite() && resolution > 0.0 && origin.iter().all(|o| o.is_finite())) {
            return Err(CoreError::InvalidProfile {
                field: "grid.resolution",
                reason: "resolution must be finite and > 0, origin finite".into(),
            });
        }
        Ok(GridView {
            width,
            height,
            resolution,
            origin,
            elevation,
            traversability,
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The cell holding `p` (m, `odom`), if the grid does.
    pub fn cell_of(&self, p: [f64; 2]) -> Option<Cell> {
        let col = ((p[0] - self.origin[0]) / self.resolution).floor();
        let row = ((p[1] - self.origin[1]) / self.resolution).floor();
        let inside =
            (0.0..self.width as f64).contains(&col) && (0.0..self.height as f64).contains(&row);
        inside.then_some([col as u32, row as u32])
    }

    /// Centre of a cell (m, `odom`).
    pub fn center_of(&self, cell: Cell) -> [f64; 2] {
        [0, 1].map(|a| self.origin[a] + (f64::from(cell[a]) + 0.5) * self.resolution)
    }

    /// Row-major index of a cell.
    pub fn index(&self, cell: Cell) -> usize {
        cell[1] as usize * self.width + cell[0] as usize
    }

    /// Cell of a row-major index.
    pub fn cell(&self, index: usize) -> Cell {
        [(index % self.width) as u32, (index / self.width) as u32]
    }

    /// Elevation of a cell by index (NaN unknown).
    pub fn elevation_at(&self, index: usize) -> f32 {
        self.elevation[index]
    }

    /// Traversability of a cell by index (NaN unknown).
    pub fn traversability_at(&self, index: usize) -> f32 {
        self.traversability[index]
    }
}
