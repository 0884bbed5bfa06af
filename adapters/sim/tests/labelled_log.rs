//! Labelled logs (`/gt/terrain_id` + `/gt/effort_table` ground truth): the in-memory reader
//! matches the file reader, and truncated or corrupted logs give an error or the intact
//! prefix, never a panic.

mod common;

use cotrate_adapters::labelled_log::{labelled_log_from_bytes, read_labelled_log, LabelledLog};
use cotrate_adapters::profile::load_profile;
use cotrate_sim::Robot;

fn same_runs(a: &LabelledLog, b: &LabelledLog) {
    assert_eq!(a.visit_order, b.visit_order);
    assert_eq!(a.effort, b.effort);
    assert_eq!(a.robot, b.robot);
    assert_eq!(a.runs.len(), b.runs.len());
    for (x, y) in a.runs.iter().zip(&b.runs) {
        assert_eq!((&x.terrain, &x.run), (&y.terrain, &y.run));
        assert_eq!(x.streams, y.streams);
    }
}

#[test]
fn bytes_and_file_readers_agree() {
    for (robot, profile) in [(Robot::Husky, "husky-sim"), (Robot::Spot, "spot-sim")] {
        let profile = load_profile(profile).unwrap();
        let bytes = common::small_labelled_log(robot, 12.0);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("small.mcap");
        std::fs::write(&path, &bytes).unwrap();
        let from_file = read_labelled_log(&path, &profile).unwrap();
        let from_bytes = labelled_log_from_bytes(&bytes, &profile).unwrap();
        same_runs(&from_file, &from_bytes);
        assert_eq!(from_file.visit_order, ["asphalt"]);
        assert_eq!(from_file.effort.len(), 11);
        let imu = &from_file.runs[0].streams[0];
        assert!(imu.len() > 1000, "{} IMU samples in 12 s", imu.len());
    }
}

#[test]
fn truncated_and_corrupted_labelled_logs_never_panic() {
    let profile = load_profile("husky-sim").unwrap();
    let bytes = common::small_labelled_log(Robot::Husky, 12.0);
    let full = labelled_log_from_bytes(&bytes, &profile).unwrap();
    let (mut ok, mut err) = (0, 0);
    for k in 1..60 {
        let cut = bytes.len() * k / 60;
        match labelled_log_from_bytes(&bytes[..cut], &profile) {
            Ok(part) => {
                ok += 1;
                // What a cut log yields is the start of what the whole log yields.
                assert!(part.runs.len() <= full.runs.len());
                for (p, f) in part.runs.iter().zip(&full.runs) {
                    assert_eq!(p.terrain, f.terrain);
                    for (ps, fs) in p.streams.iter().zip(&f.streams) {
                        assert!(
                            ps.len() <= fs.len() && fs[..ps.len()] == ps[..],
                            "cut {cut}"
                        );
                    }
                }
            }
            Err(e) => {
                err += 1;
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
    }
    // The ground truth is written first, so most cuts keep a usable prefix.
    assert!(ok > 0 && ok + err == 59, "ok {ok}, err {err}");
    let mut corrupt = bytes.clone();
    for k in 0..200 {
        let i = (k * 7919 + 13) % corrupt.len();
        corrupt[i] ^= 0x5a;
        let _ = labelled_log_from_bytes(&corrupt, &profile);
    }
}

/// The `labelled_log` fuzz seed (`fuzz/corpus/labelled_log/husky_1s.mcap`): 1 s of simulated
/// Husky, profile topics + ground truth only. Run on purpose:
/// `COTRATE_FUZZ_SEEDS=fuzz/corpus cargo test -p cotrate-sim --test labelled_log -- --ignored`.
#[test]
#[ignore = "writes a fuzz seed; run on purpose"]
fn write_labelled_log_fuzz_seed() {
    let root = std::env::var("COTRATE_FUZZ_SEEDS").expect("set COTRATE_FUZZ_SEEDS");
    let dir = std::path::Path::new(&root).join("labelled_log");
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = common::small_labelled_log(Robot::Husky, 1.0);
    let profile = load_profile("husky-sim").unwrap();
    assert!(labelled_log_from_bytes(&bytes, &profile).is_ok());
    std::fs::write(dir.join("husky_1s.mcap"), bytes).unwrap();
}
