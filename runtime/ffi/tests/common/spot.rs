//! A simulated Spot drive as the inputs a firmware host receives, in the order `cotrate run`
//! feeds them (bulk messages logged up to a scalar message first, then the scalar message),
//! and the documented binary dump `examples/host_full.c` reads (C cannot read MCAP).
//!
//! Dump format, little-endian, after the 8-byte magic `CTRDUMP1`, one record per input:
//!
//! | tag | payload |
//! |-----|---------|
//! | `G` | f64 x, f64 y: the goal (`odom`) |
//! | `S` | i64 stamp_ns, u32 n, n x (u32 channel, f64 value): a scalar message |
//! | `P` | i64 stamp_ns, 3 f64 position, 4 f64 quaternion x y z w: an odometry pose |
//! | `I` | i64 stamp_ns, u32 width, u32 height, u32 stride, u32 encoding, u64 len, len bytes |
//! | `C` | i64 stamp_ns, u64 count, count x 3 f32 x y z: a LiDAR cloud |
//! | `E` | none: end of input |

#![allow(dead_code)] // each test binary uses a part

use std::io::Write;
use std::path::{Path, PathBuf};

use cotrate_adapters::bulk_reader::{bulk_topics, decode_goal_pose, BulkKind, BulkReader};
use cotrate_adapters::cdr;
use cotrate_adapters::image_decode::{decode_compressed, decode_image, Rgb8Frame};
use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::point_cloud::PointCloudView;
use cotrate_adapters::ros2_msgs::sensor_msgs::{CompressedImage, Image};
use cotrate_adapters::ros2_msgs::{Header, Odometry, PointCloud2, Ros2Message};
use cotrate_core::profile::Profile;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

/// A goal the last plans of a drive reach: where the robot was `before_end_s` before the
/// end of `log` (mapped ground, inside the map window at the end).
pub fn goal_behind_the_end(profile: &Profile, log: &Path, before_end_s: f64) -> [f64; 2] {
    let topic = profile.pose.as_ref().unwrap().topic.clone();
    let mut reader = BulkReader::open(log, &[(topic, BulkKind::Odometry)]).unwrap();
    let mut track = Vec::new();
    while let Some(m) = reader.next().unwrap() {
        let o = Odometry::decode(m.payload).unwrap();
        let p = o.pose.pose.position;
        track.push((
            header_ns(&o.header, m.log_time_ns) as f64 * 1e-9,
            [p.x, p.y],
        ));
    }
    let end = track.last().unwrap().0;
    track
        .iter()
        .rev()
        .find(|(t, _)| *t <= end - before_end_s)
        .unwrap()
        .1
}

/// The tiny backbone the vision tests use.
pub fn tiny_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/tiny_dinov3.onnx")
}

/// A Spot E2 drive of `seconds` with a `camera` (width, height) at 2 Hz and the default
/// LiDAR (16 x 180 at 10 Hz).
pub fn spot_log(dir: &Path, seconds: f64, camera: (u32, u32)) -> PathBuf {
    let path = dir.join("spot.mcap");
    let cfg = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::E2,
        seconds,
        seed: 0,
        camera_hz: 2.0,
        camera_size: camera,
        ..SimConfig::default()
    };
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    path
}

/// `profiles/spot-sim.toml` with base training after `base_train_s` (the reference up to
/// 5 s before it, online jobs every 20 s, 3 base epochs), written to `dir`; the profile and
/// its path (the C API opens profiles by path).
pub fn spot_profile(dir: &Path, base_train_s: f64) -> (Profile, PathBuf) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../profiles/spot-sim.toml");
    let text = std::fs::read_to_string(root).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let replaced = match line.split(" = ").next() {
            Some("base_train_s") => format!("base_train_s = {base_train_s:.1}"),
            Some("reference_end_s") => format!("reference_end_s = {:.1}", base_train_s - 5.0),
            Some("online_period_s") => "online_period_s = 20.0".to_string(),
            _ if line == "[vae]" => "[vae]\nbase_epochs = 3".to_string(),
            _ => line.to_string(),
        };
        out.push_str(&replaced);
        out.push('\n');
    }
    let path = dir.join("spot-short.toml");
    std::fs::write(&path, out).unwrap();
    let profile = cotrate_adapters::profile::load_profile(path.to_str().unwrap()).unwrap();
    assert_eq!(profile.schedule.base_train_s, base_train_s);
    (profile, path)
}

/// One input of a host.
#[derive(Debug, Clone)]
pub enum Input {
    Goal([f64; 2]),
    Scalars {
        t_ns: i64,
        samples: Vec<(u16, f32)>,
    },
    Pose {
        t_ns: i64,
        position: [f64; 3],
        xyzw: [f64; 4],
    },
    /// rgb8, rows packed.
    Image {
        t_ns: i64,
        width: u32,
        height: u32,
        rgb: Vec<u8>,
    },
    Cloud {
        t_ns: i64,
        xyz: Vec<[f32; 3]>,
    },
    End,
}

/// Header stamp in ns, the log time when it is zero (as `cotrate run` reads it).
fn header_ns(h: &Header, log_ns: u64) -> i64 {
    let ns = u64::try_from(h.stamp.sec).unwrap_or(0) * 1_000_000_000 + u64::from(h.stamp.nanosec);
    (if ns == 0 { log_ns } else { ns }) as i64
}

/// Every input of `log` in the order `cotrate_runtime::replay::run_log` feeds them, the goal
/// first, to `f`.
pub fn for_each_input(profile: &Profile, log: &Path, goal: [f64; 2], f: &mut dyn FnMut(Input)) {
    f(Input::Goal(goal));
    let mut scalars = McapLog::open(log, profile).unwrap();
    let mut bulk = BulkReader::open(log, &bulk_topics(profile)).unwrap();
    let mut pending: Option<(u64, BulkKind, Vec<u8>)> = None;
    let mut frame = Rgb8Frame::default();
    let mut values = Vec::new();
    let mut bulk_until = |log_ns: u64, f: &mut dyn FnMut(Input)| loop {
        if pending.is_none() {
            pending = bulk
                .next()
                .unwrap()
                .map(|m| (m.log_time_ns, m.kind, m.payload.to_vec()));
        }
        let Some((t, kind, payload)) = pending.take_if(|(t, ..)| *t <= log_ns) else {
            return;
        };
        if let Some(input) = bulk_input(kind, t, &payload, &mut frame) {
            f(input);
        }
    };
    while let Some((log_ns, t_ns)) = scalars.next_stamped(&mut values) {
        bulk_until(log_ns, f);
        f(Input::Scalars {
            t_ns: t_ns as i64,
            samples: values.clone(),
        });
    }
    bulk_until(u64::MAX, f);
    f(Input::End);
}

fn bulk_input(kind: BulkKind, log_ns: u64, payload: &[u8], frame: &mut Rgb8Frame) -> Option<Input> {
    Some(match kind {
        BulkKind::Odometry => {
            let m = Odometry::decode(payload).unwrap();
            let (p, q) = (m.pose.pose.position, m.pose.pose.orientation);
            Input::Pose {
                t_ns: header_ns(&m.header, log_ns),
                position: [p.x, p.y, p.z],
                xyzw: [q.x, q.y, q.z, q.w],
            }
        }
        BulkKind::PointCloud => {
            let cloud = PointCloud2::decode(payload).unwrap();
            let view = PointCloudView::new(&cloud).unwrap();
            let xyz = (0..view.len())
                .map(|i| view.point(i).unwrap().map(|v| v as f32))
                .collect();
            Input::Cloud {
                t_ns: header_ns(&cloud.header, log_ns),
                xyz,
            }
        }
        BulkKind::Image => {
            let m = cdr::decode::<Image>(payload, "sensor_msgs/msg/Image").unwrap();
            decode_image(&m, frame).unwrap();
            image_input(&m.header, log_ns, frame)
        }
        BulkKind::CompressedImage => {
            let m =
                cdr::decode::<CompressedImage>(payload, "sensor_msgs/msg/CompressedImage").unwrap();
            decode_compressed(&m, frame).unwrap();
            image_input(&m.header, log_ns, frame)
        }
        BulkKind::GoalPose => {
            let (_, [x, y]) = decode_goal_pose(payload, log_ns).unwrap();
            Input::Goal([x, y])
        }
        BulkKind::CameraInfo => return None,
    })
}

fn image_input(h: &Header, log_ns: u64, frame: &Rgb8Frame) -> Input {
    Input::Image {
        t_ns: header_ns(h, log_ns),
        width: frame.width as u32,
        height: frame.height as u32,
        rgb: frame.rgb.clone(),
    }
}

/// Writes inputs as the dump `examples/host_full.c` reads (see the module docs).
pub struct Dump<W: Write>(pub W);

impl<W: Write> Dump<W> {
    pub fn start(mut w: W) -> Self {
        w.write_all(b"CTRDUMP1").unwrap();
        Dump(w)
    }

    pub fn write(&mut self, input: &Input) {
        let w = &mut self.0;
        let mut put = |b: &[u8]| w.write_all(b).unwrap();
        match input {
            Input::Goal([x, y]) => {
                put(b"G");
                put(&x.to_le_bytes());
                put(&y.to_le_bytes());
            }
            Input::Scalars { t_ns, samples } => {
                put(b"S");
                put(&t_ns.to_le_bytes());
                put(&(samples.len() as u32).to_le_bytes());
                for &(ch, v) in samples {
                    put(&u32::from(ch).to_le_bytes());
                    put(&f64::from(v).to_le_bytes());
                }
            }
            Input::Pose {
                t_ns,
                position,
                xyzw,
            } => {
                put(b"P");
                put(&t_ns.to_le_bytes());
                for v in position.iter().chain(xyzw) {
                    put(&v.to_le_bytes());
                }
            }
            Input::Image {
                t_ns,
                width,
                height,
                rgb,
            } => {
                put(b"I");
                put(&t_ns.to_le_bytes());
                for v in [
                    *width,
                    *height,
                    3 * width,
                    cotrate_ffi::COTRATE_ENCODING_RGB8,
                ] {
                    put(&v.to_le_bytes());
                }
                put(&(rgb.len() as u64).to_le_bytes());
                put(rgb);
            }
            Input::Cloud { t_ns, xyz } => {
                put(b"C");
                put(&t_ns.to_le_bytes());
                put(&(xyz.len() as u64).to_le_bytes());
                for v in xyz.iter().flatten() {
                    put(&v.to_le_bytes());
                }
            }
            Input::End => put(b"E"),
        }
    }
}
