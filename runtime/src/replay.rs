//! Deterministic log replay through the executive (`cotrate run`): messages in log-time
//! order become samples stamped with their sensor time, which drives the cycles; outputs are collected with the
//! executive's counters and output digest. Optional checkpoint resume / save.

use std::path::{Path, PathBuf};

use serde::Serialize;

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_core::profile::Profile;

use crate::checkpoint;
use crate::executive::{Executive, ExecutiveConfig, Sample};
use crate::RuntimeError;

/// Options of one replay.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub exec: ExecutiveConfig,
    pub checkpoint_in: Option<PathBuf>,
    pub save: Option<PathBuf>,
    /// Stop after the last message at or before this log time (s, absolute); with `save`,
    /// this makes a checkpoint in the middle of a log.
    pub until_s: Option<f64>,
}

/// Counters of the `run` JSON (exact keys: other tools read them).
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct RunCounters {
    pub messages_read: u64,
    pub messages_dropped: u64,
    pub windows_scored: u64,
    pub train_steps: u64,
    pub weight_adoptions: u64,
    /// Training jobs skipped because their data made training fail.
    pub train_jobs_failed: u64,
    pub samples_dropped: u64,
    pub windows_invalid: u64,
    pub cycles: u64,
}

/// The `run` JSON.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    pub scores: Vec<[f64; 2]>,
    pub counters: RunCounters,
    /// Cause of the last failed training job, if any (`counters.train_jobs_failed`).
    pub last_train_failure: Option<String>,
    pub digest: String,
    /// Drops by reason (reader and executive), for humans.
    pub drops: Vec<(String, u64)>,
}

/// Replay `log` through a fresh executive. `progress(fraction)` is called now and then.
pub fn run_log(
    profile: &Profile,
    log: &Path,
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunReport, RuntimeError> {
    let mut reader = McapLog::open(log, profile)?;
    let mut exec = Executive::new(profile, opts.exec.clone())?;
    let mut skip = 0u64;
    if let Some(ck) = &opts.checkpoint_in {
        let snap = checkpoint::load(ck, &profile.name)?;
        skip = snap.input_position;
        exec.restore(snap)?;
    }
    let mut scores: Vec<[f64; 2]> = Vec::new();
    let mut values: Vec<(u16, f32)> = Vec::with_capacity(profile.s());
    let total = reader.len().max(1) as f64;
    let mut seen = 0u64;
    let mut consumed = 0u64;
    let mut stopped_early = false;
    while let Some((_, t_ns)) = reader.next_stamped(&mut values) {
        seen += 1;
        if seen.is_multiple_of(1024) {
            progress(seen as f64 / total);
        }
        if seen <= skip {
            consumed = seen;
            continue;
        }
        let t = t_ns as f64 * 1e-9;
        if opts.until_s.is_some_and(|u| t > u) {
            stopped_early = true;
            break;
        }
        consumed = seen;
        exec.advance_to(t)?;
        for &(channel, value) in &values {
            exec.push_sample(Sample { channel, t, value });
        }
        exec.drain_outputs(|t, s| scores.push([t, s as f64]));
    }
    if !stopped_early {
        exec.finish()?;
    }
    exec.drain_outputs(|t, s| scores.push([t, s as f64]));
    if let Some(path) = &opts.save {
        let mut snap = exec.snapshot()?;
        snap.input_position = consumed;
        checkpoint::save(path, &snap)?;
    }
    progress(1.0);
    let stats = reader.stats();
    let c = exec.counters();
    let mut drops: Vec<(String, u64)> = stats
        .drops_by_reason
        .iter()
        .map(|(k, v)| (format!("{k:?}"), *v))
        .collect();
    drops.push(("input_queue_full".into(), c.input_queue_dropped));
    let sd = exec.sync_drops();
    drops.push(("sync_non_finite".into(), sd.non_finite));
    drops.push(("sync_time_backwards".into(), sd.time_backwards));
    drops.push(("sync_queue_full".into(), sd.queue_full));
    drops.push(("sync_unknown_channel".into(), sd.unknown_channel));
    drops.push(("job_set_full".into(), c.job_windows_dropped));
    drops.push(("outputs_overrun".into(), c.outputs_overrun));
    Ok(RunReport {
        scores,
        counters: RunCounters {
            messages_read: stats.messages_read,
            messages_dropped: stats.messages_dropped,
            windows_scored: c.windows_scored,
            train_steps: c.train_steps,
            weight_adoptions: c.weight_adoptions,
            train_jobs_failed: c.train_jobs_failed,
            samples_dropped: c.input_queue_dropped + c.sync_dropped,
            windows_invalid: c.windows_invalid,
            cycles: c.cycles,
        },
        last_train_failure: exec.last_train_failure().map(|e| e.to_string()),
        digest: exec.digest_hex(),
        drops,
    })
}
