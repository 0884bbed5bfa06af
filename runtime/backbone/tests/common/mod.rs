//! Shared paths and comparison helpers for the backbone integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `models/` at the workspace root.
pub fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

/// The committed tiny DINOv3-contract model.
pub fn tiny_model() -> PathBuf {
    models_dir().join("tiny_dinov3.onnx")
}

/// `../shared/data/wvn_images` beside the workspace.
pub fn wvn_images_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/wvn_images")
}

/// (max abs difference, relative L2 difference ||a-b|| / ||b||), in f64.
pub fn diff(a: &[f32], b: &[f32]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut max_abs = 0.0f64;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (&x, &y) in a.iter().zip(b) {
        let d = x as f64 - y as f64;
        max_abs = max_abs.max(d.abs());
        num += d * d;
        den += (y as f64) * (y as f64);
    }
    (max_abs, (num / den).sqrt())
}
