//! `examples/host.c`, compiled with the system C compiler against `include/cotrate.h` and the
//! static library, prints exactly the scores `cotrate run` gives on the Jackal log.

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

use cotrate_adapters::profile::load_profile;
use cotrate_runtime::replay::{run_log, RunOptions};

/// `target/<profile>/` of this test binary (`target/<profile>/deps/<test>`).
fn target_profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

#[test]
fn the_c_host_prints_the_scores_of_cotrate_run() {
    let dir = tempfile::tempdir().unwrap();
    // `cargo test` leaves the static library beside the test binaries (deps/); `cargo build`
    // puts it in the profile directory.
    let dir_of = target_profile_dir();
    let lib = [
        dir_of.join("deps/libcotrate_ffi.a"),
        dir_of.join("libcotrate_ffi.a"),
    ]
    .into_iter()
    .filter_map(|p| Some((p.metadata().ok()?.modified().ok()?, p)))
    .max()
    .map(|(_, p)| p)
    .unwrap_or_else(|| panic!("libcotrate_ffi.a not built under {}", dir_of.display()));
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let host = dir.path().join("host");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .arg("-std=c99")
        .arg("-Wall")
        .arg("-Werror")
        .arg("-I")
        .arg(crate_dir.join("include"))
        .arg(crate_dir.join("examples/host.c"))
        .arg(&lib)
        // Code the host does not call drops out.
        .args(["-Wl,--gc-sections", "-lpthread", "-ldl", "-lm", "-o"])
        .arg(&host)
        .output()
        .expect("a C compiler (cc)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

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
        .arg(crate_dir.join("../../profiles/jackal.toml"))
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
