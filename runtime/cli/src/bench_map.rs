//! `cotrate bench map` (paper, "Traversability-Aware Navigation": "aggregated into a 3D voxel
//! map"): voxel fusion on one core of Ouster-like clouds (the paper's OS0-128: 128 beams over
//! 90 deg, 1024 columns, 10 Hz, ~1.3 M points/s), cast by the simulator's LiDAR model in the
//! E2 world along a straight drive, taken through the whole input path: `PointCloud2` read by
//! its fields, placed in `odom`, every point projected into a traversability prediction,
//! fused into the scrolling voxel map ([`MapGroup`]).
//!
//! The same clouds (sensor frame, float32) can be written for `bench/open3d_voxel.py`
//! (Open3D's voxel down-sampling at the same voxel size), which `--open3d SCRIPT` runs in
//! the same process run, so both numbers come from one session. File format: little-endian
//! `u32` cloud count, then per cloud `u32` n and `n x 3` float32.
//!
//! [`map_plan_cycle`] times one planning-group cycle (cloud fused, 2.5-D map cut, plan) for
//! `bench plan`.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use cotrate_adapters::ros2_msgs::{PointCloud2, PointField};
use cotrate_core::map::{MapConfig, TravImage};
use cotrate_core::plan::PlanConfig;
use cotrate_sim::lidar::LidarModel;
use cotrate_sim::{LidarConfig, Robot, Scenario, SimConfig};

use cotrate_runtime::map_group::MapGroup;
use cotrate_runtime::RuntimeError;

/// Median of `v` (sorted in place); NaN when empty.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The OS0-128 geometry (90 deg vertical field of view, 50 m range).
pub fn ouster_config() -> LidarConfig {
    LidarConfig {
        rings: 128,
        columns: 1024,
        elevation_deg: (-45.0, 45.0),
        max_range_m: 50.0,
        hz: 10.0,
    }
}

/// One simulated cloud with the base pose it was cast from.
pub struct BenchCloud {
    pub pose: Isometry3<f64>,
    pub cloud: PointCloud2,
}

/// `clouds` Ouster-like clouds along a 1 m/s drive across the E2 world (seed 0), 0.1 s
/// apart, as the simulator publishes them (`x, y, z, intensity` float32, `lidar` frame).
pub fn ouster_clouds(clouds: usize) -> Vec<BenchCloud> {
    let (_, world) = cotrate_sim::record::build_world(&SimConfig {
        scenario: Scenario::E2,
        ..SimConfig::default()
    });
    let mount = cotrate_sim::record::lidar_mount(Robot::Spot);
    let lidar = LidarModel::new(ouster_config(), mount);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    (0..clouds)
        .map(|i| {
            let (x, y) = (9.0 + 0.1 * i as f64, 9.0 + 0.1 * i as f64);
            let z = world.solid_height(x, y) + 0.5;
            let yaw = std::f64::consts::FRAC_PI_4;
            let mut data = Vec::new();
            let n = lidar.scan(&world, [x, y, z], [0.0, 0.0, yaw], &mut rng, &mut data);
            BenchCloud {
                pose: Isometry3::from_parts(
                    Translation3::new(x, y, z),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
                ),
                cloud: PointCloud2 {
                    height: 1,
                    width: n,
                    fields: PointField::xyzi_f32(),
                    point_step: 16,
                    row_step: 16 * n,
                    is_dense: true,
                    data,
                    ..PointCloud2::default()
                },
            }
        })
        .collect()
}

/// A map group of the default `[map]` and `[plan]` with the simulator's Spot LiDAR mount and
/// a forward camera of 64 x 48 prediction pixels.
fn bench_group() -> Result<(MapGroup, Vec<f32>), RuntimeError> {
    let mount = cotrate_sim::record::lidar_mount(Robot::Spot);
    let camera = cotrate_sim::camera::camera_spec(Robot::Spot, (64, 48));
    let group = MapGroup::new(
        &MapConfig::default(),
        &PlanConfig::default(),
        Isometry3::translation(mount[0], mount[1], mount[2]),
        Some(&camera),
    )?;
    let image = (0..64 * 48).map(|i| (i % 64) as f32 / 64.0).collect();
    Ok((group, image))
}

/// The `bench map` JSON (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct MapBenchReport {
    /// Points fused per second on one core (median cloud).
    pub points_per_s: f64,
    pub clouds: usize,
    /// Mean points per cloud (misses dropped, as the simulator publishes them).
    pub points_per_cloud: f64,
    pub median_ms_per_cloud: f64,
    /// Fraction of fused points that took a traversability from the prediction.
    pub with_traversability: f64,
    pub voxel_m: f64,
    /// Open3D `voxel_down_sample` of the same clouds, when `--open3d` ran it.
    pub open3d_points_per_s: Option<f64>,
    pub open3d_version: Option<String>,
    /// `points_per_s / open3d_points_per_s`.
    pub ratio_vs_open3d: Option<f64>,
}

/// Fuses `clouds` Ouster-like clouds `rounds` times each, timing every cloud.
pub fn bench_map(
    clouds: usize,
    rounds: usize,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(MapBenchReport, Vec<BenchCloud>), RuntimeError> {
    let scans = ouster_clouds(clouds.max(1));
    let (mut group, image) = bench_group()?;
    let img = TravImage::new(&image, 64, 48)?;
    let mut ms = Vec::with_capacity(scans.len() * rounds.max(1));
    let (mut points, mut with_trav, mut fused) = (0u64, 0u64, 0u64);
    let total = (scans.len() * rounds.max(1)) as u64;
    for round in 0..rounds.max(1) {
        for (i, s) in scans.iter().enumerate() {
            let t = i as f64 * 0.1;
            let pose = s.pose;
            let lookup = move |_t: f64| Some(pose);
            group.push_prediction(t, &img);
            let before = group.counters();
            let t0 = Instant::now();
            group.push_cloud(t, &s.cloud);
            group.lidar_cycle(&lookup);
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
            let after = group.counters();
            points += u64::from(s.cloud.width);
            fused += after.points_fused - before.points_fused;
            with_trav += after.points_with_traversability - before.points_with_traversability;
            progress((round * scans.len() + i + 1) as u64, total);
        }
    }
    let per_cloud = points as f64 / ms.len() as f64;
    let median_ms = median(&mut ms);
    Ok((
        MapBenchReport {
            points_per_s: per_cloud / (median_ms * 1e-3),
            clouds: scans.len(),
            points_per_cloud: per_cloud,
            median_ms_per_cloud: median_ms,
            with_traversability: with_trav as f64 / fused.max(1) as f64,
            voxel_m: MapConfig::default().resolution_m,
            open3d_points_per_s: None,
            open3d_version: None,
            ratio_vs_open3d: None,
        },
        scans,
    ))
}

/// Writes the clouds' points (sensor frame, float32) in the format of the module docs.
pub fn write_clouds(path: &Path, clouds: &[BenchCloud]) -> Result<(), RuntimeError> {
    let io = |source| RuntimeError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    out.write_all(&(clouds.len() as u32).to_le_bytes())
        .map_err(io)?;
    let mut xyz = Vec::new();
    for c in clouds {
        let view = cotrate_adapters::point_cloud::PointCloudView::new(&c.cloud)?;
        xyz.resize(view.len(), [0.0f32; 3]);
        let n = view.read_xyz(&mut xyz).points;
        out.write_all(&(n as u32).to_le_bytes()).map_err(io)?;
        for p in &xyz[..n] {
            for v in p {
                out.write_all(&v.to_le_bytes()).map_err(io)?;
            }
        }
    }
    out.flush().map_err(io)
}

/// Medians of one planning-group cycle and its parts (ms).
#[derive(Debug, Clone, Copy)]
pub struct CycleTimes {
    pub total_ms: f64,
    pub insert_ms: f64,
    pub elevation_ms: f64,
    pub plan_ms: f64,
    pub points: usize,
}

/// `runs` map + plan cycles: one Ouster-like cloud fused, then the planning group (2.5-D
/// map cut on the default 200 x 200 x 30 grid, A* 15 m ahead).
pub fn map_plan_cycle(
    runs: usize,
    progress: &mut dyn FnMut(u64),
) -> Result<CycleTimes, RuntimeError> {
    let scans = ouster_clouds(runs.max(1));
    let (mut group, image) = bench_group()?;
    let img = TravImage::new(&image, 64, 48)?;
    let (mut insert, mut elevation, mut plan, mut total) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, s) in scans.iter().enumerate() {
        let t = i as f64 * 0.1;
        let pose = s.pose;
        let p = pose.translation.vector;
        group.push_prediction(t, &img);
        let t0 = Instant::now();
        group.push_cloud(t, &s.cloud);
        group.lidar_cycle(&move |_| Some(pose));
        let t1 = Instant::now();
        // No goal set: the planning group only cuts the 2.5-D map; the plan is timed apart.
        group.planning_cycle(t, None);
        let t2 = Instant::now();
        let status = group.plan([p.x, p.y], [p.x + 10.6, p.y + 10.6]);
        let t3 = Instant::now();
        if let Err(s) = status {
            return Err(RuntimeError::Bench {
                reason: format!("map + plan cycle: plan failed: {s:?}"),
            });
        }
        insert.push((t1 - t0).as_secs_f64() * 1e3);
        elevation.push((t2 - t1).as_secs_f64() * 1e3);
        plan.push((t3 - t2).as_secs_f64() * 1e3);
        total.push((t3 - t0).as_secs_f64() * 1e3);
        progress(i as u64 + 1);
    }
    Ok(CycleTimes {
        total_ms: median(&mut total),
        insert_ms: median(&mut insert),
        elevation_ms: median(&mut elevation),
        plan_ms: median(&mut plan),
        points: scans.iter().map(|s| s.cloud.width as usize).sum::<usize>() / scans.len(),
    })
}
