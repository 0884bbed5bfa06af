//! The C ABI links the engine alone: `cargo tree -p cotrate-ffi -e normal` must not reach
//! the CLI crate or anything only a command uses (simulator, plotting, argument parsing,
//! progress bars, the reference A*, the ROS 2 transport). Guards the crate split of
//! `runtime/` (engine) and `runtime/cli` (tools).

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// Packages a firmware host must not link.
const TOOLS_ONLY: [&str; 7] = [
    "cotrate",
    "cotrate-sim",
    "plotters",
    "clap",
    "indicatif",
    "pathfinding",
    "ros2-client",
];

#[test]
fn ffi_links_no_tool_crates() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(cargo)
        .current_dir(dir)
        .args([
            "tree",
            "-p",
            "cotrate-ffi",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .output()
        .expect("running cargo tree");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let packages: BTreeSet<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert!(packages.contains("cotrate-ffi"), "no tree printed: {text}");
    assert!(
        packages.contains("cotrate-runtime"),
        "ffi without the engine: {text}"
    );
    let found: Vec<&str> = TOOLS_ONLY
        .iter()
        .copied()
        .filter(|p| packages.contains(p))
        .collect();
    assert!(found.is_empty(), "cotrate-ffi links tool crates {found:?}");
}
