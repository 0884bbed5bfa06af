//! Checkpoints of all learned state (DESIGN "The realtime shape": weights, optimiser,
//! normalisation, reference, sensor replay, and the executive's own state so that a resumed
//! run ends with the same digest as an uninterrupted one). With vision (paper, "Continual
//! Terrain Learning") they carry the head, `F_A`, `B^R` and the keyframe store
//! ([`crate::vision_state::VisionSnapshot`]); with a `[lidar]`, the voxel and 2.5-D maps
//! ([`crate::map_group::MapSnapshot`]).
//!
//! Read bounded and validated (a corrupt or hostile file gives a typed error, never a panic
//! or an allocation the profile does not need): the file's size is limited by what the
//! profile's shapes can hold ([`max_bytes`]), decoding allocates at most that much, and the
//! decoded state is checked against the profile field by field
//! ([`RuntimeError::CheckpointMismatch`] names the field).
//!
//! Format: 8-byte magic `COTRATE\0`, a little-endian `u32` format version, then the bincode
//! encoding of [`Snapshot`]. Written atomically: a temporary file in the same directory,
//! fsync, rename over the destination, fsync of the directory (the rename itself durable);
//! until the rename the previous checkpoint is untouched. Periodic checkpoints
//! ([`crate::checkpoint_writer`]) write through [`save`] from a thread of their own.

use std::fs;
use std::io::{Read, Write};
use std::path::Path;

use bincode::Options;

use cotrate_core::profile::Profile;
use cotrate_core::vae::params::ParamLayout;
use cotrate_core::vae::VaeShape;

use crate::executive::Snapshot;
use crate::RuntimeError;

const MAGIC: &[u8; 8] = b"COTRATE\0";
// 6: `FeatureReplay` gained its selection mode and push / update counts. 8: the head
// learner gained the I-MOST memory and the generative replay, `[vision]` `imost_expansion`.
// 9: `[vision]` `replay_layout` and `head_loss` (the head's shape carries its loss),
// `[vae]` `inc`. 10: `[vision]` `masks`, `slic_segments`, `slic_compactness`; keyframes carry
// their superpixel ids, the frame labeller its SLIC segmenter.
const VERSION: u32 = 10;

fn ck_err(path: &Path, reason: impl Into<String>) -> RuntimeError {
    RuntimeError::Checkpoint {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Write `snap` to `path` atomically; returns the file's size in bytes.
pub fn save(path: &Path, snap: &Snapshot) -> Result<u64, RuntimeError> {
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
    // The rename is durable once the directory is: fsync it (Linux allows a directory to be
    // opened read-only for that).
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| RuntimeError::Io {
            path: dir.to_path_buf(),
            source: e,
        })?;
    Ok(bytes.len() as u64)
}

/// Header: magic and format version.
const HEADER: usize = 12;
/// Fixed slack of [`max_bytes`] for everything not sized by the profile (counters, rings of
/// a few entries, strings).
const SLACK: u64 = 64 << 20;

/// The largest checkpoint a run of `profile` can write, with a margin (twice the estimate
/// plus [`SLACK`]): the sensor replay's byte budget with its latents and metadata, the VAE
/// weights and optimiser state several times over, the training jobs' window sets, the
/// visual head's keyframes and feature buffers, and the voxel and 2.5-D maps with their
/// cloud and prediction slots. A longer file is refused before it is read, and decoding
/// never allocates more than this in total.
pub fn max_bytes(profile: &Profile) -> u64 {
    let f = std::mem::size_of::<f32>() as u64;
    let Ok(shape) = VaeShape::from_profile(profile) else {
        return SLACK;
    };
    let wl = shape.window_len() as u64;
    let replay_windows = (profile.vae.replay_bytes as u64 / (wl * f).max(1)).max(1);
    let replay = replay_windows * (wl + shape.latent as u64) * f + replay_windows * 32;
    // Executive, learner, finished-job and spare weights; Adam's two moments.
    let vae = ParamLayout::new(&shape).len() as u64 * f * 8;
    let jobs = crate::executive::job_capacity(profile, wl as usize) as u64 * wl * f * 3;
    let v = &profile.vision;
    let pixels = profile
        .camera
        .as_ref()
        .map_or(0, |c| u64::from(c.width) * u64::from(c.height));
    // Per keyframe: RGB, labels, masks, confidences and the head's maps, generously.
    let vision = v.keyframe_capacity as u64 * pixels * 32
        + (v.temp_features + v.replay_features + v.reference_images * v.reference_samples) as u64
            * 4096
            * f
        + pixels * 64;
    let m = &profile.map;
    let cells = (m.cells_xy() * m.cells_xy()) as u64;
    let map = if profile.lidar.is_some() {
        cells * m.cells_z() as u64 * 16
            + cells * 64
            + m.max_points_per_cloud as u64 * 32 * 4
            + pixels * 4 * 16
    } else {
        0
    };
    2 * (replay + vae + jobs + vision + map) + SLACK
}

/// Read the checkpoint at `path` for a run of `profile`: bounded ([`max_bytes`]), magic,
/// version, then [`decode`].
pub fn load(path: &Path, profile: &Profile) -> Result<Snapshot, RuntimeError> {
    let io = |e| RuntimeError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let limit = max_bytes(profile);
    let f = fs::File::open(path).map_err(io)?;
    let len = f.metadata().map_err(io)?.len();
    if len > limit {
        return Err(ck_err(
            path,
            format!(
                "{len} bytes, more than the {limit} a checkpoint of profile `{}` can hold",
                profile.name
            ),
        ));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    f.take(limit).read_to_end(&mut bytes).map_err(io)?;
    decode(path, &bytes, profile)
}

/// A checkpoint's bytes for a run of `profile`: magic and version, the payload decoded with
/// at most [`max_bytes`] of allocations, the profile's name, then every shape the profile
/// fixes ([`Snapshot::check`]; a mismatch names the field). `path` only names the errors.
pub fn decode(path: &Path, bytes: &[u8], profile: &Profile) -> Result<Snapshot, RuntimeError> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(ck_err(path, "not a COTRATE checkpoint (bad magic)"));
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != VERSION {
        return Err(ck_err(
            path,
            format!("format version {version}, expected {VERSION}"),
        ));
    }
    let limit = max_bytes(profile);
    if bytes.len() as u64 > limit {
        return Err(ck_err(
            path,
            format!("{} bytes, more than {limit}", bytes.len()),
        ));
    }
    // The encoding `bincode::serialize_into` writes (fixed-width integers), with a limit.
    let snap: Snapshot = bincode::options()
        .with_fixint_encoding()
        .allow_trailing_bytes()
        .with_limit(limit)
        .deserialize(&bytes[HEADER..])
        .map_err(|e| ck_err(path, format!("corrupt payload: {e}")))?;
    if snap.profile_name != profile.name {
        return Err(RuntimeError::CheckpointProfile {
            path: path.to_path_buf(),
            expected: profile.name.clone(),
            found: snap.profile_name,
        });
    }
    snap.check(profile).map_err(
        |(field, expected, found)| RuntimeError::CheckpointMismatch {
            path: path.to_path_buf(),
            field,
            expected,
            found,
        },
    )?;
    Ok(snap)
}
