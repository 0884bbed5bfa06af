//! `examples/host.c`, compiled with the system C compiler against `include/cotrate.h` and the
//! static library, prints exactly the scores `cotrate run` gives on the Jackal log.

mod common;

use std::fmt::Write as _;
use std::process::Command;

use cotrate_adapters::profile::load_profile;
use cotrate_runtime::replay::{run_log, RunOptions};

#[test]
fn the_c_host_prints_the_scores_of_cotrate_run() {
    let dir = tempfile::tempdir().unwrap();
    let host = dir.path().join("host");
    common::compile_host("host.c", &host);

    // The log as the host's input: one line per message, stamps and values exact.
    let mut text = String::new();
    for (t, samples) in common::jackal_messages() {
        write!(text, "{t:e} {}", samples.len()).unwrap();
        for (ch, v) in samples {
            write!(text, " {ch} {:e}", v as f64).unwrap();
        }
        text.push('\n');
    }
    let samples = dir.path().join("samples.txt");
    std::fs::write(&samples, text).unwrap();
    let run = Command::new(&host)
        .arg(common::jackal_profile_path())
        .arg(&samples)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    eprintln!("host: {}", String::from_utf8_lossy(&run.stderr));
    let stderr = String::from_utf8_lossy(&run.stderr);
    for group in ["proprio", "learning", "cycle"] {
        assert!(
            stderr.contains(&format!("timing {group}: ")),
            "no timing line for {group}: {stderr}"
        );
    }
    let printed: Vec<(f64, f32)> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let (t, s) = l.split_once(' ').unwrap();
            (t.parse().unwrap(), s.parse().unwrap())
        })
        .collect();

    let profile = load_profile("jackal").unwrap();
    let expected = run_log(
        &profile,
        &common::jackal_log(),
        &RunOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(expected.scores.len() > 100);
    common::same_scores(&printed, &expected.scores);
}
