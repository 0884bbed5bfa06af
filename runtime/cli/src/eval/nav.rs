//! One method's navigation run on one environment's log (paper, "Traversability-Aware
//! Navigation" and "Path Evaluation"): the log is streamed once in file order
//! ([`TopicStream`]: the true pose [`POSE_TOPIC`], camera, label image and LiDAR); poses go
//! into a pose buffer of the profile's `[pose]` size, each camera frame through the method's [`TravSource`] into the
//! map group's predictions, each cloud through the LiDAR group into the voxel map (anchored
//! on the environment). At the end the planning group cuts the 2.5-D map and every start/goal
//! pair of `/gt/goals` is planned on it; paths and the map are scored against the ground
//! truth ([`super::metrics`]).
//!
//! A method predicts when a frame's label image arrives (the simulator writes the rgb image,
//! its camera info, then the label, all at the frame's stamp); a frame without a label is
//! predicted with `label = None` when the next frame arrives. Undecodable messages are
//! counted, never fatal.

use std::path::Path;

use cotrate_adapters::bulk_reader::{stamp_s, TopicStream};
use cotrate_adapters::ros2_msgs::{
    Image, MsgDef, PointCloud2, PoseArray, PoseStamped, Ros2Message, TerrainEffortTable,
    TerrainGrid,
};
use cotrate_core::map::MapConfig;
use cotrate_core::plan::PlanConfig;
use cotrate_core::profile::Profile;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::metrics::{miou_25d, path_effort};
use super::truth::GroundTruth;
use super::{EnvResult, PathResult, PredictionBuffer, TravSource, EVAL_EXTENT_M};
use cotrate_runtime::map_group::{MapGroup, PlanStatus};
use cotrate_runtime::RuntimeError;

/// Ground-truth label images.
pub const LABEL_TOPIC: &str = "/gt/terrain_label";
/// The true pose in `world` (10 Hz): the evaluation's stand-in for the paper's LiDAR
/// odometry. The simulator's leg / wheel odometry drifts by design (about 0.2 deg/s of yaw:
/// 25 deg and metres of position after two minutes), which smears a map of a whole
/// environment; the paper maps "using LiDAR odometry", which does not drift like that. With
/// it `odom` = `world`, so maps and paths are scored in the ground truth's frame.
pub const POSE_TOPIC: &str = "/gt/pose";
const GRID_TOPIC: &str = "/gt/terrain_grid";
const EFFORT_TOPIC: &str = "/gt/effort_table";
const GOALS_TOPIC: &str = "/gt/goals";
/// Centre of the test environments (m, `world`), where the evaluation map is anchored.
pub const ENV_CENTRE: [f64; 2] = [25.0, 25.0];

/// Topic indices of the stream.
const CAMERA: usize = 0;
const LABEL: usize = 1;
const LIDAR: usize = 2;
const ODOMETRY: usize = 3;

/// The static ground truth of a simulated log (written once at its start: the stream stops
/// as soon as all three were read).
pub fn read_truth(log: &Path) -> Result<GroundTruth, RuntimeError> {
    let wanted = vec![
        (GRID_TOPIC.to_string(), vec![TerrainGrid::DEF]),
        (EFFORT_TOPIC.to_string(), vec![TerrainEffortTable::DEF]),
        (GOALS_TOPIC.to_string(), vec![PoseArray::DEF]),
    ];
    let mut stream = TopicStream::open(log, wanted)?;
    let (mut grid, mut table, mut goals) = (None, None, None);
    while grid.is_none() || table.is_none() || goals.is_none() {
        let Some(m) = stream.next_message()? else {
            break;
        };
        let p = m.payload;
        match m.topic {
            0 => grid = TerrainGrid::decode(p).ok().or(grid),
            1 => table = TerrainEffortTable::decode(p).ok().or(table),
            _ => goals = PoseArray::decode(p).ok().or(goals),
        }
    }
    let missing = |what: &str| RuntimeError::Eval {
        reason: format!("{}: no decodable {what}", log.display()),
    };
    GroundTruth::new(
        &grid.ok_or_else(|| missing(GRID_TOPIC))?,
        &table.ok_or_else(|| missing(EFFORT_TOPIC))?,
        &goals.ok_or_else(|| missing(GOALS_TOPIC))?,
    )
}

/// What one drive left: the map group (its 2.5-D map cut) and the counts.
pub struct Drive {
    pub group: MapGroup,
    pub undecodable: u64,
    pub poses_dropped: u64,
    pub frames_predicted: u64,
}

/// The evaluation's `[map]`: the profile's, over [`EVAL_EXTENT_M`].
pub fn eval_map_config(profile: &Profile) -> MapConfig {
    MapConfig {
        extent_xy_m: EVAL_EXTENT_M,
        ..profile.map.clone()
    }
}

/// `world <- base_link` of a ground-truth pose.
fn isometry(m: &PoseStamped) -> Isometry3<f64> {
    let (p, q) = (m.pose.position, m.pose.orientation);
    Isometry3::from_parts(
        Translation3::new(p.x, p.y, p.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// A held camera frame waiting for its label.
struct Frame {
    stamp: f64,
    width: usize,
    height: usize,
    rgb: Vec<u8>,
    predicted: bool,
}

/// Streams `log` through a map group of `profile` (with `plan`), the camera frames through
/// `source` (`None`: geometry only).
pub fn drive(
    log: &Path,
    profile: &Profile,
    plan: &PlanConfig,
    mut source: Option<&mut dyn TravSource>,
) -> Result<Drive, RuntimeError> {
    let (Some(camera), Some(lidar), Some(pose)) = (&profile.camera, &profile.lidar, &profile.pose)
    else {
        return Err(RuntimeError::Eval {
            reason: format!(
                "profile `{}` needs [camera], [lidar] and [pose] to map a drive",
                profile.name
            ),
        });
    };
    let defs = |d: &'static MsgDef| vec![d];
    let wanted = vec![
        (camera.image_topic.clone(), defs(Image::DEF)),
        (LABEL_TOPIC.to_string(), defs(Image::DEF)),
        (lidar.topic.clone(), defs(PointCloud2::DEF)),
        (POSE_TOPIC.to_string(), defs(PoseStamped::DEF)),
    ];
    let mut stream = TopicStream::open(log, wanted)?;
    let mut group = MapGroup::new(
        &eval_map_config(profile),
        plan,
        lidar.base_from_lidar(),
        Some(camera),
    )?;
    group.set_anchor(Some(ENV_CENTRE));
    let mut poses = pose.buffer();
    let pixels = camera.width as usize * camera.height as usize;
    let mut prediction = PredictionBuffer::with_capacity(pixels);
    let mut frame = Frame {
        stamp: f64::NAN,
        width: 0,
        height: 0,
        rgb: Vec::with_capacity(3 * pixels),
        predicted: true,
    };
    let (mut undecodable, mut poses_dropped, mut frames_predicted) = (0u64, 0u64, 0u64);
    let mut last_t = f64::NAN;
    while let Some(m) = stream.next_message()? {
        let (topic, log_ns, payload) = (m.topic, m.log_time_ns, m.payload);
        let mut predict = |frame: &mut Frame, label: Option<&[u8]>, group: &mut MapGroup| {
            frame.predicted = true;
            let Some(src) = source.as_deref_mut() else {
                return Ok::<(), RuntimeError>(());
            };
            let (w, h) = (frame.width, frame.height);
            if src.predict(frame.stamp, &frame.rgb, w, h, label, &mut prediction)? {
                frames_predicted += 1;
                group.push_prediction(frame.stamp, &prediction.image()?);
            }
            Ok(())
        };
        match topic {
            CAMERA | LABEL => {
                let Ok(img) = Image::decode(payload) else {
                    undecodable += 1;
                    continue;
                };
                let t = stamp_s(&img.header, log_ns);
                let (w, h) = (img.width as usize, img.height as usize);
                if topic == CAMERA {
                    if img.encoding != "rgb8" || img.data.len() < 3 * w * h || w * h > pixels {
                        undecodable += 1;
                        continue;
                    }
                    if !frame.predicted {
                        predict(&mut frame, None, &mut group)?;
                    }
                    frame.rgb.clear();
                    frame.rgb.extend_from_slice(&img.data[..3 * w * h]);
                    (frame.stamp, frame.width, frame.height) = (t, w, h);
                    frame.predicted = false;
                } else if !frame.predicted
                    && t == frame.stamp
                    && (w, h) == (frame.width, frame.height)
                {
                    let label = img.data.get(..w * h);
                    predict(&mut frame, label, &mut group)?;
                }
            }
            LIDAR => match PointCloud2::decode(payload) {
                Ok(cloud) => {
                    let t = stamp_s(&cloud.header, log_ns);
                    group.push_cloud(t, &cloud);
                    group.lidar_cycle(&|t| poses.at(t));
                    last_t = t;
                }
                Err(_) => undecodable += 1,
            },
            ODOMETRY => match PoseStamped::decode(payload) {
                Ok(m) => {
                    let (t, pose) = (stamp_s(&m.header, log_ns), isometry(&m));
                    if poses.push(t, &pose).is_err() {
                        poses_dropped += 1;
                    }
                }
                Err(_) => undecodable += 1,
            },
            _ => {}
        }
    }
    group.planning_cycle(last_t, None);
    Ok(Drive {
        group,
        undecodable,
        poses_dropped,
        frames_predicted,
    })
}

/// Plans every start/goal pair of the drive's ground truth on its 2.5-D map and scores the
/// paths and the map. Also returns each path's points (m) for the pictures.
pub fn score(
    drive: &mut Drive,
    gt: &GroundTruth,
    with_traversability: bool,
) -> (EnvResult, Vec<Vec<[f64; 2]>>) {
    let mut paths = Vec::with_capacity(gt.goals.len());
    let mut points = Vec::with_capacity(gt.goals.len());
    for &(start, goal) in &gt.goals {
        let status = drive.group.plan(start, goal);
        let grid = drive.group.elevation().grid();
        let mut pts: Vec<[f64; 2]> = drive
            .group
            .path()
            .iter()
            .map(|&c| grid.center_of(c))
            .collect();
        let reached = matches!(status, Ok(PlanStatus::Planned { .. }))
            && drive.group.path().last().copied() == grid.cell_of(goal);
        if reached {
            // The path runs from the start's to the goal's cell centre; score it from the
            // start to the goal themselves.
            pts[0] = start;
            if let Some(last) = pts.last_mut() {
                *last = goal;
            }
        }
        let e = path_effort(&pts, gt);
        paths.push(PathResult {
            start,
            goal,
            length_m: e.length_m,
            effort: e.effort,
            reached,
            obstacle_m: e.obstacle_m,
        });
        points.push(pts);
    }
    let n = paths.len().max(1) as f64;
    let total_u: f64 = paths.iter().map(|p| p.effort).sum();
    let total_l: f64 = paths.iter().map(|p| p.length_m).sum();
    let map = drive.group.elevation();
    let grid = map.grid();
    let miou = with_traversability
        .then(|| {
            let centres: Vec<[f64; 2]> = (0..map.cells() * map.cells())
                .map(|i| grid.center_of(grid.cell(i)))
                .collect();
            miou_25d(&centres, map.traversability(), gt)
        })
        .flatten();
    (
        EnvResult {
            effort: total_u / n,
            epl: if total_l > 0.0 {
                total_u / total_l
            } else {
                f64::NAN
            },
            miou_25d: miou,
            paths,
            miou_2d: None,
            iou_2d: None,
            map: drive.group.counters(),
            capture: None,
        },
        points,
    )
}
