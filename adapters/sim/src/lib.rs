//! # cotrate-sim — a simulated world: the same ROS 2 messages a robot produces, with ground truth
//!
//! The paper's dataset (two robots, 11 terrains, images, LiDAR, motor currents) is not public,
//! so this crate builds a seeded, deterministic world and records ordinary ROS 2 MCAP logs
//! from it, so that every downstream stage is exercised through the real MCAP reading path.
//! It owns no wire format: messages are `cotrate_adapters::ros2_msgs` types written by
//! `cotrate_adapters::mcap_writer::Ros2McapWriter` (rosbag2-style MCAP), and the camera is
//! `cotrate_core::camera::CameraSpec`, the model the robot profiles use.
//!
//! What lives where:
//!
//! | file | owns |
//! |---|---|
//! | [`terrain`] | the paper's 11 terrains: physical (roughness, rolling resistance, sinkage, slip) and visual parameters |
//! | [`noise`] | deterministic hash / value noise shared by heights, roughness and textures |
//! | [`world`] | heightfield, obstacles, terrain grid, queries |
//! | [`scenario`] | layouts (continual sequence, E1-E3) and the robot's mission |
//! | [`robot`] | common body state, waypoint controller; [`legged`] Spot, [`wheeled`] Husky dynamics |
//! | [`sensors`] | IMU, odometry with slip and drift, sensor noise |
//! | [`camera`] | each robot's `CameraSpec`, its pose in the world, ray-cast render and per-pixel label image |
//! | [`lidar`] | ray cast rings x columns into a point cloud |
//! | [`effort`] | the ground-truth effort table from simulated motor power |
//! | [`record`] | the simulation loop writing everything to MCAP; `topics`: the channels and the static ground truth |
//! | [`render`] | PNG helpers: camera contact sheet per terrain, top-down of an environment |
//!
//! Sensor values come from the simulated physics (the terrain under the feet or wheels
//! changes forces, sinkage, slip and vibration), never from the label itself.
//!
//! ```no_run
//! use cotrate_sim::{simulate, Robot, Scenario, SimConfig};
//! let cfg = SimConfig { robot: Robot::Husky, scenario: Scenario::E1, seconds: 30.0, ..SimConfig::default() };
//! let summary = simulate(&cfg, std::path::Path::new("husky_e1.mcap"), &mut |_f| {}).unwrap();
//! println!("{} messages", summary.messages);
//! ```

pub mod camera;
pub mod effort;
pub mod legged;
pub mod lidar;
pub mod noise;
pub mod record;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod sensors;
pub mod terrain;
mod topics;
pub mod wheeled;
pub mod world;

use std::path::{Path, PathBuf};

pub use record::simulate;
pub use render::{render_contact_sheet, render_top_down};

/// Which embodiment to simulate (paper: Boston Dynamics Spot and Clearpath Husky).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Robot {
    /// Legged, 12 joints, foot contact forces, every channel >= 10 Hz.
    Spot,
    /// Skid-steer wheeled, 4 wheels, motor driver currents at 1 Hz.
    Husky,
}

impl Robot {
    /// Lower-case name used on the command line and in profiles.
    pub fn name(self) -> &'static str {
        match self {
            Robot::Spot => "spot",
            Robot::Husky => "husky",
        }
    }
}

impl std::str::FromStr for Robot {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        match s.to_ascii_lowercase().as_str() {
            "spot" => Ok(Robot::Spot),
            "husky" => Ok(Robot::Husky),
            _ => Err(SimError::UnknownName {
                what: "robot",
                name: s.to_string(),
            }),
        }
    }
}

/// Which world and mission (paper: continual-learning sequence; test environments E1-E3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scenario {
    /// The 11 terrains in the paper's order, one block after another, asphalt reference first.
    Continual,
    /// Grass, asphalt, cobblestone, coarse gravel.
    E1,
    /// Grass, cobblestone with grass, asphalt, cobblestone.
    E2,
    /// Grass, cobblestone, sand, bare dirt.
    E3,
}

impl Scenario {
    /// Name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Continual => "continual",
            Scenario::E1 => "E1",
            Scenario::E2 => "E2",
            Scenario::E3 => "E3",
        }
    }
}

impl std::str::FromStr for Scenario {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        match s.to_ascii_lowercase().as_str() {
            "continual" => Ok(Scenario::Continual),
            "e1" => Ok(Scenario::E1),
            "e2" => Ok(Scenario::E2),
            "e3" => Ok(Scenario::E3),
            _ => Err(SimError::UnknownName {
                what: "scenario",
                name: s.to_string(),
            }),
        }
    }
}

/// LiDAR geometry (an Ouster/Velodyne-like spinning sensor, thinned to keep logs small).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarConfig {
    pub rings: usize,
    pub columns: usize,
    /// Lowest and highest beam elevation, degrees.
    pub elevation_deg: (f64, f64),
    pub max_range_m: f64,
    pub hz: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            rings: 16,
            columns: 180,
            elevation_deg: (-30.0, 15.0),
            max_range_m: 30.0,
            hz: 10.0,
        }
    }
}

/// Everything that defines one simulated log. Same config -> byte-identical MCAP.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    pub robot: Robot,
    pub scenario: Scenario,
    /// Length of the log, seconds of simulated time.
    pub seconds: f64,
    pub seed: u64,
    /// Camera rate (Hz); the label image follows it.
    pub camera_hz: f64,
    /// Camera image size (width, height) in pixels.
    pub camera_size: (u32, u32),
    /// The camera's exposure and white balance (default: metered on the run's light).
    pub exposure: camera::Exposure,
    pub lidar: LidarConfig,
}

impl Default for SimConfig {
    /// Defaults sized so that a 10-minute log stays at a few hundred MB (see README).
    fn default() -> Self {
        Self {
            robot: Robot::Spot,
            scenario: Scenario::Continual,
            seconds: 600.0,
            seed: 0,
            camera_hz: 2.0,
            camera_size: (320, 240),
            exposure: camera::Exposure::default(),
            lidar: LidarConfig::default(),
        }
    }
}

impl SimConfig {
    /// A log with the smallest camera (16 x 16 at `sensor_hz`) and LiDAR (1 x 8 at
    /// `sensor_hz`): every proprioceptive topic and the ground truth at full rate, for tests
    /// and quick experiments that do not look at images.
    pub fn proprio_only(
        robot: Robot,
        scenario: Scenario,
        seconds: f64,
        seed: u64,
        sensor_hz: f64,
    ) -> Self {
        Self {
            robot,
            scenario,
            seconds,
            seed,
            camera_hz: sensor_hz,
            camera_size: (16, 16),
            exposure: camera::Exposure::default(),
            lidar: LidarConfig {
                rings: 1,
                columns: 8,
                hz: sensor_hz,
                ..LidarConfig::default()
            },
        }
    }

    /// Check every value once; the simulation itself then trusts the config.
    pub fn validate(&self) -> Result<(), SimError> {
        fn bad(field: &'static str, reason: &str) -> SimError {
            SimError::InvalidConfig {
                field,
                reason: reason.to_string(),
            }
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0 && self.seconds <= 86_400.0) {
            return Err(bad("seconds", "must be in (0, 86400]"));
        }
        if !(self.camera_hz.is_finite() && self.camera_hz > 0.0 && self.camera_hz <= 30.0) {
            return Err(bad("camera_hz", "must be in (0, 30]"));
        }
        let (w, h) = self.camera_size;
        if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
            return Err(bad("camera_size", "width and height must be in [16, 4096]"));
        }
        let l = &self.lidar;
        if !(1..=256).contains(&l.rings) || !(8..=4096).contains(&l.columns) {
            return Err(bad("lidar", "rings in [1, 256], columns in [8, 4096]"));
        }
        let (lo, hi) = l.elevation_deg;
        if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -89.0 && hi <= 89.0) {
            return Err(bad("lidar.elevation_deg", "need -89 <= low < high <= 89"));
        }
        if !(l.max_range_m.is_finite() && l.max_range_m > 1.0 && l.max_range_m <= 200.0) {
            return Err(bad("lidar.max_range_m", "must be in (1, 200]"));
        }
        if !(l.hz.is_finite() && l.hz > 0.0 && l.hz <= 20.0) {
            return Err(bad("lidar.hz", "must be in (0, 20]"));
        }
        Ok(())
    }
}

/// What a finished simulation wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSummary {
    pub out: PathBuf,
    pub messages: u64,
    pub bytes: u64,
    pub seconds: f64,
    /// Messages per topic, in topic-registration order.
    pub topics: Vec<(String, u64)>,
    /// Terrain names in the order the robot first drove onto them.
    pub visit_order: Vec<String>,
    /// Mean simulated motor power (W) per terrain actually driven on, by terrain id.
    pub measured_power_w: Vec<(String, f64)>,
}

/// Errors of the simulated world.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("invalid simulation config `{field}`: {reason}")]
    InvalidConfig { field: &'static str, reason: String },
    #[error("unknown {what} `{name}`")]
    UnknownName { what: &'static str, name: String },
    #[error("i/o error on {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Writing the log (MCAP or CDR) through the adapters' writer failed.
    #[error("writing the log: {0}")]
    Write(#[from] cotrate_adapters::AdapterError),
    #[error("png write error on {path}: {reason}")]
    Png { path: PathBuf, reason: String },
}

impl SimError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
