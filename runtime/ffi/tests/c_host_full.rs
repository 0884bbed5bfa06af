//! `examples/host_full.c`, compiled against `include/cotrate.h` and linked with the static
//! library alone, fed a simulated Spot drive (scalars, images, clouds, poses, a goal) through
//! the documented dump, prints the scores, the output digest (which covers every
//! traversability map, 2.5-D map and path), the last cost grid and the last path of
//! `cotrate_runtime::replay::run_log` (what `cotrate run` does) on the same log with the
//! tiny backbone.
//!
//! The CI run is a 70 s drive with base training after 40 s. By hand, a longer one in
//! release (`COTRATE_FULL_S=600 cargo test --release --test c_host_full -- --ignored`).

mod common;

use std::io::BufWriter;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use cotrate_core::plan::CostModel;
use cotrate_core::profile::Profile;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::out_mcap::costmap_cells;
use cotrate_runtime::replay::{run_log, RunOptions, RunReport};

use common::spot::{self, Dump};

/// What the host printed.
#[derive(Debug, Default)]
struct HostOutput {
    scores: Vec<(f64, f32)>,
    /// `(stamp_ns, width, height, hash)` per polled traversability map.
    traversability: Vec<(i64, u32, u32, String)>,
    /// The hash of the last polled cost grid and how many were polled.
    last_costmap: Option<String>,
    costmaps: usize,
    plans: usize,
    path: Vec<[f64; 2]>,
    digest: String,
}

fn parse(stdout: &str) -> HostOutput {
    let mut out = HostOutput::default();
    let mut lines = stdout.lines();
    while let Some(line) = lines.next() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "s" => out
                .scores
                .push((f[1].parse().unwrap(), f[2].parse().unwrap())),
            "t" => out.traversability.push((
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].to_string(),
            )),
            "m" => {
                out.costmaps += 1;
                out.last_costmap = Some(f[7].to_string());
            }
            "p" => out.plans += 1,
            "path" => {
                let n: usize = f[1].parse().unwrap();
                for _ in 0..n {
                    let xy: Vec<f64> = lines
                        .next()
                        .unwrap()
                        .split_whitespace()
                        .map(|v| v.parse().unwrap())
                        .collect();
                    out.path.push([xy[0], xy[1]]);
                }
            }
            "digest" => out.digest = f[1].to_string(),
            other => panic!("unexpected host line {other:?}"),
        }
    }
    out
}

fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> String {
    let h = bytes.into_iter().fold(14695981039346656037u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(1099511628211)
    });
    format!("{h:016x}")
}

/// Runs the compiled host on the dump with lane mode `mode`.
fn run_host(host: &Path, profile: &Path, dump: &Path, mode: &str) -> HostOutput {
    let started = Instant::now();
    let done = Command::new(host)
        .arg(profile)
        .arg(spot::tiny_model())
        .arg(dump)
        .arg(mode)
        .output()
        .unwrap();
    eprintln!(
        "host_full ({mode}): {:.1} s",
        started.elapsed().as_secs_f64()
    );
    let stderr = String::from_utf8_lossy(&done.stderr);
    eprintln!("host: {stderr}");
    assert!(done.status.success(), "{stderr}");
    parse(&String::from_utf8(done.stdout).unwrap())
}

/// The host's scores, digest, last path and last cost grid are `cotrate run`'s.
fn check_against_run(out: &HostOutput, run: &RunReport, profile: &Profile) {
    common::same_scores(&out.scores, &run.scores);
    assert_eq!(out.digest, run.digest, "output digest");
    let last = run
        .final_map
        .as_ref()
        .expect("keep_map on a [lidar] profile");
    assert_eq!(out.path, last.path, "the last path");
    let mut cost = CostModel::new(&profile.plan).unwrap();
    let cells = costmap_cells(&last.elevation, &mut cost).map(|c| c as u8);
    assert_eq!(out.last_costmap, Some(fnv1a(cells)), "the last cost grid");
}

/// The host and `run_log` on a `seconds` drive; both outputs, checked equal.
fn host_equals_run(seconds: f64, base_train_s: f64, camera: (u32, u32)) -> (HostOutput, RunReport) {
    let dir = tempfile::tempdir().unwrap();
    let host = dir.path().join("host_full");
    common::compile_host("host_full.c", &host);
    let log = spot::spot_log(dir.path(), seconds, camera);
    let (profile, profile_path) = spot::spot_profile(dir.path(), base_train_s);
    let goal = spot::goal_behind_the_end(&profile, &log, 8.0);
    let dump_path = dir.path().join("inputs.dump");
    let mut dump = Dump::start(BufWriter::new(std::fs::File::create(&dump_path).unwrap()));
    spot::for_each_input(&profile, &log, goal, &mut |i| dump.write(&i));
    drop(dump);

    let started = Instant::now();
    let opts = RunOptions {
        exec: ExecutiveConfig {
            vision_model: Some(spot::tiny_model()),
            ..ExecutiveConfig::default()
        },
        goal: Some(goal),
        keep_map: true,
        ..RunOptions::default()
    };
    let run = run_log(&profile, &log, &opts, &mut |_| {}).unwrap();
    eprintln!("run_log: {:.1} s", started.elapsed().as_secs_f64());

    // The host's lanes on the library's threads, and stepped by the host's own tasks.
    let mut first = None;
    for mode in ["threads", "external"] {
        let out = run_host(&host, &profile_path, &dump_path, mode);
        check_against_run(&out, &run, &profile);
        eprintln!("goal {goal:?}, last plan {:?}", run.plan);
        eprintln!(
            "{mode}: {} scores, {} traversability maps, {} cost grids, {} plans, path of {} points, digest {}",
            out.scores.len(),
            out.traversability.len(),
            out.costmaps,
            out.plans,
            out.path.len(),
            out.digest
        );
        first.get_or_insert(out);
    }
    let out = first.expect("two modes ran");
    (out, run)
}

#[test]
fn the_full_c_host_matches_cotrate_run_on_a_spot_drive() {
    let (out, run) = host_equals_run(70.0, 40.0, (64, 48));
    assert!(run.scores.len() > 100, "{} scores", run.scores.len());
    assert!(run.scores.iter().any(|s| s[1].is_finite()));
    assert!(
        out.traversability.len() > 50,
        "{:?}",
        out.traversability.len()
    );
    assert!(out.traversability.windows(2).all(|w| w[0].0 < w[1].0));
    assert!(out.costmaps > 30 && out.plans > 30, "{out:?}");
    assert!(!out.path.is_empty(), "no path to the goal");
    assert!(run.counters.head_adoptions > 0, "{:?}", run.counters);
}

/// By hand, in release: `COTRATE_FULL_S` seconds of drive (default 600), base training after
/// `COTRATE_FULL_BASE_S` (default 360, the profile's), the profile's 320 x 240 camera.
#[test]
#[ignore]
fn the_full_c_host_matches_cotrate_run_on_a_long_drive() {
    let env = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse().unwrap());
    let (out, run) = host_equals_run(
        env("COTRATE_FULL_S", 600.0),
        env("COTRATE_FULL_BASE_S", 360.0),
        (320, 240),
    );
    eprintln!("counters {:?}", run.counters);
    assert!(!out.scores.is_empty());
}
