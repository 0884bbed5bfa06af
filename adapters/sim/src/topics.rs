//! The topics of a simulated log: registration in a fixed order on the adapters' writer, the
//! static ground truth written once at t = 0, and small message builders.

use std::fs::File;
use std::io::BufWriter;

use cotrate_adapters::mcap_writer::Ros2McapWriter;
use cotrate_adapters::ros2_msgs::{
    cotrate_sim_msgs as gt, geometry_msgs as geo, nav_msgs, sensor_msgs, std_msgs, tf2_msgs,
    Header, HeightGrid, MsgDef, Pose, PoseArray, TerrainEffortTable, TerrainGrid, TfMessage,
    Transform, TransformStamped, Vector3,
};
use cotrate_core::camera::CameraSpec;

use super::effort::effort_table;
use super::lidar::LidarModel;
use super::scenario::ScenarioWorld;
use super::terrain::TERRAINS;
use super::world::World;
use super::{Robot, SimConfig, SimError};

/// The writer every simulated log goes through.
pub(crate) type LogWriter = Ros2McapWriter<BufWriter<File>>;

/// Channel ids of every topic, and `(id, topic)` in registration order.
pub(crate) struct Channels {
    pub tf_static: u16,
    pub grid: u16,
    pub height: u16,
    pub effort: u16,
    pub goals: u16,
    pub imu: u16,
    pub joints: u16,
    /// Spot `/status/feet`, Husky `/status`.
    pub extra: u16,
    pub odom: u16,
    pub tf: u16,
    pub cmd: u16,
    pub image: u16,
    pub info: u16,
    pub label: u16,
    pub lidar: u16,
    pub pose: u16,
    pub terrain_id: u16,
    pub order: Vec<(u16, String)>,
}

impl Channels {
    /// Register every topic of `robot`'s log, in a fixed order.
    pub fn add(w: &mut LogWriter, robot: Robot, cam: &CameraSpec) -> Result<Channels, SimError> {
        let mut order = Vec::new();
        let mut add = |topic: &str, def: &'static MsgDef| -> Result<u16, SimError> {
            let id = w.add_topic(topic, def)?;
            order.push((id, topic.to_string()));
            Ok(id)
        };
        let (extra, odom) = match robot {
            Robot::Spot => ("/status/feet", "/odometry"),
            Robot::Husky => ("/status", "/husky_velocity_controller/odom"),
        };
        Ok(Channels {
            tf_static: add("/tf_static", &tf2_msgs::TF_MESSAGE)?,
            grid: add("/gt/terrain_grid", &gt::TERRAIN_GRID)?,
            height: add("/gt/heightfield", &gt::HEIGHT_GRID)?,
            effort: add("/gt/effort_table", &gt::EFFORT_TABLE)?,
            goals: add("/gt/goals", &geo::POSE_ARRAY)?,
            imu: add("/imu/data", &sensor_msgs::IMU)?,
            joints: add("/joint_states", &sensor_msgs::JOINT_STATE)?,
            extra: add(extra, &sensor_msgs::JOINT_STATE)?,
            odom: add(odom, &nav_msgs::ODOMETRY)?,
            tf: add("/tf", &tf2_msgs::TF_MESSAGE)?,
            cmd: add("/cmd_vel", &geo::TWIST)?,
            image: add(&cam.image_topic, &sensor_msgs::IMAGE)?,
            info: add(&cam.info_topic, &sensor_msgs::CAMERA_INFO)?,
            label: add("/gt/terrain_label", &sensor_msgs::IMAGE)?,
            lidar: add("/lidar/points", &sensor_msgs::POINT_CLOUD2)?,
            pose: add("/gt/pose", &geo::POSE_STAMPED)?,
            terrain_id: add("/gt/terrain_id", &std_msgs::UINT8)?,
            order,
        })
    }
}

pub(crate) fn pose(p: [f64; 3], q: [f64; 4]) -> Pose {
    Pose {
        position: p.into(),
        orientation: q.into(),
    }
}

pub(crate) fn transform(
    t_ns: u64,
    parent: &str,
    child: &str,
    p: [f64; 3],
    q: [f64; 4],
) -> TransformStamped {
    TransformStamped {
        header: Header::new(t_ns, parent),
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: p.into(),
            rotation: q.into(),
        },
    }
}

/// `/tf_static` (camera and LiDAR mounts) and the world's ground truth, at `t0`.
pub(crate) fn write_static(
    w: &mut LogWriter,
    ch: &Channels,
    cfg: &SimConfig,
    sw: &ScenarioWorld,
    world: &World,
    (cam, lidar): (&CameraSpec, &LidarModel),
    t0: u64,
) -> Result<(), SimError> {
    let transforms = vec![
        transform(t0, "base_link", &cam.frame, cam.translation, cam.rotation),
        transform(t0, "base_link", "lidar", lidar.mount, [0.0, 0.0, 0.0, 1.0]),
    ];
    w.write_message(ch.tf_static, t0, &TfMessage { transforms })?;
    let names: Vec<String> = TERRAINS.iter().map(|t| t.name.to_string()).collect();
    let origin = Vector3 {
        x: world.origin[0],
        y: world.origin[1],
        z: 0.0,
    };
    let grid = TerrainGrid {
        header: Header::new(t0, "world"),
        resolution: world.res as f32,
        width: world.nx as u32,
        height: world.ny as u32,
        origin,
        class_names: names.clone(),
        data: world.terrain.clone(),
    };
    w.write_message(ch.grid, t0, &grid)?;
    let heights = HeightGrid {
        header: Header::new(t0, "world"),
        resolution: world.res as f32,
        width: world.nx as u32,
        height: world.ny as u32,
        origin,
        solid: world.solid.clone(),
        canopy: world.canopy.clone(),
    };
    w.write_message(ch.height, t0, &heights)?;
    let (power, effort) = effort_table(cfg.robot);
    let table = TerrainEffortTable {
        header: Header::new(t0, "world"),
        robot: cfg.robot.name().to_string(),
        names,
        ids: (0..TERRAINS.len() as u8).collect(),
        mean_power_w: power,
        effort,
        rolling_resistance: TERRAINS.iter().map(|t| t.rolling_resistance).collect(),
        sinkage_m: TERRAINS.iter().map(|t| t.sinkage_m).collect(),
        slip: TERRAINS.iter().map(|t| t.slip).collect(),
        roughness_rms_m: TERRAINS.iter().map(|t| t.roughness_rms_m).collect(),
    };
    w.write_message(ch.effort, t0, &table)?;
    let poses = sw
        .mission
        .goals
        .iter()
        .flat_map(|(s, g)| [s, g])
        .map(|p| {
            pose(
                [p[0], p[1], world.solid_height(p[0], p[1])],
                [0.0, 0.0, 0.0, 1.0],
            )
        })
        .collect();
    let goals = PoseArray {
        header: Header::new(t0, "world"),
        poses,
    };
    w.write_message(ch.goals, t0, &goals)?;
    Ok(())
}
