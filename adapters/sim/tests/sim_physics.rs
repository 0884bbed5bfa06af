//! The simulated log goes through the project's own MCAP reader with the `spot-sim` and
//! `husky-sim` profiles (every profile channel present), and terrain reaches the
//! proprioceptive channels through physics: effort and vibration differ between terrains.

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_sim::effort::effort_table;
use cotrate_sim::terrain::id_of;
use cotrate_sim::{simulate, Robot, Scenario, SimConfig};

fn profile_path(name: &str) -> String {
    format!("{}/../../profiles/{name}.toml", env!("CARGO_MANIFEST_DIR"))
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
    use cotrate_sim::camera::{camera_spec, pixel_ray};
    use cotrate_sim::record::lidar_mount;
    for (robot, name) in [(Robot::Spot, "spot-sim"), (Robot::Husky, "husky-sim")] {
        let profile = load_profile(name).unwrap();
        let cam = profile.camera.as_ref().expect("camera in the sim profile");
        let lidar = profile.lidar.as_ref().expect("lidar in the sim profile");
        assert_eq!(lidar.topic, "/lidar/points");
        assert_eq!(lidar.translation, lidar_mount(robot));
        // Sizes of the profile's 4:3 aspect (the simulator keeps square pixels and the 90 deg
        // horizontal field of view, so another aspect is a crop, not a resize).
        for size in [(320, 240), (640, 480), (160, 120)] {
            let sim = camera_spec(robot, size);
            let spec = cam.scaled_to(size.0, size.1);
            assert_eq!(
                (&spec.image_topic, &spec.info_topic, &spec.frame),
                (&sim.image_topic, &sim.info_topic, &sim.frame)
            );
            for (a, b) in [
                (spec.fx, sim.fx),
                (spec.fy, sim.fy),
                (spec.cx, sim.cx),
                (spec.cy, sim.cy),
            ] {
                assert!((a - b).abs() < 1e-9, "{name} {size:?}: {a} vs {b}");
            }
            assert_eq!(spec.translation, sim.translation);
            let dot: f64 = sim
                .rotation
                .iter()
                .zip(&spec.rotation)
                .map(|(a, b)| a * b)
                .sum();
            assert!(
                (dot.abs() - 1.0).abs() < 1e-9,
                "{name}: rotation {:?}",
                sim.rotation
            );
            // The renderer's ray through a pixel centre meets the ground 0.3 m below
            // base_link; the profile's projection of that point is the same pixel centre.
            let base_from_optical = sim.base_from_camera();
            let (w, h) = (size.0 as usize, size.1 as usize);
            let mut checked = 0;
            for (u, v) in [
                (w / 2, h - 1),
                (w / 4, 3 * h / 4),
                (w - 3, h - 5),
                (10, h / 2 + 8),
            ] {
                let dir = base_from_optical.rotation * pixel_ray(&sim, u, v);
                let origin = base_from_optical.translation.vector;
                if dir.z >= -1e-6 {
                    continue;
                }
                let t = (-0.3 - origin.z) / dir.z;
                let p = origin + t * dir;
                let [pu, pv] = spec
                    .project_base([p.x, p.y, p.z])
                    .unwrap_or_else(|| panic!("{name} {size:?}: pixel ({u}, {v}) not projected"));
                assert!(
                    (pu - (u as f64 + 0.5)).abs() < 1e-6 && (pv - (v as f64 + 0.5)).abs() < 1e-6,
                    "{name} {size:?}: pixel ({u}, {v}) comes back at ({pu}, {pv})"
                );
                checked += 1;
            }
            assert!(
                checked >= 3,
                "{name} {size:?}: only {checked} rays hit the ground"
            );
        }
    }
}
