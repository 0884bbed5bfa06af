//! The simulation loop: builds the scenario's world, runs the robot's physics at 400 Hz and
//! writes every sensor and ground-truth topic to one MCAP file through the adapters'
//! `Ros2McapWriter` (rosbag2 style: `pkg/msg/Type` schemas with full `ros2msg` text, CDR
//! payloads, zstd chunks, the `rosbag2` metadata record). Output is a pure function of the
//! [`SimConfig`] and the output file's name (which the rosbag2 metadata lists): log times
//! start at a fixed epoch, the writer is deterministic, so the same config gives a
//! byte-identical file. Memory stays bounded: message structs and their buffers are reused
//! and the writer holds one chunk at a time.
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

use std::path::Path;

use cotrate_adapters::mcap_writer::{Ros2McapWriter, WriterOptions};
use cotrate_adapters::ros2_msgs::{
    CameraInfo, Header, Image, Imu as ImuMsg, JointState, Odometry, PointCloud2, PointField,
    PoseStamped, PoseWithCovariance, RegionOfInterest, TfMessage, Time, Twist, TwistWithCovariance,
    UInt8,
};
use cotrate_core::camera::CameraSpec;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::camera::{self, camera_spec, Gamma};
use super::effort::nominal_speed;
use super::legged::{self, Spot};
use super::lidar::LidarModel;
use super::robot::{gauss, Body, Command, Controller, PHYSICS_DT};
use super::scenario::{self, ScenarioWorld};
use super::sensors::{Imu, Odometer};
use super::terrain::TERRAINS;
use super::topics::{pose, transform, write_static, Channels};
use super::wheeled::{self, Husky};
use super::world::World;
use super::{Robot, SimConfig, SimError, SimSummary};

/// Log time of t = 0 (2025-06-15T15:06:40Z), fixed so that logs are reproducible.
pub const EPOCH_NS: u64 = 1_750_000_000_000_000_000;
/// Grid resolution of the world (m).
pub const WORLD_RES: f64 = 0.1;
/// Uncompressed bytes per MCAP chunk.
const CHUNK_BYTES: u64 = 2 * 1024 * 1024;

/// Build the scenario and its world exactly as [`simulate`] does.
pub fn build_world(cfg: &SimConfig) -> (ScenarioWorld, World) {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x57_0E1D);
    let sw = scenario::build(cfg.scenario, cfg.seconds, &mut rng);
    let world = World::build(&sw.layout, WORLD_RES, &mut rng);
    (sw, world)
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

fn diag9(v: f64) -> [f64; 9] {
    [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]
}

fn diag36(v: f64) -> [f64; 36] {
    let mut c = [0.0; 36];
    for i in 0..6 {
        c[i * 7] = v;
    }
    c
}

/// The reused message structs of the loop (headers carry their frame; stamps are set per
/// message).
struct Msgs {
    imu: ImuMsg,
    joints: JointState,
    extra: JointState,
    odom: Odometry,
    tf: TfMessage,
    pose: PoseStamped,
    rgb: Image,
    label: Image,
    info: CameraInfo,
    cloud: PointCloud2,
}

impl Msgs {
    fn new(robot: Robot, cam: &CameraSpec) -> Msgs {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let (joint_names, extra_names): (Vec<String>, Vec<String>) = match robot {
            Robot::Spot => (
                names(&legged::JOINTS),
                legged::FEET
                    .iter()
                    .flat_map(|f| legged::FOOT_FIELDS.iter().map(move |q| format!("{f}_{q}")))
                    .collect(),
            ),
            Robot::Husky => (names(&wheeled::WHEELS), names(&wheeled::STATUS)),
        };
        let n = joint_names.len();
        let extra_n = extra_names.len();
        let image = |encoding: &str, step: u32| Image {
            header: Header::new(0, &cam.frame),
            height: cam.height,
            width: cam.width,
            encoding: encoding.into(),
            is_bigendian: 0,
            step,
            data: Vec::new(),
        };
        let (fx, fy, cx, cy) = (cam.fx, cam.fy, cam.cx, cam.cy);
        Msgs {
            imu: ImuMsg {
                header: Header::new(0, "base_link"),
                orientation_covariance: diag9(1e-4),
                angular_velocity_covariance: diag9(1e-5),
                linear_acceleration_covariance: diag9(1e-3),
                ..ImuMsg::default()
            },
            joints: JointState {
                header: Header::new(0, "base_link"),
                name: joint_names,
                position: vec![0.0; n],
                velocity: vec![0.0; n],
                effort: vec![0.0; n],
            },
            extra: JointState {
                header: Header::new(0, "base_link"),
                name: extra_names,
                position: vec![0.0; extra_n],
                ..JointState::default()
            },
            odom: Odometry {
                header: Header::new(0, "odom"),
                child_frame_id: "base_link".into(),
                pose: PoseWithCovariance {
                    covariance: diag36(1e-3),
                    ..PoseWithCovariance::default()
                },
                twist: TwistWithCovariance {
                    covariance: diag36(1e-4),
                    ..TwistWithCovariance::default()
                },
            },
            tf: TfMessage {
                transforms: vec![transform(
                    0,
                    "odom",
                    "base_link",
                    [0.0; 3],
                    [0.0, 0.0, 0.0, 1.0],
                )],
            },
            pose: PoseStamped {
                header: Header::new(0, "world"),
                ..PoseStamped::default()
            },
            rgb: image("rgb8", 3 * cam.width),
            label: image("mono8", cam.width),
            info: CameraInfo {
                header: Header::new(0, &cam.frame),
                height: cam.height,
                width: cam.width,
                distortion_model: "plumb_bob".into(),
                d: vec![0.0; 5],
                k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
                r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
                binning_x: 0,
                binning_y: 0,
                roi: RegionOfInterest::default(),
            },
            cloud: PointCloud2 {
                header: Header::new(0, "lidar"),
                height: 1,
                fields: PointField::xyzi_f32(),
                is_bigendian: false,
                point_step: 16,
                is_dense: true,
                ..PointCloud2::default()
            },
        }
    }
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
    let opts = WriterOptions {
        chunk_size: CHUNK_BYTES,
        zstd: true,
    };
    let mut w = Ros2McapWriter::create_with(out, &opts)?;
    let cam = camera_spec(cfg.robot, cfg.camera_size);
    let lidar = LidarModel::new(cfg.lidar, lidar_mount(cfg.robot));
    let ch = Channels::add(&mut w, cfg.robot, &cam)?;
    let t0 = EPOCH_NS;
    write_static(&mut w, &ch, cfg, &sw, &world, (&cam, &lidar), t0)?;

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
    let mut m = Msgs::new(cfg.robot, &cam);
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
        let stamp = Time::from_ns(t_ns);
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
            let twist = Twist {
                linear: [cmd.v, cmd.vy, 0.0].into(),
                angular: [0.0, 0.0, cmd.w].into(),
            };
            w.write_message(ch.cmd, t_ns, &twist)?;
            m.pose.header.stamp = stamp;
            m.pose.pose = pose([b.x, b.y, b.z], b.quaternion());
            w.write_message(ch.pose, t_ns, &m.pose)?;
            let id = world.terrain_at(b.x, b.y);
            w.write_message(ch.terrain_id, t_ns, &UInt8 { data: id })?;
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
            m.imu.header.stamp = stamp;
            m.imu.orientation = s.orientation.into();
            m.imu.angular_velocity = s.gyro.into();
            m.imu.linear_acceleration = s.accel.into();
            w.write_message(ch.imu, t_ns, &m.imu)?;
        }
        // 50 Hz joints, feet, odometry, tf.
        if k % 8 == 0 {
            let g = &mut sens_rng;
            let j = &mut m.joints;
            j.header.stamp = stamp;
            match &sim {
                Sim::Spot(s) => {
                    for i in 0..12 {
                        j.position[i] = s.q[i] + 0.0005 * gauss(g);
                        j.velocity[i] = s.qd[i] + 0.01 * gauss(g);
                        j.effort[i] = s.tau[i] * (1.0 + 0.03 * gauss(g)) + 0.3 * gauss(g);
                    }
                    for f in 0..4 {
                        let vals = s.feet[f].values(s.contact[f]);
                        for (q, v) in vals.iter().enumerate() {
                            // contact stays exact; everything else carries estimator noise
                            let noisy = if q == 3 { *v } else { v + 0.002 * gauss(g) };
                            m.extra.position[16 * f + q] = noisy;
                        }
                    }
                    w.write_message(ch.joints, t_ns, &*j)?;
                    m.extra.header.stamp = stamp;
                    w.write_message(ch.extra, t_ns, &m.extra)?;
                }
                Sim::Husky(h) => {
                    for i in 0..4 {
                        j.position[i] = h.wheel_pos[i];
                        j.velocity[i] = h.wheel_vel[i] + 0.01 * gauss(g);
                        j.effort[i] = h.wheel_tau[i] * (1.0 + 0.03 * gauss(g)) + 0.1 * gauss(g);
                    }
                    w.write_message(ch.joints, t_ns, &*j)?;
                }
            }
            let od = odo.sample();
            m.odom.header.stamp = stamp;
            m.odom.pose.pose = pose(od.position, od.orientation);
            m.odom.twist.twist = Twist {
                linear: od.linear.into(),
                angular: od.angular.into(),
            };
            w.write_message(ch.odom, t_ns, &m.odom)?;
            let tf = &mut m.tf.transforms[0];
            tf.header.stamp = stamp;
            tf.transform.translation = od.position.into();
            tf.transform.rotation = od.orientation.into();
            w.write_message(ch.tf, t_ns, &m.tf)?;
        }
        // 1 Hz Husky motor driver status (mean currents over the last second).
        if let Sim::Husky(h) = &sim {
            if k % 400 == 0 && k > 0 {
                let n = cur_n.max(1) as f64;
                let g = &mut sens_rng;
                let st = &mut m.extra.position;
                for (j, a) in cur_sum.iter().enumerate() {
                    st[j] = a / n + 0.02 * gauss(g);
                }
                st[5] = h.motor_temp[0] + 0.1 * gauss(g);
                st[6] = h.motor_temp[1] + 0.1 * gauss(g);
                m.extra.header.stamp = stamp;
                w.write_message(ch.extra, t_ns, &m.extra)?;
                cur_sum = [0.0; 5];
                cur_n = 0;
            }
        }
        // Camera + label.
        if k % cam_period == 0 {
            let at = camera::world_from_camera(&cam, [b.x, b.y, b.z], b.roll, b.pitch, b.yaw);
            camera::render(
                &world,
                &cam,
                &at,
                camera::Response {
                    exposure: cfg.exposure,
                    gamma: &gamma,
                },
                &mut m.rgb.data,
                &mut m.label.data,
            );
            m.rgb.header.stamp = stamp;
            m.info.header.stamp = stamp;
            m.label.header.stamp = stamp;
            w.write_message(ch.image, t_ns, &m.rgb)?;
            w.write_message(ch.info, t_ns, &m.info)?;
            w.write_message(ch.label, t_ns, &m.label)?;
        }
        // LiDAR.
        if k % lidar_period == 0 {
            let c = &mut m.cloud;
            let n = lidar.scan(
                &world,
                [b.x, b.y, b.z],
                [b.roll, b.pitch, b.yaw],
                &mut sens_rng,
                &mut c.data,
            );
            c.header.stamp = stamp;
            c.width = n;
            c.row_step = 16 * n;
            w.write_message(ch.lidar, t_ns, &*c)?;
        }
        if k % progress_every == 0 {
            progress(k as f64 / ticks.max(1) as f64);
        }
    }
    let topics: Vec<(String, u64)> = ch
        .order
        .iter()
        .map(|(id, topic)| (topic.clone(), w.message_count(*id).unwrap_or(0)))
        .collect();
    w.finish()?;
    progress(1.0);
    let bytes = std::fs::metadata(out)
        .map_err(|e| SimError::io(out, e))?
        .len();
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
        messages: topics.iter().map(|t| t.1).sum(),
        bytes,
        seconds: cfg.seconds,
        topics,
        visit_order,
        measured_power_w,
    })
}
