//! Mapping (paper, "Traversability-Aware Navigation"; DESIGN.md "Mapping"): LiDAR points
//! take the traversability of the camera prediction they project into
//! ([`PointTraversability`]), a robot-centred scrolling voxel grid averages them over time
//! ([`VoxelMap`]), and the 2.5-D map is cut from it between the RANSAC ground plane
//! ([`GroundPlane`]) and `h_max` ([`ElevationMap`]), ready for the planner
//! ([`crate::plan`]). Everything is allocated in `new`; `scroll_to`, `insert` and `update`
//! allocate nothing. Settings: [`MapConfig`] (the profile's `[map]`).
//!
//! ```
//! use cotrate_core::map::{ElevationMap, MapConfig, PointTraversability, VoxelMap};
//! use nalgebra::Isometry3;
//! let cfg = MapConfig { extent_xy_m: 4.0, ..MapConfig::default() };
//! let (mut voxels, mut map) = (VoxelMap::new(&cfg).unwrap(), ElevationMap::new(&cfg).unwrap());
//! // A flat floor 0.5 m below the sensor.
//! let floor: Vec<[f32; 3]> = (0..400)
//!     .map(|i| [(i % 20) as f32 * 0.1 - 1.0, (i / 20) as f32 * 0.1 - 1.0, -0.5])
//!     .collect();
//! voxels.insert(&Isometry3::identity(), &floor, &PointTraversability::geometry_only());
//! let plane = map.update(&voxels).unwrap();
//! assert!(plane.a.abs() < 1e-9 && (plane.c + 0.5).abs() < 0.2);
//! ```

mod config;
mod elevation;
mod ground;
mod point;
mod voxel;

pub use config::MapConfig;
pub use elevation::ElevationMap;
pub use ground::{GroundPlane, Plane};
pub use point::{PointTraversability, TravImage};
pub use voxel::{InsertStats, Voxel, VoxelMap};
