//! The simulated camera's exposure: metered auto-exposure and white balance give a terrain
//! the same colour under another run's sun, sky and tint; a fixed exposure does not.

use cotrate_sim::camera::{self, camera_spec, Exposure, Gamma, Response};
use cotrate_sim::record::build_world;
use cotrate_sim::world::Lighting;
use cotrate_sim::{Robot, Scenario, SimConfig};

/// Mean RGB over the pixels labelled `id` of one frame.
fn mean_of(rgb: &[u8], label: &[u8], id: u8) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut n = 0.0;
    for (px, &l) in rgb.chunks_exact(3).zip(label) {
        if l == id {
            for k in 0..3 {
                s[k] += f64::from(px[k]);
            }
            n += 1.0;
        }
    }
    assert!(n > 100.0, "too few pixels of terrain {id}: {n}");
    s.map(|v| v / n)
}

#[test]
fn sim_metered_exposure_keeps_a_terrains_colour_across_lightings() {
    let cfg = SimConfig {
        robot: Robot::Spot,
        scenario: Scenario::Continual,
        seconds: 30.0,
        seed: 7,
        camera_size: (96, 72),
        ..SimConfig::default()
    };
    let (sw, world) = build_world(&cfg);
    let cam = camera_spec(cfg.robot, cfg.camera_size);
    let gamma = Gamma::new();
    let leg = &sw.mission.legs[0];
    let (a, b) = (leg.waypoints[0], leg.waypoints[1 % leg.waypoints.len()]);
    let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
    let z = world.solid_height(a[0], a[1]) + 0.5;
    let pose = camera::world_from_camera(&cam, [a[0], a[1], z], 0.0, 0.0, yaw);
    let terrain = world.terrain_at(a[0], a[1]);

    // A low clear sun with a cool tint against a high sun through thin cloud, warm.
    let clear = Lighting {
        sun_dir: [0.9, 0.0, 0.42],
        sun: 1.1,
        ambient: 0.35,
        tint: [0.93, 1.0, 1.07],
        sky: [0.55, 0.68, 0.90],
    };
    let hazy = Lighting {
        sun_dir: [0.5, 0.3, 0.81],
        sun: 0.7,
        ambient: 0.55,
        tint: [1.07, 1.0, 0.93],
        sky: [0.65, 0.74, 0.88],
    };
    let frame = |lighting: Lighting, exposure: Exposure| {
        let mut w = world.clone();
        w.lighting = lighting;
        let (mut rgb, mut label) = (Vec::new(), Vec::new());
        let response = Response {
            exposure,
            gamma: &gamma,
        };
        camera::render(&w, &cam, &pose, response, &mut rgb, &mut label);
        mean_of(&rgb, &label, terrain)
    };
    for (exposure, within) in [(Exposure::Metered, true), (Exposure::Fixed, false)] {
        let (p, q) = (frame(clear, exposure), frame(hazy, exposure));
        let worst = (0..3)
            .map(|k| (p[k] / q[k] - 1.0).abs())
            .fold(0.0f64, f64::max);
        if within {
            assert!(worst < 0.03, "{exposure:?}: {p:?} against {q:?}");
        } else {
            assert!(worst > 0.08, "{exposure:?}: {p:?} against {q:?}");
        }
    }
}

#[test]
fn sim_exposure_parses_its_two_names_and_refuses_others() {
    assert_eq!("metered".parse::<Exposure>().unwrap(), Exposure::Metered);
    assert_eq!("fixed".parse::<Exposure>().unwrap(), Exposure::Fixed);
    assert!("auto".parse::<Exposure>().is_err());
    assert_eq!(SimConfig::default().exposure, Exposure::Metered);
}
