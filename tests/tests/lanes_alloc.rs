//! Zero allocations per cycle in every lane after warm-up, the hand-overs included: a
//! simulated Spot drive with camera, LiDAR, poses and a goal, lanes on their threads.
//!
//! A counting global allocator files every allocation under the lane of the thread making it
//! ([`cotrate_runtime::lane::current_lane`]): the caller's thread (the proprioceptive lane)
//! is counted while it is inside the executive (`advance_to`, `push_*`), the perception and
//! map lanes' threads whenever the measured stretch is on. The backbone's own allocations
//! inside tract ([`cotrate_runtime::lane::in_backbone`]) are counted apart: bounded per
//! inference, never on the proprioceptive lane. The driver's log reading and decoding are
//! outside the executive and not counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use cotrate_adapters::bulk_reader::{self, BulkKind, BulkReader};
use cotrate_adapters::cdr;
use cotrate_adapters::image_decode::{decode_compressed, decode_image, Rgb8Frame};
use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::ros2_msgs::sensor_msgs::{CompressedImage, Image};
use cotrate_adapters::ros2_msgs::{PointCloud2, Ros2Message};
use cotrate_runtime::executive::{Executive, ExecutiveConfig, Sample};
use cotrate_runtime::lane::{current_lane, in_backbone, LaneId};
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

struct Counting;

/// Allocations by the caller's thread inside the executive, the perception lane outside the
/// backbone, the map lane, and the backbone.
static ALLOCS: [AtomicU64; 4] = [const { AtomicU64::new(0) }; 4];
static LANES_ARMED: AtomicBool = AtomicBool::new(false);
thread_local! {
    static CALLER_ARMED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    let slot = match current_lane() {
        _ if in_backbone() => 3,
        Some(LaneId::Perception) if LANES_ARMED.load(Ordering::Relaxed) => 1,
        Some(LaneId::Map) if LANES_ARMED.load(Ordering::Relaxed) => 2,
        None if CALLER_ARMED.try_with(Cell::get).unwrap_or(false) => 0,
        _ => return,
    };
    if slot == 3 && !LANES_ARMED.load(Ordering::Relaxed) {
        return;
    }
    ALLOCS[slot].fetch_add(1, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn caller_armed<R>(on: bool, f: impl FnOnce() -> R) -> R {
    CALLER_ARMED.with(|a| a.set(on));
    let r = f();
    CALLER_ARMED.with(|a| a.set(false));
    r
}

fn tiny_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/tiny_dinov3.onnx")
}

/// Decodes a camera message into `frame` (the driver's work, not counted); its stamp in ns.
fn decode_frame(kind: BulkKind, payload: &[u8], frame: &mut Rgb8Frame) -> u64 {
    let header = if kind == BulkKind::CompressedImage {
        let msg: CompressedImage = cdr::decode(payload, "sensor_msgs/msg/CompressedImage").unwrap();
        decode_compressed(&msg, frame).unwrap();
        msg.header
    } else {
        let msg: Image = cdr::decode(payload, "sensor_msgs/msg/Image").unwrap();
        decode_image(&msg, frame).unwrap();
        msg.header
    };
    u64::try_from(header.stamp.sec).unwrap() * 1_000_000_000 + u64::from(header.stamp.nanosec)
}

#[test]
fn every_lane_allocates_nothing_per_cycle_after_warmup() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("spot.mcap");
    let cfg = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::E2,
        seconds: 60.0,
        seed: 5,
        camera_hz: 4.0,
        camera_size: (64, 48),
        ..SimConfig::default()
    };
    simulate(&cfg, &log, &mut |_| {}).unwrap();
    let mut profile = load_profile("spot-sim").unwrap();
    profile.window.rows = 100;
    profile.window.stride = 25;
    profile.trailing_min_s = 1.0;
    profile.vae.base_epochs = 3;
    profile.schedule.base_train_s = 15.0;
    profile.schedule.reference_end_s = 14.0;
    profile.schedule.online_period_s = 5.0;
    profile.vision.keyframe_spacing_s = 0.25;
    profile.vision.keyframe_capacity = 64;
    let mut exec = Executive::new(
        &profile,
        ExecutiveConfig {
            vision_model: Some(tiny_model()),
            ..ExecutiveConfig::default()
        },
    )
    .unwrap();
    exec.set_goal(Some([20.0, 15.0])).unwrap();

    let mut reader = McapLog::open(&log, &profile).unwrap();
    let mut bulk = BulkReader::open(&log, &bulk_reader::bulk_topics(&profile)).unwrap();
    let mut frame = Rgb8Frame::default();
    let mut pending: Option<(u64, BulkKind, Vec<u8>)> = None;
    let mut values = Vec::with_capacity(64);
    let mut t_first = None;
    // Warm-up: base training, the first VAE and head hand-overs, the first plans.
    let warmup_s = 30.0;
    let mut armed = false;
    let mut at_arm = None;
    let mut measured_cycles = 0u64;
    while let Some((log_ns, t_ns)) = reader.next_stamped(&mut values) {
        let t = t_ns as f64 * 1e-9;
        let t0 = *t_first.get_or_insert(t);
        if !armed && t - t0 > warmup_s {
            exec.sync_lanes().unwrap();
            at_arm = Some((exec.counters(), exec.vision_counters().unwrap()));
            LANES_ARMED.store(true, Ordering::SeqCst);
            armed = true;
        }
        // Bulk messages logged up to this one: decoded by the driver (not counted), handed
        // to the executive (counted).
        loop {
            if pending.is_none() {
                pending = bulk
                    .next()
                    .unwrap()
                    .map(|m| (m.log_time_ns, m.kind, m.payload.to_vec()));
            }
            let Some((bt, kind, payload)) = pending.take_if(|p| p.0 <= log_ns) else {
                break;
            };
            match kind {
                BulkKind::Odometry => {
                    let (t, pose) = bulk_reader::decode_odometry_pose(&payload, bt).unwrap();
                    caller_armed(armed, || exec.push_pose(t, &pose).unwrap());
                }
                BulkKind::PointCloud => {
                    let cloud = PointCloud2::decode(&payload).unwrap();
                    let t = bulk_reader::stamp_s(&cloud.header, bt);
                    caller_armed(armed, || exec.push_cloud(t, cloud).unwrap());
                }
                BulkKind::Image | BulkKind::CompressedImage => {
                    let stamp = decode_frame(kind, &payload, &mut frame);
                    caller_armed(armed, || {
                        let f = &frame;
                        exec.push_image(stamp.max(bt), "camera", f.width, f.height, &f.rgb)
                            .unwrap()
                    });
                }
                _ => {}
            }
        }
        let before = exec.cycle_index();
        caller_armed(armed, || {
            exec.advance_to(t).unwrap();
            for &(channel, value) in &values {
                exec.push_sample(Sample { channel, t, value });
            }
        });
        if armed {
            measured_cycles += exec.cycle_index() - before;
        }
        exec.drain_outputs(|_, _| {});
    }
    exec.sync_lanes().unwrap();
    LANES_ARMED.store(false, Ordering::SeqCst);
    let (c0, v0) = at_arm.expect("the log is longer than the warm-up");
    let (c, v) = (exec.counters(), exec.vision_counters().unwrap());
    let map = exec.map().unwrap().unwrap().counters();
    // The measured stretch holds every kind of work and hand-over.
    assert!(measured_cycles > 2000, "{measured_cycles} cycles");
    assert!(
        c.weight_adoptions > c0.weight_adoptions,
        "VAE hand-over: {c:?}"
    );
    assert!(
        v.head_adoptions > v0.head_adoptions,
        "head hand-over: {v:?}"
    );
    assert!(v.maps > v0.maps + 50 && v.keyframes > v0.keyframes, "{v:?}");
    assert!(map.plans >= 20 && map.clouds_fused > 200, "{map:?}");
    let n: Vec<u64> = ALLOCS.iter().map(|a| a.load(Ordering::Relaxed)).collect();
    let frames = v.maps - v0.maps;
    eprintln!(
        "allocations: proprio {} perception {} map {} backbone {} ({:.1} per inference, {frames} inferences)",
        n[0],
        n[1],
        n[2],
        n[3],
        n[3] as f64 / frames as f64
    );
    assert_eq!(n[0], 0, "proprioceptive lane (the caller's thread)");
    assert_eq!(n[1], 0, "perception lane outside the backbone");
    assert_eq!(n[2], 0, "map lane");
    assert!(
        n[3] <= frames * 2000,
        "the backbone's allocations stay bounded per inference: {} for {frames}",
        n[3]
    );
}
