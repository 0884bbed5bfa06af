//! Labelled runs from one MCAP log with ground truth (the simulated world's logs, see
//! `docs/sim.md`): the score-eval protocol's input taken from a log instead of CSV folders.
//!
//! * **Samples**: the profile's channels through [`McapLog`], each sample at its message's
//!   header stamp (log time where the message has no header), in seconds since the first
//!   ground-truth terrain label.
//! * **Labels**: `/gt/terrain_id` (`std_msgs/UInt8`, the terrain under the robot, 10 Hz) read
//!   with the `mcap` crate's streaming [`LinearReader`](mcap::sans_io::LinearReader), so
//!   memory stays bounded by one chunk. A sample at time `t` carries the label of the latest
//!   `/gt/terrain_id` message at or before `t`; samples before the first label, or under an
//!   id the effort table does not name (an obstacle), are counted in
//!   [`LabelledLog::unlabelled`].
//! * **Runs**: the log is cut into contiguous terrain blocks (a new block whenever the label
//!   changes); each block is one [`LabelledRun`] named `blockNN` (NN = block index in time
//!   order), its terrain the name the effort table gives the id (`asphalt`,
//!   `cobblestone_grass`, ...).
//! * **Visit order**: terrains in the order the robot first stays on them long enough to be
//!   scored: at least [`min_visit_s`] = the longest of [`MIN_VISIT_S`], one window and the
//!   vibration source's PSD window. A brush against a neighbouring field's border, or a
//!   terrain the log only reaches in its last seconds, is no visit (its block is still kept as
//!   a run of that terrain; score-eval only scores terrains in its order).
//! * **Effort**: `/gt/effort_table` (`cotrate_sim_msgs/TerrainEffortTable`, once at the start),
//!   terrain name -> ground-truth effort in [0, 1] (min-max: easiest terrain 0, hardest 1).
//!
//! A log without the ground-truth topics, or with ones that do not decode, is a typed
//! [`AdapterError`] naming the file and the topic; nothing here panics on bad input.
//!
//! ```no_run
//! use cotrate_adapters::{labelled_log::read_labelled_log, profile::load_profile};
//! let profile = load_profile("spot-sim")?;
//! let log = read_labelled_log("spot.mcap".as_ref(), &profile)?;
//! println!("{} runs, order {:?}, effort {:?}", log.runs.len(), log.visit_order, log.effort);
//! # Ok::<(), cotrate_adapters::AdapterError>(())
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use cotrate_core::profile::Profile;

use crate::bulk_reader::TopicStream;
use crate::csv_runs::LabelledRun;
use crate::mcap_reader::McapLog;
use crate::ros2_msgs::{Ros2Message, TerrainEffortTable, UInt8};
use crate::AdapterError;

/// Ground-truth terrain id under the robot.
pub const TERRAIN_ID_TOPIC: &str = "/gt/terrain_id";
/// Ground-truth effort per terrain.
pub const EFFORT_TABLE_TOPIC: &str = "/gt/effort_table";
/// Shortest stay on a terrain that ever counts as a visit (see [`min_visit_s`]), s.
pub const MIN_VISIT_S: f64 = 2.0;
/// Shortest stay that counts as a visit for `profile`: every score source can score it.
pub fn min_visit_s(profile: &Profile) -> f64 {
    let window_s = profile.w() as f64 / profile.window.base_rate_hz;
    MIN_VISIT_S
        .max(window_s)
        .max(profile.sources.vibration_window_s)
}

/// Longest time a terrain label stays valid after it was published (labels come at 10 Hz).
const LABEL_GAP_NS: u64 = 500_000_000;

/// A log cut into labelled terrain blocks, with its ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledLog {
    /// One run per contiguous terrain block, in time order.
    pub runs: Vec<LabelledRun>,
    /// Terrains in the order the log first visits them.
    pub visit_order: Vec<String>,
    /// Ground-truth effort per terrain name (`/gt/effort_table`).
    pub effort: BTreeMap<String, f64>,
    /// The effort table's robot name (`spot`, `husky`).
    pub robot: String,
    /// Profile channel samples with no terrain label (before the first label, more than
    /// 0.5 s after the last one, e.g. past a cut, or on an obstacle / unknown id).
    pub unlabelled: usize,
}

/// What the ground-truth pass found.
struct GroundTruth {
    /// `(log time ns, terrain id)` in log-time order.
    labels: Vec<(u64, u8)>,
    table: TerrainEffortTable,
}

/// Read `path` for `profile`'s channels and cut it into labelled terrain blocks.
pub fn read_labelled_log(path: &Path, profile: &Profile) -> Result<LabelledLog, AdapterError> {
    let file = File::open(path).map_err(|source| AdapterError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let gt = read_ground_truth(file, path)?;
    let log = McapLog::open(path, profile)?;
    labelled(gt, log, path, profile)
}

/// [`read_labelled_log`] of an in-memory log (tests, fuzzing); errors name it `<memory>`.
pub fn labelled_log_from_bytes(
    bytes: &[u8],
    profile: &Profile,
) -> Result<LabelledLog, AdapterError> {
    let path = Path::new("<memory>");
    let gt = read_ground_truth(std::io::Cursor::new(bytes), path)?;
    let log = McapLog::from_bytes(bytes, profile)?;
    labelled(gt, log, path, profile)
}

/// Cut the decoded log into the ground truth's terrain blocks.
fn labelled(
    gt: GroundTruth,
    mut log: McapLog,
    path: &Path,
    profile: &Profile,
) -> Result<LabelledLog, AdapterError> {
    let bad = |topic: &str, reason: String| AdapterError::BadGroundTruth {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        reason,
    };
    let t = &gt.table;
    if t.names.len() != t.ids.len() || t.names.len() != t.effort.len() {
        return Err(bad(
            EFFORT_TABLE_TOPIC,
            format!(
                "array lengths differ: {} names, {} ids, {} efforts",
                t.names.len(),
                t.ids.len(),
                t.effort.len()
            ),
        ));
    }
    let mut name_of: [Option<usize>; 256] = [None; 256];
    let mut effort = BTreeMap::new();
    for (i, ((name, &id), &e)) in t.names.iter().zip(&t.ids).zip(&t.effort).enumerate() {
        if !e.is_finite() {
            return Err(bad(
                EFFORT_TABLE_TOPIC,
                format!("effort of `{name}` is {e}"),
            ));
        }
        if name_of[id as usize].is_some() || effort.contains_key(name) {
            return Err(bad(
                EFFORT_TABLE_TOPIC,
                format!("terrain id {id} / name `{name}` listed twice"),
            ));
        }
        name_of[id as usize] = Some(i);
        effort.insert(name.clone(), e);
    }
    let Some(&(t0_ns, _)) = gt.labels.first() else {
        return Err(AdapterError::MissingGroundTruth {
            path: path.to_path_buf(),
            topic: TERRAIN_ID_TOPIC.to_string(),
        });
    };

    // Contiguous label blocks: (start ns, table index or None for an unnamed id).
    let mut blocks: Vec<(u64, Option<usize>)> = Vec::new();
    for &(ns, id) in &gt.labels {
        let k = name_of[id as usize];
        if blocks.last().is_none_or(|&(_, last)| last != k) {
            blocks.push((ns, k));
        }
    }
    let last_label_ns = gt.labels.last().map_or(t0_ns, |&(ns, _)| ns);
    let s = profile.s();
    let mut runs: Vec<Option<LabelledRun>> = Vec::with_capacity(blocks.len());
    let mut run_no = 0usize;
    for &(_, k) in &blocks {
        runs.push(k.map(|k| {
            let r = LabelledRun {
                terrain: t.names[k].clone(),
                run: format!("block{run_no:02}"),
                path: path.to_path_buf(),
                streams: vec![Vec::new(); s],
                dropped: 0,
            };
            run_no += 1;
            r
        }));
    }

    let mut unlabelled = 0usize;
    let mut out = Vec::with_capacity(s);
    while let Some((_, stamp_ns)) = log.next_stamped(&mut out) {
        // Only samples with a label at most LABEL_GAP_NS before them are labelled: past the
        // end of a cut log, or in a damaged stretch, the terrain under the robot is unknown.
        let l = gt.labels.partition_point(|&(ns, _)| ns <= stamp_ns);
        if l == 0 || stamp_ns - gt.labels[l - 1].0 > LABEL_GAP_NS {
            unlabelled += out.len();
            continue;
        }
        // Latest block starting at or before the sample.
        let b = blocks.partition_point(|&(start, _)| start <= stamp_ns);
        let run = if b == 0 { None } else { runs[b - 1].as_mut() };
        let Some(run) = run else {
            unlabelled += out.len();
            continue;
        };
        let t_s = stamp_ns.abs_diff(t0_ns) as f64 * 1e-9;
        for &(ch, v) in &out {
            if let Some(stream) = run.streams.get_mut(ch as usize) {
                stream.push((t_s, v));
            }
        }
    }
    let dropped = log.stats().messages_dropped as usize;

    // Visit order: first block per terrain lasting at least min_visit_s.
    let min_visit = min_visit_s(profile);
    let mut visit_order: Vec<String> = Vec::new();
    for (i, &(start, k)) in blocks.iter().enumerate() {
        let Some(k) = k else { continue };
        let end = blocks.get(i + 1).map_or(last_label_ns, |&(e, _)| e);
        let name = &t.names[k];
        if end.saturating_sub(start) as f64 * 1e-9 >= min_visit && !visit_order.contains(name) {
            visit_order.push(name.clone());
        }
    }
    let mut runs: Vec<LabelledRun> = runs.into_iter().flatten().collect();
    // Messages the reader dropped (damage) are reported on the first run, as the CSV reader
    // reports rows dropped per run.
    if let Some(first) = runs.first_mut() {
        first.dropped = dropped;
    }
    Ok(LabelledLog {
        runs,
        visit_order,
        effort,
        robot: t.robot.clone(),
        unlabelled,
    })
}

/// The terrain under the robot over a log: `(log time ns, terrain id)` of every
/// `/gt/terrain_id` message, in time order (a log with ground truth, e.g. from `cotrate sim`).
pub fn read_terrain_ids(path: &Path) -> Result<Vec<(u64, u8)>, AdapterError> {
    let file = File::open(path).map_err(|source| AdapterError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(read_ground_truth(file, path)?.labels)
}

/// Stream the file once for `/gt/terrain_id` and the first `/gt/effort_table`.
fn read_ground_truth(src: impl Read + Send, path: &Path) -> Result<GroundTruth, AdapterError> {
    let bad = |topic: &str, reason: String| AdapterError::BadGroundTruth {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        reason,
    };
    let wanted = vec![
        (TERRAIN_ID_TOPIC.to_string(), vec![UInt8::DEF]),
        (
            EFFORT_TABLE_TOPIC.to_string(),
            vec![TerrainEffortTable::DEF],
        ),
    ];
    let mut stream = TopicStream::from_reader(path, Box::new(src), wanted);
    let mut labels: Vec<(u64, u8)> = Vec::new();
    let mut table: Option<TerrainEffortTable> = None;
    loop {
        let m = match stream.next_message() {
            Ok(Some(m)) => m,
            Ok(None) => break,
            // A cut or damaged file: keep the ground truth read so far (the sample reader
            // keeps its own intact prefix and counts the damage); nothing read: an error.
            Err(AdapterError::McapRead { .. }) if table.is_some() || !labels.is_empty() => break,
            Err(e) => return Err(e),
        };
        if m.topic == 0 {
            let id = UInt8::decode(m.payload).map_err(|e| bad(TERRAIN_ID_TOPIC, e.to_string()))?;
            labels.push((m.log_time_ns, id.data));
        } else if table.is_none() {
            let t = TerrainEffortTable::decode(m.payload)
                .map_err(|e| bad(EFFORT_TABLE_TOPIC, e.to_string()))?;
            table = Some(t);
        }
    }
    let missing = |topic: &str| AdapterError::MissingGroundTruth {
        path: path.to_path_buf(),
        topic: topic.to_string(),
    };
    let table = table.ok_or_else(|| missing(EFFORT_TABLE_TOPIC))?;
    if labels.is_empty() {
        return Err(missing(TERRAIN_ID_TOPIC));
    }
    // Chunks of a well-formed log are in log-time order; sort anyway (stable: equal times keep
    // file order) so that block boundaries never depend on chunk layout.
    labels.sort_by_key(|&(ns, _)| ns);
    Ok(GroundTruth { labels, table })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_without_ground_truth_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("plain.mcap");
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .create(std::io::BufWriter::new(File::create(&p).unwrap()))
            .unwrap();
        w.finish().unwrap();
        drop(w);
        let profile = crate::profile::load_profile("husky-sim").unwrap();
        let e = read_labelled_log(&p, &profile).unwrap_err();
        let text = e.to_string();
        assert!(
            matches!(e, AdapterError::MissingGroundTruth { .. }),
            "{text}"
        );
        assert!(
            text.contains("plain.mcap") && text.contains("/gt/"),
            "{text}"
        );
    }

    #[test]
    fn a_file_that_is_not_mcap_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("junk.mcap");
        std::fs::write(&p, b"definitely not an mcap file").unwrap();
        let profile = crate::profile::load_profile("husky-sim").unwrap();
        let e = read_labelled_log(&p, &profile).unwrap_err();
        assert!(e.to_string().contains("junk.mcap"), "{e}");
    }
}
