//! `include/cotrate.h` is what cbindgen makes of `src/` today (regenerate with
//! `COTRATE_BLESS=1 cargo test -p cotrate-ffi --test header`).

use std::path::PathBuf;

#[test]
fn committed_header_is_current() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .unwrap()
        .write(&mut out);
    let generated = String::from_utf8(out).unwrap();
    let path = dir.join("include/cotrate.h");
    if std::env::var_os("COTRATE_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/cotrate.h is stale: COTRATE_BLESS=1 cargo test -p cotrate-ffi --test header"
    );
    for f in [
        "cotrate_open",
        "cotrate_channel_count",
        "cotrate_push",
        "cotrate_advance",
        "cotrate_finish",
        "cotrate_poll_score",
        "cotrate_save",
        "cotrate_close",
        "cotrate_last_error",
        "cotrate_open_with",
        "cotrate_step_lane",
        "cotrate_push_ns",
        "cotrate_advance_ns",
        "cotrate_push_image",
        "cotrate_push_cloud",
        "cotrate_push_pose",
        "cotrate_set_goal",
        "cotrate_poll_traversability",
        "cotrate_poll_costmap",
        "cotrate_poll_path",
        "cotrate_digest",
    ] {
        assert!(
            generated.contains(&format!("{f}(")),
            "{f} missing from the header"
        );
    }
}
