//! BorealTC CSV runs: the real directory reads completely; bad rows are counted drops; a
//! missing file or column is a typed error naming file and channel.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use cotrate_adapters::csv_runs::{parse_csv_streams, read_csv_runs};
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::AdapterError;

#[test]
fn real_borealtc_dir_reads_every_run() {
    let profile = load_profile("husky-borealtc").unwrap();
    let runs = read_csv_runs(&common::borealtc(), &profile).unwrap();
    let mut per_terrain: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for r in &runs {
        per_terrain.entry(&r.terrain).or_default().push(&r.run);
    }
    let counts: Vec<(&str, usize)> = per_terrain.iter().map(|(t, r)| (*t, r.len())).collect();
    assert_eq!(
        counts,
        [
            ("ASPHALT", 4),
            ("FLOORING", 4),
            ("ICE", 6),
            ("SANDY_LOAM", 7),
            ("SNOW", 13)
        ]
    );
    assert_eq!(per_terrain["ICE"], ["00", "02", "03", "04", "05", "06"]);
    assert_eq!(per_terrain["SNOW"].last(), Some(&"12"));

    let az = profile.channel_index("az").unwrap();
    let cur_l = profile.channel_index("curL").unwrap();
    for r in &runs {
        assert_eq!(r.streams.len(), 10);
        assert_eq!(r.dropped, 0, "{} {}", r.terrain, r.run);
        for s in &r.streams {
            assert!(s.len() > 10, "{} {}", r.terrain, r.run);
            assert!(
                s.windows(2).all(|w| w[1].0 > w[0].0),
                "time strictly increasing"
            );
        }
        // IMU at 100 Hz, proprioception ~6.5 Hz, both spanning the run.
        let imu_n = r.streams[az].len() as f64;
        let pro_n = r.streams[cur_l].len() as f64;
        assert!(
            (imu_n / pro_n - 100.0 / 6.5).abs() < 3.0,
            "{} {}: {imu_n} vs {pro_n}",
            r.terrain,
            r.run
        );
        let mean_az: f64 = r.streams[az]
            .iter()
            .map(|&(_, v)| f64::from(v))
            .sum::<f64>()
            / imu_n;
        assert!(
            (8.5..11.0).contains(&mean_az),
            "{} {} az {mean_az}",
            r.terrain,
            r.run
        );
    }
    // Exact size of one known file: 633777-byte imu_00.csv of ASPHALT.
    let first = &runs[0];
    assert_eq!(
        (first.terrain.as_str(), first.run.as_str()),
        ("ASPHALT", "00")
    );
    let lines = std::fs::read_to_string(common::borealtc().join("ASPHALT/imu_00.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(first.streams[az].len(), lines - 1);
}

#[test]
fn bad_rows_are_counted_not_fatal() {
    let csv = "time,wx,ax\n\
               0.00,1,10\n\
               0.01,2,nan\n\
               0.02,x,12\n\
               0.02,3,11\n\
               0.015,4,13\n\
               0.03,5\n\
               0.03,inf,14\n\
               0.03,6,15\n\
               0.03,7,16\n\
               0.04,8,17\n";
    let cols = [("gyro", "wx"), ("acc", "ax")];
    let out = parse_csv_streams(csv.as_bytes(), Path::new("mem.csv"), &cols).unwrap();
    assert_eq!(out.dropped, 6);
    assert_eq!(
        out.streams[0],
        vec![(0.0, 1.0), (0.02, 3.0), (0.03, 6.0), (0.04, 8.0)]
    );
    assert_eq!(
        out.streams[1],
        vec![(0.0, 10.0), (0.02, 11.0), (0.03, 15.0), (0.04, 17.0)]
    );
    // Non-UTF-8 bytes and an empty input.
    let out =
        parse_csv_streams(&b"time,wx,ax\n0,\xff,1\n1,2,3\n"[..], Path::new("m"), &cols).unwrap();
    assert_eq!((out.dropped, out.streams[0].len()), (1, 1));
    assert!(matches!(
        parse_csv_streams(&b""[..], Path::new("m"), &cols),
        Err(AdapterError::CsvHeader { .. })
    ));
}

fn write(dir: &Path, rel: &str, text: &str) {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

const IMU: &str = "time,wx,wy,wz,ax,ay,az\n0,0,0,0,0,0,9.8\n0.01,0,0,0,0,0,9.7\n0.005,0,0,0,0,0,9.6\n0.02,0,0,0,0,0,9.9\n";
const PRO: &str = "time,curL,curR,velL,velR\n0,1,1,0.2,0.2\n0.15,2,2,0.3,0.3\n";

#[test]
fn time_going_backwards_in_a_run_is_a_counted_drop() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "GRASS/imu_01.csv", IMU);
    write(dir.path(), "GRASS/pro_01.csv", PRO);
    write(dir.path(), "GRASS/notes.txt", "ignored");
    let runs = read_csv_runs(dir.path(), &load_profile("husky-borealtc").unwrap()).unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(
        (
            runs[0].terrain.as_str(),
            runs[0].run.as_str(),
            runs[0].dropped
        ),
        ("GRASS", "01", 1)
    );
    assert_eq!(
        runs[0].streams[5],
        vec![(0.0, 9.8), (0.01, 9.7), (0.02, 9.9)]
    );
}

#[test]
fn missing_file_or_column_names_file_and_channel() {
    let profile = load_profile("husky-borealtc").unwrap();
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "GRASS/imu_00.csv", IMU);
    let err = read_csv_runs(dir.path(), &profile).unwrap_err();
    match &err {
        AdapterError::MissingFile { path, channel } => {
            assert!(path.ends_with("GRASS/pro_00.csv"));
            assert_eq!(channel, "curL");
        }
        e => panic!("{e}"),
    }
    write(
        dir.path(),
        "GRASS/pro_00.csv",
        "time,curL,velL,velR\n0,1,2,3\n",
    );
    let err = read_csv_runs(dir.path(), &profile).unwrap_err();
    assert!(
        matches!(&err, AdapterError::MissingColumn { column, channel, .. } if column == "curR" && channel == "curR"),
        "{err}"
    );
    assert!(
        err.to_string().contains("pro_00.csv: no column `curR`"),
        "{err}"
    );

    let empty = tempfile::tempdir().unwrap();
    assert!(matches!(
        read_csv_runs(empty.path(), &profile),
        Err(AdapterError::NoRuns { .. })
    ));
}
