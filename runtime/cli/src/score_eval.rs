//! The paper's score-quality protocol on labelled runs (paper, "Experimental Settings" and
//! the supplementary "score creation" study): base-train the score VAE on the runs of the
//! first N terrains (13 epochs), learn every further terrain online (1 epoch) in order, score
//! every run after every step, and report pairwise overlap, average range, stability and the
//! Pearson correlation with (minus) terrain effort. Baseline sources (vibration, traction,
//! raw torque) are scored through the same windows and trailing minimum.

use std::collections::BTreeMap;

use serde::Serialize;

use cotrate_adapters::csv_runs::LabelledRun;
use cotrate_core::baselines::{TorqueSource, TractionSource, VibrationSource};
use cotrate_core::frames::{Frame, StridedFrames};
use cotrate_core::learner::{job_steps, Phase, VaeLearner};
use cotrate_core::metrics;
use cotrate_core::normalize::RunningNorm;
use cotrate_core::profile::Profile;
use cotrate_core::score::{CostCalibration, TrailingMin};
use cotrate_core::source::ScoreSource;
use cotrate_core::sync::sync_streams;
use cotrate_core::window_set::{WindowMeta, WindowSet};

use cotrate_runtime::RuntimeError;

/// Which score source to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    Vae,
    Vibration,
    Torque,
    Traction,
}

impl SourceKind {
    pub fn name(self) -> &'static str {
        match self {
            SourceKind::Vae => "vae",
            SourceKind::Vibration => "vibration",
            SourceKind::Torque => "torque",
            SourceKind::Traction => "traction",
        }
    }
}

/// Protocol settings.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    pub order: Vec<String>,
    pub base: usize,
    pub reference: String,
    pub source: SourceKind,
    pub seed: u64,
    /// Ground-truth effort per terrain (simulated logs); `None`: mean |torque channel| of
    /// the terrain's runs (BorealTC: (|curL| + |curR|) / 2).
    pub effort: Option<BTreeMap<String, f64>>,
}

/// Per-terrain summary in the JSON.
#[derive(Debug, Clone, Serialize)]
pub struct TerrainSummary {
    pub mean: f64,
    pub std: f64,
    pub n: usize,
    pub effort: f64,
}

/// The `score-eval` JSON (exact keys: other tools read them).
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub source: String,
    pub terrains: BTreeMap<String, TerrainSummary>,
    pub pairwise_overlap: f64,
    pub average_range: f64,
    pub stability: f64,
    pub pearson_effort: f64,
    pub steps: Vec<BTreeMap<String, f64>>,
    /// Final-step scores per terrain (for the plot; not part of the JSON).
    #[serde(skip)]
    pub final_scores: BTreeMap<String, Vec<f32>>,
}

/// One run turned into synchronised rows and windows.
pub struct PreparedRun {
    pub terrain: String,
    pub run: String,
    /// Synchronised rows of all channels (baseline sources).
    pub rows: Vec<f32>,
    /// The same rows restricted to the VAE's channels.
    pub vae_rows: Vec<f32>,
    pub times: Vec<f64>,
    pub valid: Vec<bool>,
    pub windows: WindowSet,
    /// Mean |torque channel| over the run's raw samples, and their count.
    pub effort_sum: f64,
    pub effort_n: usize,
}

/// Synchronise a labelled run and cut it into windows (segment = run index).
pub fn prepare_run(
    profile: &Profile,
    run: &LabelledRun,
    segment: u32,
) -> Result<PreparedRun, RuntimeError> {
    let synced = sync_streams(profile, &run.streams)?;
    let (rows, times, valid) = (synced.rows, synced.times, synced.valid);
    let idx = profile.vae_channel_indices()?;
    let vae_rows: Vec<f32> = rows
        .chunks_exact(profile.s())
        .flat_map(|r| idx.iter().map(|&i| r[i]))
        .collect();
    let s = idx.len();
    let mut frames = StridedFrames::for_profile(profile);
    let mut windows = WindowSet::new(frames.window_len(), frames.max_frames(times.len()).max(1));
    let mut buf = vec![0.0f32; frames.window_len()];
    for (i, row) in vae_rows.chunks_exact(s).enumerate() {
        if frames.push_row(row, times[i], valid[i]) == Frame::Ready {
            frames.copy_window(&mut buf);
            let meta = WindowMeta {
                t_end: times[i],
                segment,
                reference: false,
            };
            // Sized by `max_frames` of the row count: a rejection is a bug, reported.
            windows.push(&buf, meta)?;
        }
    }
    let mut effort_sum = 0.0;
    let mut effort_n = 0usize;
    let torque: Vec<usize> = profile
        .sources
        .torque_channels
        .iter()
        .map(|c| profile.channel_index(c))
        .collect::<Result<_, _>>()?;
    if let Some(&first) = torque.first() {
        // Per raw sample of the first torque channel, mean |value| over the torque channels
        // sampled together (BorealTC: (|curL| + |curR|) / 2 on the same `pro` rows).
        for k in 0..run.streams[first].len() {
            let mut acc = 0.0;
            let mut m = 0;
            for &c in &torque {
                if let Some(&(_, v)) = run.streams[c].get(k) {
                    acc += (v as f64).abs();
                    m += 1;
                }
            }
            if m > 0 {
                effort_sum += acc / m as f64;
                effort_n += 1;
            }
        }
    }
    Ok(PreparedRun {
        terrain: run.terrain.clone(),
        run: run.run.clone(),
        rows,
        vae_rows,
        times,
        valid,
        windows,
        effort_sum,
        effort_n,
    })
}

/// Scores of every run (one `Vec<f32>` per run, trailing minimum applied).
type RunScores = Vec<Vec<f32>>;

/// Run the protocol. `progress(done, total)` is called after every training step.
pub fn evaluate(
    profile: &Profile,
    runs: &[PreparedRun],
    cfg: &EvalConfig,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<EvalReport, RuntimeError> {
    let missing: Vec<&String> = cfg
        .order
        .iter()
        .filter(|t| !runs.iter().any(|r| &r.terrain == *t))
        .collect();
    if let Some(t) = missing.first() {
        return Err(RuntimeError::Eval {
            reason: format!("terrain `{t}` has no runs"),
        });
    }
    if !cfg.order.contains(&cfg.reference) {
        return Err(RuntimeError::Eval {
            reason: format!("reference terrain `{}` is not in --order", cfg.reference),
        });
    }
    if cfg.base == 0 || cfg.base > cfg.order.len() {
        return Err(RuntimeError::Eval {
            reason: format!("--base {} must be in 1..={}", cfg.base, cfg.order.len()),
        });
    }
    let in_order: Vec<usize> = (0..runs.len())
        .filter(|&i| cfg.order.contains(&runs[i].terrain))
        .collect();
    let mut steps_scores: Vec<RunScores> = Vec::new();
    match cfg.source {
        SourceKind::Vae => {
            vae_protocol(profile, runs, &in_order, cfg, progress, &mut steps_scores)?
        }
        other => {
            let scores = baseline_scores(profile, runs, &in_order, cfg, other)?;
            // Baselines do not learn: every continual step sees the same scores.
            for _ in 0..=(cfg.order.len() - cfg.base) {
                steps_scores.push(scores.clone());
            }
        }
    }
    Ok(summarise(runs, &in_order, cfg, &steps_scores))
}

fn vae_protocol(
    profile: &Profile,
    runs: &[PreparedRun],
    in_order: &[usize],
    cfg: &EvalConfig,
    progress: &mut dyn FnMut(u64, u64),
    steps_scores: &mut Vec<RunScores>,
) -> Result<(), RuntimeError> {
    let s = profile.vae_s();
    let terrain_set = |terrains: &[String]| {
        let sel: Vec<&PreparedRun> = in_order
            .iter()
            .map(|&i| &runs[i])
            .filter(|r| terrains.contains(&r.terrain))
            .collect();
        concat_windows(profile, &sel)
    };
    let base_terrains = &cfg.order[..cfg.base];
    let base_set = terrain_set(base_terrains)?;
    let max_job = in_order
        .iter()
        .map(|&i| runs[i].windows.len())
        .sum::<usize>()
        .max(1);
    // Offline: use both cores for the training step (bit-identical to one thread).
    let mut learner = VaeLearner::with_threads(profile, max_job, cfg.seed, 2)?;
    // Channel statistics from the base terrains' rows, frozen after base training.
    let mut norm = RunningNorm::new(s);
    for &i in in_order {
        let r = &runs[i];
        if base_terrains.contains(&r.terrain) {
            for (k, row) in r.vae_rows.chunks_exact(s).enumerate() {
                if r.valid[k] {
                    norm.update(row);
                }
            }
        }
    }
    norm.freeze();
    learner.set_norm(&norm);

    // Steps per job, as the learner batches (online batches carry replayed windows).
    let mut total = job_steps(&profile.vae, Phase::Base, base_set.len(), false);
    for t in &cfg.order[cfg.base..] {
        let n: usize = in_order
            .iter()
            .filter(|&&i| &runs[i].terrain == t)
            .map(|&i| runs[i].windows.len())
            .sum();
        total += job_steps(&profile.vae, Phase::Online, n, true);
    }
    let mut done = 0u64;
    let report = learner.learn(&base_set, Phase::Base)?;
    done += report.steps;
    progress(done, total);
    drop(base_set);
    // `P_A` from the reference terrain's windows; the learner keeps them and (profile
    // `refresh_reference`) re-encodes them after every online job, as on the robot.
    learner.set_reference_from(&terrain_set(std::slice::from_ref(&cfg.reference))?)?;
    steps_scores.push(score_all(profile, &mut learner, runs, in_order)?);
    for t in &cfg.order[cfg.base..] {
        let set = terrain_set(std::slice::from_ref(t))?;
        let report = learner.learn(&set, Phase::Online)?;
        done += report.steps;
        progress(done, total);
        steps_scores.push(score_all(profile, &mut learner, runs, in_order)?);
    }
    Ok(())
}

/// The windows of `runs`, in order, in one set (a training job or the reference terrain).
pub fn concat_windows(profile: &Profile, runs: &[&PreparedRun]) -> Result<WindowSet, RuntimeError> {
    let n: usize = runs.iter().map(|r| r.windows.len()).sum();
    let mut set = WindowSet::new(profile.w() * profile.vae_s(), n.max(1));
    for r in runs {
        set.extend_from(&r.windows)?;
    }
    Ok(set)
}

fn score_all(
    profile: &Profile,
    learner: &mut VaeLearner,
    runs: &[PreparedRun],
    in_order: &[usize],
) -> Result<RunScores, RuntimeError> {
    let latent = learner.shape().latent;
    let reference = learner.reference().cloned().ok_or(RuntimeError::Eval {
        reason: "no reference latent: the reference terrain has no windows".into(),
    })?;
    let mut mu = vec![0.0; latent];
    let mut out = Vec::with_capacity(in_order.len());
    for &i in in_order {
        let r = &runs[i];
        let mut tmin = TrailingMin::for_profile(profile)?;
        let mut scores = Vec::with_capacity(r.windows.len());
        for k in 0..r.windows.len() {
            learner.encode(r.windows.window(k), &mut mu)?;
            let raw = reference.score(&profile.score, &mu).unwrap_or(f32::NAN);
            scores.push(tmin.push(r.windows.meta(k).t_end, raw));
        }
        out.push(scores);
    }
    Ok(out)
}

fn baseline_scores(
    profile: &Profile,
    runs: &[PreparedRun],
    in_order: &[usize],
    cfg: &EvalConfig,
    kind: SourceKind,
) -> Result<RunScores, RuntimeError> {
    let mut source: Box<dyn ScoreSource> = match kind {
        SourceKind::Vibration => Box::new(VibrationSource::new(profile)?),
        SourceKind::Torque => Box::new(TorqueSource::new(profile)?),
        SourceKind::Traction => Box::new(TractionSource::new(profile)?),
        SourceKind::Vae => unreachable!("handled by vae_protocol"),
    };
    let s = profile.s();
    // Costs with their times, per run.
    let costs: Vec<Vec<(f64, f32)>> = in_order
        .iter()
        .map(|&i| {
            let r = &runs[i];
            source.reset();
            let mut out = Vec::new();
            for (k, row) in r.rows.chunks_exact(s).enumerate() {
                if !r.valid[k] {
                    source.reset();
                    continue;
                }
                if let Some(c) = source.push_row(r.times[k], row) {
                    out.push((r.times[k], c));
                }
            }
            out
        })
        .collect();
    let reference: Vec<f32> = in_order
        .iter()
        .zip(&costs)
        .filter(|(&i, _)| runs[i].terrain == cfg.reference)
        .flat_map(|(_, c)| c.iter().map(|&(_, v)| v))
        .collect();
    let calib = CostCalibration::fit(&reference)?;
    costs
        .iter()
        .map(|c| {
            let mut tmin = TrailingMin::for_profile(profile)?;
            Ok(c.iter()
                .map(|&(t, v)| tmin.push(t, calib.score(v)))
                .collect())
        })
        .collect()
}

fn summarise(
    runs: &[PreparedRun],
    in_order: &[usize],
    cfg: &EvalConfig,
    steps: &[RunScores],
) -> EvalReport {
    let terrain_scores = |step: &RunScores, t: &str| -> Vec<f32> {
        in_order
            .iter()
            .zip(step)
            .filter(|(&i, _)| runs[i].terrain == t)
            .flat_map(|(_, s)| s.iter().copied())
            .collect()
    };
    let final_step = steps.last().expect("at least the base step");
    let mut terrains = BTreeMap::new();
    let mut means = Vec::new();
    let mut efforts = Vec::new();
    let mut finals = Vec::new();
    for t in &cfg.order {
        let sc = terrain_scores(final_step, t);
        let (mean, std) = metrics::mean_std(&sc);
        let (mean, std) = (f64::from(mean), f64::from(std));
        let (sum, n): (f64, usize) = in_order
            .iter()
            .filter(|&&i| &runs[i].terrain == t)
            .fold((0.0, 0), |(s, n), &i| {
                (s + runs[i].effort_sum, n + runs[i].effort_n)
            });
        let measured = if n > 0 { sum / n as f64 } else { f64::NAN };
        let effort = cfg
            .effort
            .as_ref()
            .map_or(measured, |e| e.get(t).copied().unwrap_or(f64::NAN));
        terrains.insert(
            t.clone(),
            TerrainSummary {
                mean,
                std,
                n: sc.len(),
                effort,
            },
        );
        means.push(mean as f32);
        efforts.push(-effort as f32);
        finals.push(sc);
    }
    let refs: Vec<&[f32]> = finals.iter().map(|v| v.as_slice()).collect();
    let final_scores = cfg
        .order
        .iter()
        .cloned()
        .zip(finals.iter().cloned())
        .collect();
    let pairwise_overlap = f64::from(metrics::pairwise_overlap(&refs));
    let per_run: Vec<&[f32]> = final_step
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| s.as_slice())
        .collect();
    let average_range = f64::from(metrics::average_range(&per_run));
    // First = the step right after the terrain was learned (base terrains: step 0).
    let mut first = Vec::new();
    let mut last = Vec::new();
    for (k, t) in cfg.order.iter().enumerate() {
        let learned_at = if k < cfg.base {
            0
        } else {
            (k + 1 - cfg.base).min(steps.len() - 1)
        };
        first.push(metrics::mean_std(&terrain_scores(&steps[learned_at], t)));
        last.push(metrics::mean_std(&terrain_scores(final_step, t)));
    }
    let stability = f64::from(metrics::stability(&first, &last));
    let pearson_effort = f64::from(metrics::pearson(&means, &efforts));
    let steps_json = steps
        .iter()
        .map(|step| {
            cfg.order
                .iter()
                .map(|t| {
                    (
                        t.clone(),
                        f64::from(metrics::mean_std(&terrain_scores(step, t)).0),
                    )
                })
                .collect()
        })
        .collect();
    EvalReport {
        source: cfg.source.name().to_string(),
        terrains,
        pairwise_overlap,
        average_range,
        stability,
        pearson_effort,
        steps: steps_json,
        final_scores,
    }
}
