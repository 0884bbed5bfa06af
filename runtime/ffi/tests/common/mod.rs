//! Shared helpers of the C ABI tests: the example hosts compiled with the system C compiler,
//! the Jackal log as messages of `(stamp, samples)` fed through the C entry points exactly
//! as the header documents, and a simulated Spot drive ([`spot`]).

#![allow(dead_code)] // each test binary uses a part

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::process::Command;

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_ffi::*;

pub mod spot;

#[path = "../../../../core/tests/common/alloc.rs"]
#[macro_use]
pub mod alloc;

pub use cotrate_tests::jackal_log;

/// Compiles `examples/<name>` against `include/cotrate.h` with the static library beside
/// this test binary, and nothing else but `-lpthread -ldl -lm`, into `out`.
pub fn compile_host(name: &str, out: &Path) {
    let exe = std::env::current_exe().unwrap();
    let dir_of = exe.parent().unwrap().parent().unwrap().to_path_buf();
    // `cargo test` leaves the static library beside the test binaries (deps/); `cargo build`
    // puts it in the profile directory.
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
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let built = Command::new(&cc)
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(crate_dir.join("include"))
        .arg(crate_dir.join("examples").join(name))
        .arg(&lib)
        // Code the host does not call drops out.
        .args(["-Wl,--gc-sections", "-lpthread", "-ldl", "-lm", "-o"])
        .arg(out)
        .output()
        .expect("a C compiler (cc)");
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
}

/// The bundled Jackal profile as a TOML file (the C API opens profiles by path).
pub fn jackal_profile_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../profiles/jackal.toml")
}

/// Every message of the Jackal log: `(header stamp s, [(channel, value)])`, log order.
pub fn jackal_messages() -> Vec<(f64, Vec<(u16, f32)>)> {
    let profile = load_profile("jackal").unwrap();
    let mut log = McapLog::open(jackal_log(), &profile).unwrap();
    let mut values = Vec::new();
    let mut out = Vec::new();
    while let Some((_, t_ns)) = log.next_stamped(&mut values) {
        out.push((t_ns as f64 * 1e-9, values.clone()));
    }
    out
}

/// Open a deterministic core on `profile` (no checkpoint); panics with the error text.
pub fn open(profile: &std::path::Path) -> *mut CotrateCore {
    let p = CString::new(profile.to_str().unwrap()).unwrap();
    let mut err = [0 as std::ffi::c_char; 256];
    let core =
        unsafe { cotrate_open(p.as_ptr(), std::ptr::null(), 1, err.as_mut_ptr(), err.len()) };
    assert!(!core.is_null(), "{:?}", unsafe {
        std::ffi::CStr::from_ptr(err.as_ptr())
    });
    core
}

/// One message through the C API: push each sample, then advance to the stamp.
pub fn feed(core: *mut CotrateCore, t: f64, samples: &[(u16, f32)]) {
    for &(ch, v) in samples {
        assert_eq!(
            unsafe { cotrate_push(core, ch as u32, t, v as f64) },
            COTRATE_OK
        );
    }
    assert_eq!(unsafe { cotrate_advance(core, t) }, COTRATE_OK);
}

/// Poll every new score into `out`.
pub fn poll(core: *mut CotrateCore, out: &mut Vec<(f64, f32)>) {
    let (mut t, mut s) = (0.0f64, 0.0f32);
    while unsafe { cotrate_poll_score(core, &mut t, &mut s) } == 1 {
        out.push((t, s));
    }
}

/// Scores equal to the bit, NaN equal to NaN (scores before a reference exists are NaN).
pub fn same_scores(got: &[(f64, f32)], expected: &[[f64; 2]]) {
    assert_eq!(got.len(), expected.len());
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        let s = g.1 as f64;
        assert!(
            g.0 == e[0] && (s == e[1] || (s.is_nan() && e[1].is_nan())),
            "score {i}: {g:?} vs {e:?}"
        );
    }
}
