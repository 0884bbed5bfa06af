//! The simulation loop: builds the scenario's world, runs the robot's physics at 400 Hz and
//! writes every sensor and ground-truth topic to one MCAP file (profile `ros2`, zstd chunks,
//! CDR payloads, full `ros2msg` schemas). Output is a pure function of the [`SimConfig`]: log
//! times start at a fixed epoch, the library string and all metadata are constant, zstd runs
//! single-threaded, so the same config gives a byte-identical file. Memory stays bounded:
//! message buffers are reused and the writer holds one chunk at a time.
//!
//! Topics (all robots): `/imu/data` (Imu, 100 Hz), `/joint_states` (JointState, 50 Hz),
//! odometry (Odometry, 50 Hz), `/tf` (odom->base_link, 50 Hz), `/tf_static`, `/cmd_vel`
//! (Twist, 10 Hz), `/camera/image_raw` (rgb8) + `/camera/camera_info` + `/gt/terrain_label`
//! (mono8) at the camera rate, `/lidar/points` (PointCloud2, 10 Hz), `/gt/pose` (PoseStamped,
//! true pose in `world`, 10 Hz), `/gt/terrain_id` (UInt8, terrain under the robot, 10 Hz),
//! once at the start `/gt/terrain_grid`, `/gt/heightfield`, `/gt/effort_table`, `/gt/goals`
//! (PoseArray: start, goal, start, goal, ...). Odometry is `/odometry` (Spot) or
//! `/husky_velocity_controller/odom` (Husky). Spot adds `/status/feet` (Spot's FootState as a
//! JointState: `name` = `<foot>_<quantity>` for the 16 quantities of [`legged::FOOT_FIELDS`],
//! `position` = the values, 50 Hz); Husky adds `/status` (HuskyStatus as a JointState: `name` =
//! [`wheeled::STATUS`], `position` = 1 s means of currents and voltages, motor temperatures,
//! 1 Hz). These are the layouts the `spot` and `husky` profiles read.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::camera::{self, CameraModel, Gamma};
use super::effort::{effort_table, nominal_speed};
use super::legged::{self, Spot};
use super::lidar::LidarModel;
use super::msgs::{self as m, MsgDef};
use super::robot::{Body, Command, Controller, PHYSICS_DT};
use super::scenario::{self, ScenarioWorld};
use super::sensors::{Imu, Odometer};
use super::terrain::TERRAINS;
use super::wheeled::{self, Husky};
use super::world::World;
use super::{Robot, SimConfig, SimError, SimSummary};

/// Log time of t = 0 (2025-06-15T15:06:40Z), fixed so that logs are reproducible.
pub const EPOCH_NS: u64 = 1_750_000_000_000_000_000;
/// Grid resolution of the world (m).
pub const WORLD_RES: f64 = 0.1;

/// Build the scenario and its world exactly as [`simulate`] does.
pub fn build_world(cfg: &SimConfig) -> (ScenarioWorld, World) {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x57_0E1D);
    let sw = scenario::build(cfg.scenario, cfg.seconds, &mut rng);
    let world = World::build(&sw.layout, WORLD_RES, &mut rng);
    (sw, world)
}

/// Camera of each robot (Alvium-like, 90 deg horizontal field of view).
pub fn camera_model(robot: Robot, size: (u32, u32)) -> CameraModel {
    match robot {
        Robot::Spot => CameraModel::new(size.0, size.1, 90.0, [0.42, 0.0, 0.05], 22.0),
        Robot::Husky => CameraModel::new(size.0, size.1, 90.0, [0.35, 0.0, 0.40], 18.0),
    }
}

/// LiDAR mount of each robot.
pub fn lidar_mount(robot: Robot) -> [f64; 3] {
    match robot {
        Robot::Spot => [0.0, 0.0, 0.22],
        Robot::Husky => [0.1, 0.0, 0.55],
    }
}

enum Sim {
    Spot(Box<Spot>),
    Husky(Box<Husky>),
}

impl Sim {
    fn body(&self) -> &Body {
        match self {
            Sim::Spot(s) => &s.body,
            Sim::Husky(h) => &h.body,
        }
    }
    fn power(&self) -> f64 {
        match self {
            Sim::Spot(s) => s.power_w,
            Sim::Husky(h) => h.power_w,
        }
    }
    fn step(&mut self, cmd: Command, world: &World, rng: &mut ChaCha8Rng) {
        match self {
            Sim::Spot(s) => s.step(cmd, world, rng),
            Sim::Husky(h) => h.step(cmd, world, rng),
        }
    }
}

struct Out {
    w: mcap::Writer<BufWriter<File>>,
    path: std::path::PathBuf,
    buf: Vec<u8>,
    channels: Vec<(u16, String, u32, u64)>,
}

impl Out {
    fn channel(&mut self, topic: &str, def: &MsgDef) -> Result<usize, SimError> {
        let map = |e| SimError::Mcap {
            path: self.path.clone(),
            source: e,
        };
        let sid = self
            .w
            .add_schema(def.name, "ros2msg", def.schema_text().as_bytes())
            .map_err(map)?;
        let map = |e| SimError::Mcap {
            path: self.path.clone(),
            source: e,
        };
        let cid = self
            .w
            .add_channel(sid, topic, "cdr", &BTreeMap::new())
            .map_err(map)?;
        self.channels.push((cid, topic.to_string(), 0, 0));
        Ok(self.channels.len() - 1)
    }

    fn put<T: Serialize>(&mut self, ch: usize, t_ns: u64, msg: &T) -> Result<(), SimError> {
        let (cid, ref topic, seq, _) = self.channels[ch];
        m::encode(msg, &mut self.buf).map_err(|reason| SimError::Cdr {
            topic: topic.clone(),
            reason,
        })?;
        let header = mcap::records::MessageHeader {
            channel_id: cid,
            sequence: seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.w
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| SimError::Mcap {
                path: self.path.clone(),
                source: e,
            })?;
        self.channels[ch].2 += 1;
        self.channels[ch].3 += 1;
        Ok(())
    }
}

fn header(t_ns: u64, frame: &str) -> m::Header {
    m::Header {
        stamp: m::Time::from_ns(t_ns),
        frame_id: frame.to_string(),
    }
}

fn pose(p: [f64; 3], q: [f64; 4]) -> m::Pose {
    m::Pose {
        position: p.into(),
        orientation: q.into(),
    }
}

fn tf(t_ns: u64, parent: &str, child: &str, p: [f64; 3], q: [f64; 4]) -> m::TransformStamped {
    m::TransformStamped {
        header: header(t_ns, parent),
        child_frame_id: child.to_string(),
        transform: m::Transform {
            translation: p.into(),
            rotation: q.into(),
        },
    }
}

fn diag9(v: f64) -> [f64; 9] {
    [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]
}

fn diag36(v: f64) -> m::Cov36 {
    let mut c = [0.0; 36];
    for i in 0..6 {
        c[i * 7] = v;
    }
    m::Cov36(c)
}

/// Simulate `cfg` and write the MCAP log to `out`. `progress` receives the fraction of
/// simulated time done (0..=1), about a hundred times per run.
pub fn simulate(
    cfg: &SimConfig,
    out: &Path,
    progress: &mut dyn FnMut(f64),
) -> Result<SimSummary, SimError> {
    cfg.validate()?;
    let (sw, world) = build_world(cfg);
    let mut phys_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x00B0_D1E5);
    let mut sens_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5E_5050);
    let file = File::create(out).map_err(|e| SimError::io(out, e))?;
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .library("cotrate-sim")
        .chunk_size(Some(2 * 1024 * 1024))
        .compression_threads(0);
    let w = opts
        .create(BufWriter::with_capacity(1 << 20, file))
        .map_err(|e| SimError::Mcap {
            path: out.to_path_buf(),
            source: e,
        })?;
    let mut o = Out {
        w,
        path: out.to_path_buf(),
        buf: Vec::with_capacity(1 << 20),
        channels: Vec::new(),
    };

    // Channels, in a fixed order.
    let c_tf_static = o.channel("/tf_static", &m::TF_MESSAGE)?;
    let c_grid = o.channel("/gt/terrain_grid", &m::TERRAIN_GRID)?;
    let c_height = o.channel("/gt/heightfield", &m::HEIGHT_GRID)?;
    let c_effort = o.channel("/gt/effort_table", &m::EFFORT_TABLE)?;
    let c_goals = o.channel("/gt/goals", &m::POSE_ARRAY)?;
    let c_imu = o.channel("/imu/data", &m::IMU)?;
    let c_joints = o.channel("/joint_states", &m::JOINT_STATE)?;
    let c_extra = match cfg.robot {
        Robot::Spot => o.channel("/status/feet", &m::JOINT_STATE)?,
        Robot::Husky => o.channel("/status", &m::JOINT_STATE)?,
    };
    let c_odom = match cfg.robot {
        Robot::Spot => o.channel("/odometry", &m::ODOMETRY)?,
        Robot::Husky => o.channel("/husky_velocity_controller/odom", &m::ODOMETRY)?,
    };
    let c_tf = o.channel("/tf", &m::TF_MESSAGE)?;
    let c_cmd = o.channel("/cmd_vel", &m::TWIST)?;
    let c_image = o.channel("/camera/image_raw", &m::IMAGE)?;
    let c_info = o.channel("/camera/camera_info", &m::CAMERA_INFO)?;
    let c_label = o.channel("/gt/terrain_label", &m::IMAGE)?;
    let c_lidar = o.channel("/lidar/points", &m::POINT_CLOUD2)?;
    let c_pose = o.channel("/gt/pose", &m::POSE_STAMPED)?;
    let c_tid = o.channel("/gt/terrain_id", &m::UINT8)?;

    let cam = camera_model(cfg.robot, cfg.camera_size);
    let lidar = LidarModel::new(cfg.lidar, lidar_mount(cfg.robot));
    let t0 = EPOCH_NS;

    // Static ground truth at t = 0.
    o.put(
        c_tf_static,
        t0,
        &m::TfMessage {
            transforms: vec![
                tf(
                    t0,
                    "base_link",
                    "camera",
                    cam.mount,
                    cam.base_from_optical_quat(),
                ),
                tf(t0, "base_link", "lidar", lidar.mount, [0.0, 0.0, 0.0, 1.0]),
            ],
        },
    )?;
    let names: Vec<String> = TERRAINS.iter().map(|t| t.name.to_string()).collect();
    let origin = m::Vector3 {
        x: world.origin[0],
        y: world.origin[1],
        z: 0.0,
    };
    o.put(
        c_grid,
        t0,
        &m::TerrainGrid {
            header: header(t0, "world"),
            resolution: world.res as f32,
            width: world.nx as u32,
            height: world.ny as u32,
            origin,
            class_names: names.clone(),
            data: m::Bytes(&world.terrain),
        },
    )?;
    o.put(
        c_height,
        t0,
        &m::HeightGrid {
            header: header(t0, "world"),
            resolution: world.res as f32,
            width: world.nx as u32,
            height: world.ny as u32,
            origin,
            solid: &world.solid,
            canopy: &world.canopy,
        },
    )?;
    let (power, effort) = effort_table(cfg.robot);
    o.put(
        c_effort,
        t0,
        &m::TerrainEffortTable {
            header: header(t0, "world"),
            robot: cfg.robot.name().to_string(),
            names: names.clone(),
            ids: (0..TERRAINS.len() as u8).collect(),
            mean_power_w: power,
            effort,
            rolling_resistance: TERRAINS.iter().map(|t| t.rolling_resistance).collect(),
            sinkage_m: TERRAINS.iter().map(|t| t.sinkage_m).collect(),
            slip: TERRAINS.iter().map(|t| t.slip).collect(),
            roughness_rms_m: TERRAINS.iter().map(|t| t.roughness_rms_m).collect(),
        },
    )?;
    let mut goal_poses = Vec::new();
    for (s, g) in &sw.mission.goals {
        for p in [s, g] {
            goal_poses.push(pose(
                [p[0], p[1], world.solid_height(p[0], p[1])],
                [0.0, 0.0, 0.0, 1.0],
            ));
        }
    }
    o.put(
        c_goals,
        t0,
        &m::PoseArray {
            header: header(t0, "world"),
            poses: goal_poses,
        },
    )?;

    // Robot, sensors, controller.
    let (sx, sy) = (sw.mission.start[0], sw.mission.start[1]);
    let mut sim = match cfg.robot {
        Robot::Spot => Sim::Spot(Box::new(Spot::new(sx, sy, sw.mission.start_yaw, &world))),
        Robot::Husky => Sim::Husky(Box::new(Husky::new(sx, sy, sw.mission.start_yaw, &world))),
    };
    let mut ctrl = Controller::new(&sw.mission, nominal_speed(cfg.robot), 0.8);
    let mut imu = Imu::new(&mut sens_rng);
    let mut odo = Odometer::new(sim.body(), &mut sens_rng);
    let gamma = Gamma::new();
    let (mut rgb, mut label, mut cloud) = (Vec::new(), Vec::new(), Vec::new());
    let joint_names: Vec<String> = match cfg.robot {
        Robot::Spot => legged::JOINTS.iter().map(|s| s.to_string()).collect(),
        Robot::Husky => wheeled::WHEELS.iter().map(|s| s.to_string()).collect(),
    };
    let extra_names: Vec<String> = match cfg.robot {
        Robot::Spot => legged::FEET
            .iter()
            .flat_map(|f| legged::FOOT_FIELDS.iter().map(move |q| format!("{f}_{q}")))
            .collect(),
        Robot::Husky => wheeled::STATUS.iter().map(|s| s.to_string()).collect(),
    };
    let fields = ["x", "y", "z", "intensity"]
        .iter()
        .enumerate()
        .map(|(i, n)| m::PointField {
            name: n.to_string(),
            offset: 4 * i as u32,
            datatype: 7,
            count: 1,
        })
        .collect::<Vec<_>>();
    let (mut jp, mut jv, mut je) = (vec![0.0; 12], vec![0.0; 12], vec![0.0; 12]);
    let mut fp = vec![0.0; 64];
    let mut cur_sum = [0.0f64; 5];
    let mut cur_n = 0u32;
    let mut power_sum = vec![0.0f64; TERRAINS.len()];
    let mut power_n = vec![0u64; TERRAINS.len()];
    let mut visit_order: Vec<String> = Vec::new();
    let mut cmd = Command::default();

    let ticks = (cfg.seconds / PHYSICS_DT).round() as u64;
    let cam_period = ((1.0 / cfg.camera_hz) / PHYSICS_DT).round().max(1.0) as u64;
    let lidar_period = ((1.0 / cfg.lidar.hz) / PHYSICS_DT).round().max(1.0) as u64;
    let progress_every = (ticks / 100).max(1);
    progress(0.0);
    for k in 0..=ticks {
        let t_s = k as f64 * PHYSICS_DT;
        let t_ns = t0 + (k * 2_500_000);
        if k > 0 {
            sim.step(cmd, &world, &mut phys_rng);
            let b = *sim.body();
            imu.accumulate(&b, PHYSICS_DT);
            odo.step(&b, PHYSICS_DT, &mut sens_rng);
            let id = world.terrain_at(b.x, b.y) as usize;
            if id < TERRAINS.len() {
                power_sum[id] += sim.power();
                power_n[id] += 1;
            }
            if let Sim::Husky(h) = &sim {
                let v = [
                    h.current[0],
                    h.current[1],
                    h.battery_v,
                    h.driver_v[0],
                    h.driver_v[1],
                ];
                for (a, x) in cur_sum.iter_mut().zip(v) {
                    *a += x;
                }
                cur_n += 1;
            }
        }
        let b = *sim.body();
        // 10 Hz: controller, cmd_vel, ground-truth pose and terrain.
        if k % 40 == 0 {
            cmd = ctrl.command(t_s, b.x, b.y, b.yaw);
            o.put(
                c_cmd,
                t_ns,
                &m::Twist {
                    linear: [cmd.v, cmd.vy, 0.0].into(),
                    angular: [0.0, 0.0, cmd.w].into(),
                },
            )?;
            o.put(
                c_pose,
                t_ns,
                &m::PoseStamped {
                    header: header(t_ns, "world"),
                    pose: pose([b.x, b.y, b.z], b.quaternion()),
                },
            )?;
            let id = world.terrain_at(b.x, b.y);
            o.put(c_tid, t_ns, &m::UInt8 { data: id })?;
            if (id as usize) < TERRAINS.len() {
                let name = TERRAINS[id as usize].name;
                if !visit_order.iter().any(|n| n == name) {
                    visit_order.push(name.to_string());
                }
            }
        }
        // 100 Hz IMU.
        if k % 4 == 0 && k > 0 {
            let s = imu.sample(&b, &mut sens_rng);
            o.put(
                c_imu,
                t_ns,
                &m::Imu {
                    header: header(t_ns, "base_link"),
                    orientation: s.orientation.into(),
                    orientation_covariance: diag9(1e-4),
                    angular_velocity: s.gyro.into(),
                    angular_velocity_covariance: diag9(1e-5),
                    linear_acceleration: s.accel.into(),
                    linear_acceleration_covariance: diag9(1e-3),
                },
            )?;
        }
        // 50 Hz joints, feet, odometry, tf.
        if k % 8 == 0 {
            use super::robot::gauss;
            let g = &mut sens_rng;
            match &sim {
                Sim::Spot(s) => {
                    for j in 0..12 {
                        jp[j] = s.q[j] + 0.0005 * gauss(g);
                        jv[j] = s.qd[j] + 0.01 * gauss(g);
                        je[j] = s.tau[j] * (1.0 + 0.03 * gauss(g)) + 0.3 * gauss(g);
                    }
                    for f in 0..4 {
                        let vals = s.feet[f].values(s.contact[f]);
                        for (q, v) in vals.iter().enumerate() {
                            // contact stays exact; everything else carries estimator noise
                            let noisy = if q == 3 { *v } else { v + 0.002 * gauss(g) };
                            fp[16 * f + q] = noisy;
                        }
                    }
                    o.put(
                        c_joints,
                        t_ns,
                        &m::JointState {
                            header: header(t_ns, "base_link"),
                            name: &joint_names,
                            position: &jp,
                            velocity: &jv,
                            effort: &je,
                        },
                    )?;
                    o.put(
                        c_extra,
                        t_ns,
                        &m::JointState {
                            header: header(t_ns, "base_link"),
                            name: &extra_names,
                            position: &fp,
                            velocity: &[],
                            effort: &[],
                        },
                    )?;
                }
                Sim::Husky(h) => {
                    for j in 0..4 {
                        jp[j] = h.wheel_pos[j];
                        jv[j] = h.wheel_vel[j] + 0.01 * gauss(g);
                        je[j] = h.wheel_tau[j] * (1.0 + 0.03 * gauss(g)) + 0.1 * gauss(g);
                    }
                    o.put(
                        c_joints,
                        t_ns,
                        &m::JointState {
                            header: header(t_ns, "base_link"),
                            name: &joint_names,
                            position: &jp[..4],
                            velocity: &jv[..4],
                            effort: &je[..4],
                        },
                    )?;
                }
            }
            let od = odo.sample();
            o.put(
                c_odom,
                t_ns,
                &m::Odometry {
                    header: header(t_ns, "odom"),
                    child_frame_id: "base_link".to_string(),
                    pose: m::PoseWithCovariance {
                        pose: pose(od.position, od.orientation),
                        covariance: diag36(1e-3),
                    },
                    twist: m::TwistWithCovariance {
                        twist: m::Twist {
                            linear: od.linear.into(),
                            angular: od.angular.into(),
                        },
                        covariance: diag36(1e-4),
                    },
                },
            )?;
            o.put(
                c_tf,
                t_ns,
                &m::TfMessage {
                    transforms: vec![tf(t_ns, "odom", "base_link", od.position, od.orientation)],
                },
            )?;
        }
        // 1 Hz Husky motor driver status (mean currents over the last second).
        if let Sim::Husky(h) = &sim {
            if k % 400 == 0 && k > 0 {
                let n = cur_n.max(1) as f64;
                let g = &mut sens_rng;
                let mut st = [0.0f64; 7];
                for (j, a) in cur_sum.iter().enumerate() {
                    st[j] = a / n + 0.02 * super::robot::gauss(g);
                }
                st[5] = h.motor_temp[0] + 0.1 * super::robot::gauss(g);
                st[6] = h.motor_temp[1] + 0.1 * super::robot::gauss(g);
                o.put(
                    c_extra,
                    t_ns,
                    &m::JointState {
                        header: header(t_ns, "base_link"),
                        name: &extra_names,
                        position: &st,
                        velocity: &[],
                        effort: &[],
                    },
                )?;
                cur_sum = [0.0; 5];
                cur_n = 0;
            }
        }
        // Camera + label.
        if k % cam_period == 0 {
            let (cp, r_wo) = camera::camera_pose(&cam, [b.x, b.y, b.z], b.roll, b.pitch, b.yaw);
            camera::render(&world, &cam, cp, &r_wo, &gamma, &mut rgb, &mut label);
            let (wpx, hpx) = (cam.width, cam.height);
            o.put(
                c_image,
                t_ns,
                &m::Image {
                    header: header(t_ns, "camera"),
                    height: hpx,
                    width: wpx,
                    encoding: "rgb8".into(),
                    is_bigendian: 0,
                    step: 3 * wpx,
                    data: m::Bytes(&rgb),
                },
            )?;
            let kk = cam.k();
            o.put(
                c_info,
                t_ns,
                &m::CameraInfo {
                    header: header(t_ns, "camera"),
                    height: hpx,
                    width: wpx,
                    distortion_model: "plumb_bob".into(),
                    d: vec![0.0; 5],
                    k: kk,
                    r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    p: [
                        kk[0], 0.0, kk[2], 0.0, 0.0, kk[4], kk[5], 0.0, 0.0, 0.0, 1.0, 0.0,
                    ],
                    binning_x: 0,
                    binning_y: 0,
                    roi: m::RegionOfInterest {
                        x_offset: 0,
                        y_offset: 0,
                        height: 0,
                        width: 0,
                        do_rectify: false,
                    },
                },
            )?;
            o.put(
                c_label,
                t_ns,
                &m::Image {
                    header: header(t_ns, "camera"),
                    height: hpx,
                    width: wpx,
                    encoding: "mono8".into(),
                    is_bigendian: 0,
                    step: wpx,
                    data: m::Bytes(&label),
                },
            )?;
        }
        // LiDAR.
        if k % lidar_period == 0 {
            let n = lidar.scan(
                &world,
                [b.x, b.y, b.z],
                [b.roll, b.pitch, b.yaw],
                &mut sens_rng,
                &mut cloud,
            );
            o.put(
                c_lidar,
                t_ns,
                &m::PointCloud2 {
                    header: header(t_ns, "lidar"),
                    height: 1,
                    width: n,
                    fields: &fields,
                    is_bigendian: false,
                    point_step: 16,
                    row_step: 16 * n,
                    data: m::Bytes(&cloud),
                    is_dense: true,
                },
            )?;
        }
        if k % progress_every == 0 {
            progress(k as f64 / ticks.max(1) as f64);
        }
    }
    o.w.finish().map_err(|e| SimError::Mcap {
        path: out.to_path_buf(),
        source: e,
    })?;
    drop(o.w);
    progress(1.0);
    let bytes = std::fs::metadata(out)
        .map_err(|e| SimError::io(out, e))?
        .len();
    let messages = o.channels.iter().map(|c| c.3).sum();
    let measured_power_w = (0..TERRAINS.len())
        .filter(|&i| power_n[i] > 0)
        .map(|i| {
            (
                TERRAINS[i].name.to_string(),
                power_sum[i] / power_n[i] as f64,
            )
        })
        .collect();
    Ok(SimSummary {
        out: out.to_path_buf(),
        messages,
        bytes,
        seconds: cfg.seconds,
        topics: o.channels.iter().map(|c| (c.1.clone(), c.3)).collect(),
        visit_order,
        measured_power_w,
    })
}
