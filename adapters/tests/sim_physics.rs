//! The simulated log goes through the project's own MCAP reader with the `spot-sim` and
//! `husky-sim` profiles (every profile channel present), and terrain reaches the
//! proprioceptive channels through physics: effort and vibration differ between terrains.

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::sim::effort::effort_table;
use cotrate_adapters::sim::terrain::id_of;
use cotrate_adapters::sim::{simulate, Robot, Scenario, SimConfig};

fn profile_path(name: &str) -> String {
    format!("{}/../profiles/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn sim_logs_read_back_with_every_profile_channel() {
    let dir = tempfile::tempdir().unwrap();
    for (robot, profile) in [(Robot::Spot, "spot-sim"), (Robot::Husky, "husky-sim")] {
        let cfg = SimConfig {
            robot,
            scenario: Scenario::E3,
            seconds: 3.0,
            seed: 3,
            camera_size: (48, 32),
            ..SimConfig::default()
        };
        let path = dir.path().join(format!("{profile}.mcap"));
        simulate(&cfg, &path, &mut |_| {}).unwrap();
        let p = load_profile(&profile_path(profile)).unwrap();
        let log = McapLog::open(&path, &p).unwrap();
        let mut seen = vec![0usize; p.s()];
        for (_, values) in log.messages() {
            for (ch, v) in values {
                assert!(v.is_finite());
                seen[*ch as usize] += 1;
            }
        }
        for (i, n) in seen.iter().enumerate() {
            // 1 Hz status channels appear at least twice in 3 s, the rest far more often.
            assert!(
                *n >= 2,
                "{profile}: channel {} never read",
                p.channels[i].name
            );
        }
    }
}

#[test]
fn effort_follows_resistance_for_both_robots() {
    let sand = id_of("sand").unwrap() as usize;
    let asphalt = id_of("asphalt").unwrap() as usize;
    let tall = id_of("tall_grass").unwrap() as usize;
    let cobble = id_of("cobblestone").unwrap() as usize;
    for robot in [Robot::Spot, Robot::Husky] {
        let (power, effort) = effort_table(robot);
        let min = power.iter().cloned().fold(f64::MAX, f64::min);
        // Asphalt (the reference) is the easiest terrain or within 5 % of it; the soft and
        // vegetated terrains cost far more; paved cobblestone stays cheap.
        assert!(power[asphalt] <= 1.05 * min, "{robot:?} {power:?}");
        assert!(power[cobble] < power[tall], "{robot:?} {power:?}");
        assert!(
            power[tall] > 1.3 * power[asphalt] && power[sand] > 1.3 * power[asphalt],
            "{robot:?} {power:?}"
        );
        assert!((effort.iter().cloned().fold(0.0, f64::max) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn a_ten_minute_continual_log_gives_every_terrain_its_block() {
    // 600 s: 300 s of asphalt, then 10 blocks of 30 s. The robot leaves each field's loop
    // early enough to reach the crossing by the block's deadline, so transits do not eat
    // the later blocks (they used to leave the last terrain ~3 s).
    use cotrate_adapters::labelled_log::read_labelled_log;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("continual.mcap");
    let cfg = SimConfig::proprio_only(Robot::Husky, Scenario::Continual, 600.0, 5, 0.1);
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    let log = read_labelled_log(&path, &load_profile("husky-sim").unwrap()).unwrap();
    assert_eq!(log.visit_order.len(), 11, "{:?}", log.visit_order);
    assert_eq!(log.runs.len(), 11, "one contiguous block per terrain");
    let imu = 0; // first profile channel: /imu/data at 100 Hz
    let span = |k: usize| {
        let s = &log.runs[k].streams[imu];
        s.last().unwrap().0 - s[0].0
    };
    assert!((span(0) - 300.0).abs() < 10.0, "reference {:.1} s", span(0));
    for k in 1..11 {
        let d = span(k);
        assert!(
            (18.0..45.0).contains(&d),
            "{}: block of {d:.1} s, nominal 30 s",
            log.runs[k].terrain
        );
    }
}

#[test]
fn sim_profiles_carry_the_simulators_camera_and_lidar_geometry() {
    use cotrate_adapters::sim::record::{camera_model, lidar_mount};
    for (robot, name) in [(Robot::Spot, "spot-sim"), (Robot::Husky, "husky-sim")] {
        let profile = load_profile(name).unwrap();
        let cam = profile.camera.as_ref().expect("camera in the sim profile");
        let lidar = profile.lidar.as_ref().expect("lidar in the sim profile");
        assert_eq!(cam.image_topic, "/camera/image_raw");
        assert_eq!(lidar.topic, "/lidar/points");
        assert_eq!(lidar.translation, lidar_mount(robot));
        // Sizes of the profile's 4:3 aspect (the simulator keeps square pixels and the 90 deg
        // horizontal field of view, so another aspect is a crop, not a resize).
        for size in [(320, 240), (640, 480), (160, 120)] {
            let sim = camera_model(robot, size);
            let spec = cam.scaled_to(size.0, size.1);
            for (a, b) in [
                (spec.fx, sim.fx),
                (spec.fy, sim.fy),
                (spec.cx, sim.cx),
                (spec.cy, sim.cy),
            ] {
                assert!((a - b).abs() < 1e-9, "{name} {size:?}: {a} vs {b}");
            }
            assert_eq!(spec.translation, sim.mount);
            let q = sim.base_from_optical_quat();
            let dot: f64 = q.iter().zip(&spec.rotation).map(|(a, b)| a * b).sum();
            assert!((dot.abs() - 1.0).abs() < 1e-9, "{name}: rotation {q:?}");
            // Ground points ahead: the profile's pinhole projection is the simulator's.
            let r = sim.base_from_optical();
            for (x, y) in [(1.5, 0.0), (2.0, 0.4), (3.0, -0.8), (6.0, 1.0)] {
                let d = [x - sim.mount[0], y - sim.mount[1], -0.3 - sim.mount[2]];
                // optical = R^T d (R's columns are the optical axes in base_link).
                let c: Vec<f64> = (0..3)
                    .map(|j| r[0][j] * d[0] + r[1][j] * d[1] + r[2][j] * d[2])
                    .collect();
                let want = [sim.fx * c[0] / c[2] + sim.cx, sim.fy * c[1] / c[2] + sim.cy];
                let got = spec.project_base([x, y, -0.3]);
                match got {
                    Some([u, v]) => assert!(
                        (u - want[0]).abs() < 1e-6 && (v - want[1]).abs() < 1e-6,
                        "{name} ({x}, {y}): {u}, {v} vs {want:?}"
                    ),
                    None => assert!(
                        !(0.0..f64::from(size.0)).contains(&want[0])
                            || !(0.0..f64::from(size.1)).contains(&want[1]),
                        "{name} ({x}, {y}): in view at {want:?} but not projected"
                    ),
                }
            }
        }
    }
}
