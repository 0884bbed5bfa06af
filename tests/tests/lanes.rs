//! The lanes keep replay deterministic: a simulated Spot drive with camera, LiDAR, poses and a
//! goal, run with every lane on its own thread, with every lane stepped on the caller's
//! thread, with the lanes stepped by the host's own tasks, with both trainers slowed on
//! purpose, and with a spinning thread on every core,
//! gives one digest and the same scores; and the digest covers what each lane makes (the
//! traversability maps of the perception lane, the map and path of the map lane).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use cotrate_adapters::profile::load_profile;
use cotrate_core::profile::Profile;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::lane::LaneMode;
use cotrate_runtime::replay::{run_log, RunOptions, RunReport};
use cotrate_runtime::trainer::TrainerOptions;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

fn tiny_model() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/tiny_dinov3.onnx")
}

/// A 50 s Spot E2 drive: a 64 x 48 camera at 4 Hz, the LiDAR, odometry.
fn spot_log(dir: &Path) -> PathBuf {
    let out = dir.join("spot_e2.mcap");
    let cfg = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::E2,
        seconds: 50.0,
        seed: 3,
        camera_hz: 4.0,
        camera_size: (64, 48),
        ..SimConfig::default()
    };
    simulate(&cfg, &out, &mut |_| {}).unwrap();
    out
}

/// Shortened for a debug build: base training on the first 20 s, online jobs every 10 s,
/// keyframes every 0.25 s.
fn short_profile() -> Profile {
    let mut p = load_profile("spot-sim").unwrap();
    p.window.rows = 100;
    p.window.stride = 25;
    p.trailing_min_s = 1.0;
    p.vae.base_epochs = 3;
    p.schedule.base_train_s = 20.0;
    p.schedule.reference_end_s = 18.0;
    p.schedule.online_period_s = 10.0;
    p.vision.keyframe_spacing_s = 0.25;
    p.vision.keyframe_capacity = 64;
    p
}

fn run(log: &Path, lanes: LaneMode, slow_ms: u64) -> RunReport {
    let opts = RunOptions {
        exec: ExecutiveConfig {
            vision_model: Some(tiny_model()),
            lanes,
            trainer: TrainerOptions {
                artificial_delay: Duration::from_millis(slow_ms),
                ..TrainerOptions::default()
            },
            ..ExecutiveConfig::default()
        },
        goal: Some([20.0, 15.0]),
        ..RunOptions::default()
    };
    run_log(&short_profile(), log, &opts, &mut |_| {}).unwrap()
}

/// Busy threads on every core while `f` runs.
fn under_load<R>(f: impl FnOnce() -> R) -> R {
    let stop = Arc::new(AtomicBool::new(false));
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    let spinners: Vec<_> = (0..cores)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let r = f();
    stop.store(true, Ordering::Relaxed);
    for s in spinners {
        s.join().unwrap();
    }
    r
}

#[test]
fn one_digest_whatever_the_lanes_threads_and_load() {
    let dir = tempfile::tempdir().unwrap();
    let log = spot_log(dir.path());
    let threads = run(&log, LaneMode::Threads, 0);
    let c = threads.counters;
    let map = threads.map.expect("spot-sim has a [lidar]");
    // Every lane did its work, so the digest covers it.
    assert!(c.windows_scored > 50, "{c:?}");
    assert!(c.frames_read > 100 && c.head_adoptions >= 1, "{c:?}");
    assert!(map.clouds_fused > 100 && map.plans >= 10, "{map:?}");
    assert!(
        map.points_with_traversability > 0,
        "the map lane fused the perception lane's maps: {map:?}"
    );
    for lane in ["proprio", "perception", "map"] {
        let r = &threads.lanes[lane];
        assert!(r.cycles > 0, "{lane}: {r:?}");
        assert_eq!(
            r.skipped, 0,
            "deterministic mode skips nothing: {lane} {r:?}"
        );
    }
    assert_eq!(threads.lanes["perception"].thread, "cotrate-perception");
    for g in ["proprio", "vision", "lidar", "planning"] {
        let t = &threads.timing[g];
        assert!(t.cycles > 0 && t.late_max_us >= t.late_p50_us, "{g}: {t:?}");
    }

    let single = run(&log, LaneMode::Single, 0);
    assert_eq!(single.lanes["perception"].thread, "caller");
    // The replay as a host whose own tasks step the lanes.
    let external = run(&log, LaneMode::External, 0);
    assert_eq!(external.lanes["map"].thread, "host");
    let slow = run(&log, LaneMode::Threads, 40);
    let loaded = under_load(|| run(&log, LaneMode::Threads, 0));
    for (name, r) in [
        ("single", &single),
        ("external", &external),
        ("slow", &slow),
        ("loaded", &loaded),
    ] {
        assert_eq!(r.digest, threads.digest, "{name}");
        assert_eq!(r.scores, threads.scores, "{name}");
        assert_eq!(r.counters, threads.counters, "{name}");
        assert_eq!(r.map, threads.map, "{name}");
    }
}
