//! Checkpoints of all learned state (DESIGN "The realtime shape": weights, optimiser,
//! normalisation, reference, sensor replay, and the executive's own state so that a resumed
//! run ends with the same digest as an uninterrupted one). With vision (paper, "Continual
//! Terrain Learning") they carry the head, `F_A`, `B^R` and the keyframe store
//! ([`crate::vision_state::VisionSnapshot`]); with a `[lidar]`, the voxel and 2.5-D maps
//! ([`crate::map_group::MapSnapshot`]).
//!
//! Format: 8-byte magic `COTRATE\0`, a little-endian `u32` format version, then the bincode
//! encoding of [`Snapshot`]. Written atomically: a temporary file in the same directory,
//! fsync, then rename over the destination.

use std::fs;
use std::io::Write;
use std::path::Path;

use crate::executive::Snapshot;
use crate::RuntimeError;

const MAGIC: &[u8; 8] = b"COTRATE\0";
// 6: `FeatureReplay` gained its selection mode and push / update counts.
const VERSION: u32 = 6;

fn ck_err(path: &Path, reason: impl Into<String>) -> RuntimeError {
    RuntimeError::Checkpoint {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Write `snap` to `path` atomically.
pub fn save(path: &Path, snap: &Snapshot) -> Result<(), RuntimeError> {
    let io = |e| RuntimeError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut bytes = Vec::with_capacity(1 << 20);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bincode::serialize_into(&mut bytes, snap).map_err(|e| ck_err(path, e.to_string()))?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let mut f = fs::File::create(&tmp).map_err(io)?;
    f.write_all(&bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    fs::rename(&tmp, path).map_err(io)?;
    Ok(())
}

/// Read a checkpoint, checking magic, version and the profile it was made for.
pub fn load(path: &Path, profile_name: &str) -> Result<Snapshot, RuntimeError> {
    let bytes = fs::read(path).map_err(|e| RuntimeError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(ck_err(path, "not a COTRATE checkpoint (bad magic)"));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != VERSION {
        return Err(ck_err(
            path,
            format!("format version {version}, expected {VERSION}"),
        ));
    }
    let snap: Snapshot = bincode::deserialize(&bytes[12..])
        .map_err(|e| ck_err(path, format!("corrupt payload: {e}")))?;
    if snap.profile_name != profile_name {
        return Err(RuntimeError::CheckpointProfile {
            path: path.to_path_buf(),
            expected: profile_name.to_string(),
            found: snap.profile_name,
        });
    }
    Ok(snap)
}
