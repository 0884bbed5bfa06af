//! The sync stage and the three baseline sources on real robot data: BorealTC Husky runs
//! (`../shared/data/borealtc`, CC0) and WVN's golden commanded/measured twists
//! (`../shared/data/wvn_twist`, MIT).

mod common;

use common::{borealtc_streams, husky_borealtc, wvn_streams, wvn_twist};
use cotrate_core::baselines::{TorqueSource, TractionParams, TractionSource, VibrationSource};
use cotrate_core::metrics::mean_std;
use cotrate_core::profile::Profile;
use cotrate_core::score::CostCalibration;
use cotrate_core::source::ScoreSource;
use cotrate_core::sync::sync_streams;

fn costs(source: &mut dyn ScoreSource, profile: &Profile, terrain: &str, run: &str) -> Vec<f32> {
    let synced = sync_streams(profile, &borealtc_streams(terrain, run)).unwrap();
    let (rows, times, valid) = (synced.rows, synced.times, synced.valid);
    // BorealTC runs have no gaps; only where the IMU outlasts the motor log by more than the
    // hold limit are the last rows invalid.
    let n_valid = valid.iter().take_while(|&&v| v).count();
    assert!(
        valid[n_valid..].iter().all(|&v| !v) && valid.len() - n_valid < 200,
        "{terrain}/{run}"
    );
    source.reset();
    rows.chunks(profile.s())
        .zip(&times)
        .take(n_valid)
        .filter_map(|(row, &t)| source.push_row(t, row))
        .collect()
}

#[test]
fn borealtc_run_synchronises_without_drops_or_gaps() {
    let profile = husky_borealtc();
    let streams = borealtc_streams("ASPHALT", "00");
    let synced = sync_streams(&profile, &streams).unwrap();
    let (rows, times, valid, drops) = (synced.rows, synced.times, synced.valid, synced.drops);
    assert_eq!(drops.total(), 0);
    assert!(
        sync_streams(&profile, &streams[..3]).is_err(),
        "one stream per channel"
    );
    let s = profile.s();
    // IMU at 100 Hz from 0.00 to 51.85 s; pro every 1/6.5 s up to 51.846 s (the last row).
    assert_eq!(times.len(), 5185);
    assert_eq!(rows.len(), times.len() * s);
    assert!(valid.iter().all(|&v| v));
    for (k, t) in times.iter().enumerate() {
        assert!((t - k as f64 * 0.01).abs() < 1e-9);
    }
    // IMU columns are copied (grid = IMU stamps); pro columns interpolate their samples.
    let az = profile.channel_index("az").unwrap();
    let cur_l = profile.channel_index("curL").unwrap();
    for k in [0usize, 17, 2500, 5184] {
        assert_eq!(rows[k * s + az], streams[az][k].1);
        let t = times[k];
        let pro = &streams[cur_l];
        let j = pro.iter().rposition(|p| p.0 <= t + 1e-9).unwrap();
        let want = match pro.get(j + 1) {
            Some(b) => pro[j].1 + ((t - pro[j].0) / (b.0 - pro[j].0)) as f32 * (b.1 - pro[j].1),
            None => pro[j].1,
        };
        assert!((rows[k * s + cur_l] - want).abs() < 1e-4, "k={k}");
    }
}

#[test]
fn torque_cost_tracks_the_effort_reference() {
    let profile = husky_borealtc();
    let mut torque = TorqueSource::new(&profile).unwrap();
    let mut per_terrain = Vec::new();
    for (terrain, run) in [("ASPHALT", "03"), ("SANDY_LOAM", "03"), ("SNOW", "02")] {
        let c = costs(&mut torque, &profile, terrain, run);
        let (names, rows) = common::read_csv(&format!(
            "{}/borealtc/{terrain}/pro_{run}.csv",
            common::DATA
        ));
        assert_eq!(names[1..3], ["curL", "curR"]);
        let effort = rows
            .iter()
            .map(|r| (r[1].abs() + r[2].abs()) / 2.0)
            .sum::<f64>()
            / rows.len() as f64;
        let (mean, _) = mean_std(&c);
        eprintln!(
            "torque {terrain}/{run}: {} costs, mean {mean:.3} A, effort {effort:.3} A",
            c.len()
        );
        assert!(c.iter().all(|&x| x.is_finite() && x >= 0.0));
        // 50-row strides of the 100 Hz grid: one cost per 0.5 s.
        assert!((c.len() as f64 - rows.len() as f64 / 6.5 * 2.0).abs() <= 2.0);
        assert!(
            (f64::from(mean) - effort).abs() < 0.05 * effort,
            "{terrain}: {mean} vs {effort}"
        );
        per_terrain.push(mean);
    }
    assert!(per_terrain[1] > 2.0 * per_terrain[0] && per_terrain[2] > 2.0 * per_terrain[0]);
}

#[test]
fn vibration_cost_on_borealtc_runs() {
    let profile = husky_borealtc();
    let mut vib = VibrationSource::new(&profile).unwrap();
    assert_eq!(vib.window_len(), 1024);
    let reference = costs(&mut vib, &profile, "ASPHALT", "01");
    let rows = 25616; // 0.00 ..= 256.15 s
    assert_eq!(reference.len(), (rows - 1024) / 50 + 1);
    assert!(reference.iter().all(|&c| c.is_finite() && c > 0.0));
    let cal = CostCalibration::fit(&reference).unwrap();
    let (m_ref, s_ref) = mean_std(&reference);
    eprintln!("vibration ASPHALT/01: mean {m_ref:.4} std {s_ref:.4} (m/s^2)^2, {cal:?}");
    for (terrain, run) in [
        ("FLOORING", "00"),
        ("SANDY_LOAM", "03"),
        ("SNOW", "06"),
        ("ICE", "00"),
    ] {
        let c = costs(&mut vib, &profile, terrain, run);
        let (m, s) = mean_std(&c);
        let scores: Vec<f32> = c.iter().map(|&x| cal.score(x)).collect();
        let (ms, _) = mean_std(&scores);
        eprintln!("vibration {terrain}/{run}: mean {m:.4} std {s:.4}, score {ms:.3}");
        assert!(c.iter().all(|&x| x.is_finite() && x > 0.0));
        assert!(scores.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
    // Runs shorter than 10.24 s give no vibration cost at all.
    assert!(costs(&mut vib, &profile, "ASPHALT", "02").is_empty());
}

#[test]
fn skid_yaw_traction_on_borealtc_runs() {
    let profile = husky_borealtc();
    let mut traction = TractionSource::new(&profile).unwrap();
    for (terrain, run) in [
        ("ASPHALT", "01"),
        ("FLOORING", "00"),
        ("SANDY_LOAM", "03"),
        ("SNOW", "06"),
        ("ICE", "00"),
    ] {
        let c = costs(&mut traction, &profile, terrain, run);
        let (m, s) = mean_std(&c);
        eprintln!(
            "traction {terrain}/{run}: {} costs, mean {m:.4} std {s:.4}",
            c.len()
        );
        assert!(!c.is_empty() && c.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
}

/// Rows of the WVN golden input on the 100 Hz grid.
fn wvn_rows() -> (Profile, Vec<f32>, Vec<f64>) {
    let profile = wvn_twist();
    let synced = sync_streams(&profile, &wvn_streams()).unwrap();
    let (rows, times, valid, drops) = (synced.rows, synced.times, synced.valid, synced.drops);
    assert!(
        valid.iter().all(|&v| v),
        "no gap beyond 0.5 s in the golden input"
    );
    eprintln!("wvn: {} rows, drops {drops:?}", times.len());
    (profile, rows, times)
}

fn traversability(
    traction: &mut TractionSource,
    profile: &Profile,
    rows: &[f32],
    times: &[f64],
) -> Vec<(f64, f32)> {
    rows.chunks(profile.s())
        .zip(times)
        .map(|(row, &t)| {
            traction.push_row(t, row);
            (t, traction.traversability())
        })
        .collect()
}

fn phase_mean(trav: &[(f64, f32)], t0: f64, t1: f64) -> f32 {
    let xs: Vec<f32> = trav
        .iter()
        .filter(|(t, _)| *t >= t0 && *t < t1)
        .map(|p| p.1)
        .collect();
    assert!(xs.len() > 50);
    mean_std(&xs).0
}

#[test]
fn wvn_golden_twist_traction_follows_the_tracking_phases() {
    let (profile, rows, times) = wvn_rows();
    assert!(times.len() > 4500, "46 s at 100 Hz");
    let mut traction = TractionSource::new(&profile).unwrap();
    let trav = traversability(&mut traction, &profile, &rows, &times);
    let phases = [
        ("standing", 0.0, 1.8),
        ("walking, ~0.25 m/s error", 3.5, 8.5),
        ("stuck, ~0.85 m/s error", 20.0, 26.0),
        ("stuck again", 29.5, 35.0),
        ("standing", 38.0, 42.5),
    ];
    let means: Vec<f32> = phases
        .iter()
        .map(|&(_, a, b)| phase_mean(&trav, a, b))
        .collect();
    for ((name, a, b), m) in phases.iter().zip(&means) {
        eprintln!("wvn traction {name} [{a}, {b}) s: mean traversability {m:.3}");
    }
    assert!(
        means[0] > 0.95 && means[4] > 0.95,
        "standing is fully traversable"
    );
    assert!(
        means[1] > 0.6 && means[1] < means[0],
        "tracking with some error"
    );
    assert!(
        means[2] < 0.15 && means[3] < 0.15,
        "the robot does not follow the command"
    );
    // The emitted cost (every stride rows) is 1 - traversability averaged over the stride.
    traction.reset();
    let costs: Vec<f32> = rows
        .chunks(profile.s())
        .zip(&times)
        .filter_map(|(row, &t)| traction.push_row(t, row))
        .collect();
    assert_eq!(costs.len(), times.len() / profile.window.stride);
    let early = mean_std(&costs[..15]).0;
    let stuck = mean_std(&costs[200..260]).0;
    assert!(early < 0.05 && stuck > 0.85, "{early} {stuck}");
}

#[test]
fn wvn_kalman_filter_rejects_spikes() {
    let (profile, mut rows, times) = wvn_rows();
    let s = profile.s();
    let cur_vx = profile.channel_index("cur_vx").unwrap();
    // Two rows of a +5 m/s measurement glitch while the robot stands still (t = 1.00 s).
    let k0 = times.iter().position(|&t| t >= 1.0).unwrap();
    for k in k0..k0 + 2 {
        rows[k * s + cur_vx] = 5.0;
    }
    let window = |trav: &[(f64, f32)]| {
        trav.iter()
            .filter(|(t, _)| (1.0..1.5).contains(t))
            .map(|p| p.1)
            .fold(1.0f32, f32::min)
    };
    let mut huber = TractionSource::new(&profile).unwrap();
    let with = window(&traversability(&mut huber, &profile, &rows, &times));
    let no_rejection = TractionParams {
        huber_delta: f64::INFINITY,
        ..TractionParams::default()
    };
    let mut plain = TractionSource::with_params(&profile, no_rejection).unwrap();
    let without = window(&traversability(&mut plain, &profile, &rows, &times));
    eprintln!("spike: min traversability with Huber {with:.3}, without {without:.3}");
    assert!(
        with > 0.7,
        "Huber keeps the standing robot traversable: {with}"
    );
    assert!(
        without < 0.1,
        "a plain Kalman filter follows the glitch: {without}"
    );
}
