//! Running the independent Python decoders (PyPI `mcap` + `mcap-ros2-support`) from tests.
//! Needs python3 with `requirements-test.txt` installed (`.ci/run` installs it); set
//! `COTRATE_SKIP_PYTHON=1` to skip on a machine without them. Shared by the adapters and the
//! simulator tests (`#[path]`-included there).

use std::path::Path;
use std::process::{Command, Output};

/// Whether the Python check should run: false when `COTRATE_SKIP_PYTHON` is set, and a
/// failing assertion when python3 lacks the packages.
pub fn python_ready() -> bool {
    if std::env::var_os("COTRATE_SKIP_PYTHON").is_some() {
        eprintln!("COTRATE_SKIP_PYTHON set: skipping the independent decoder check");
        return false;
    }
    let ok = Command::new("python3")
        .args(["-c", "import mcap, mcap_ros2.decoder"])
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "python3 with `mcap` and `mcap-ros2-support` is needed: \
         python3 -m pip install -r requirements-test.txt (or set COTRATE_SKIP_PYTHON=1)"
    );
    true
}

/// Run `script LOG --json OUT` and return the process output and the JSON it wrote.
pub fn run_json(script: &Path, log: &Path) -> (Output, serde_json::Value) {
    run_json_with(script, log, &[])
}

/// [`run_json`] with more arguments after `LOG` (e.g. `--summary`).
pub fn run_json_with(script: &Path, log: &Path, args: &[&str]) -> (Output, serde_json::Value) {
    let json = log.with_extension("json");
    let out = Command::new("python3")
        .arg(script)
        .arg(log)
        .args(args)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let text = std::fs::read(&json).unwrap_or_else(|e| {
        panic!(
            "{} wrote no JSON ({e}): {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out, serde_json::from_slice(&text).unwrap())
}
