//! The vision evaluation (`cotrate eval`; paper, "Experimental Settings" and Table I's 2-D
//! mIoU, "Continual Terrain Learning"'s replay ablation) on simulated `continual` worlds.
//!
//! 1. Simulate the training world (seed `S`) and the test world (seed `S + 1000`); for
//!    `zero-shot` also the other robot's training world (seed `S`).
//! 2. Replay the training log through the executive with vision on, exactly as `cotrate run
//!    --model` does (VAE scores -> footprints -> masks), recording every finished keyframe
//!    with its `T_V` and the terrain block (increment) it was taken in; for `wvn-traction`
//!    once more with the traction score labelling the footprints, for `zero-shot` the other
//!    robot's log with its own profile.
//! 3. Train each [`Method`] on those frames in order and score it on the test frames
//!    ([`TestSet`]) after every increment (forgetting curve) and at the end (per-terrain IoU).
//! 4. Write `eval.json`, `forgetting.png` and `ratings.png` (each test terrain's mean
//!    prediction after every increment, a panel per method); hand each method's trained
//!    head back ([`Evaluated`]) for the navigation drives ([`crate::eval::learned`]).
//!
//! The schedule is shortened for a short log ([`eval_profile`]): base training of the VAE at
//! 80 % of the reference block, the reference interval its first 75 %, online jobs every
//! 10 % of the log, keyframes every 0.25 s (64 kept), `t_b` scaled to the keyframes of a
//! terrain block, the score window no longer than half a block ([`fit_score_window`]).
//! Everything else is the bundled profile's (its `[vision]` section: the settings measured on
//! the tuning seeds, BENCHMARKS.md "Table I and ablations").

pub mod augmented;
pub mod fidelity;
pub mod methods;
pub mod overlay;
pub mod probe;
pub mod test_set;
pub mod variant;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use cotrate_adapters::bulk_reader::{BulkKind, BulkReader};
use cotrate_adapters::cdr;
use cotrate_adapters::image_decode::{decode_image, Rgb8Frame};
use cotrate_adapters::labelled_log::read_terrain_ids;
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::ros2_msgs::sensor_msgs::Image;
use cotrate_backbone::Backbone;
use cotrate_core::profile::Profile;
use cotrate_core::vision::predictor::{Predictor, TravPredictor};
use cotrate_core::vision::HeadShape;
use cotrate_sim::scenario::continual_blocks;
use cotrate_sim::terrain::TERRAINS;
use cotrate_sim::{Robot, Scenario, SimConfig};

pub use methods::{ForgettingPoint, FrameSet, Method, MethodResult, TrainFrame};
pub use test_set::TestSet;
pub use variant::{FrameKey, Variant};

use cotrate_runtime::executive::labels::LabelSource;
use cotrate_runtime::executive::ExecutiveConfig;
use cotrate_runtime::replay::{run_log, RunOptions};
use cotrate_runtime::vision_group::load_backbone;
use cotrate_runtime::RuntimeError;

/// Default log length (s): one robot's eval takes a few minutes on 2 cores in release.
pub const DEFAULT_SECONDS: f64 = 160.0;
/// Camera rate of the evaluation logs (Hz).
pub const CAMERA_HZ: f64 = 4.0;
/// Every this many test camera frames is scored.
pub const TEST_STRIDE: usize = 2;

/// What `cotrate eval` was asked.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    pub robot: Robot,
    pub seed: u64,
    pub out_dir: PathBuf,
    pub methods: Vec<Method>,
    /// Rows of an ablation, trained after `methods` ([`Variant`]; empty for `cotrate eval`).
    pub variants: Vec<Variant>,
    pub model: PathBuf,
    pub seconds: f64,
    /// `[vision]` overrides `key = value` (values as JSON: `replay_interval=5`), applied
    /// after the evaluation schedule (tuning runs; the defaults are the reported ones).
    pub vision: Vec<(String, String)>,
    /// Keep `DIR/train.mcap` and `DIR/test.mcap`, and reuse them when they are there
    /// (same robot, seed and length: the caller's responsibility).
    pub keep_logs: bool,
    /// A folder of real camera frames (PNG) to run through the trained `cotrate` head
    /// (qualitative): `DIR/real_frames.png`.
    pub real_images: Option<PathBuf>,
    /// Each method is trained this many times from differently seeded heads (the first
    /// with the run's seed); its 2-D keys are the means ([`methods::Training::run`]).
    pub head_seeds: usize,
}

/// `eval.json`.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub robot: String,
    pub seed: u64,
    pub backbone: String,
    pub methods: BTreeMap<String, MethodResult>,
    pub timing: BTreeMap<String, f64>,
    pub train_frames: usize,
    pub test_frames: usize,
    pub seconds: f64,
    /// The `[vision]` settings the methods ran with.
    pub vision: cotrate_core::vision::VisionConfig,
    /// Diagnostics per terrain increment: mean `T_V` over the labelled patches of its
    /// training keyframes, the fraction of patches labelled, and the simulator's
    /// ground-truth effort of the terrain (min-max normalised power; `T_V` should fall as it
    /// rises).
    pub labels_per_increment: BTreeMap<String, IncrementLabels>,
    /// Nearest-centroid accuracy and mask precision / recall of the features
    /// ([`probe::probe`]).
    pub probe: probe::ProbeReport,
    /// [`methods::terrain_mean_fit`] of the VAE-labelled training keyframes: the `train_fit`
    /// a head reaches that predicts each patch's terrain label mean exactly.
    pub train_fit_terrain_means: [f64; 2],
}

/// What [`evaluate`] gives back: the report (also in `eval.json`) and each method's final
/// head, by method name.
pub struct Evaluated {
    pub report: EvalReport,
    pub heads: BTreeMap<String, Predictor>,
}

/// The robot `zero-shot` takes its head from.
pub fn other_robot(robot: Robot) -> Robot {
    match robot {
        Robot::Spot => Robot::Husky,
        Robot::Husky => Robot::Spot,
    }
}

/// See [`EvalReport::labels_per_increment`].
#[derive(Debug, Clone, Serialize)]
pub struct IncrementLabels {
    pub index: usize,
    pub frames: usize,
    pub mean_t_v: f64,
    pub labelled_fraction: f64,
    pub gt_effort: f64,
}

/// The bundled profile of `robot` with the schedule shortened for a `seconds` log (see the
/// module docs).
pub fn eval_profile(robot: Robot, seconds: f64) -> Result<Profile, RuntimeError> {
    let name = match robot {
        Robot::Spot => "spot-sim",
        Robot::Husky => "husky-sim",
    };
    let mut p = load_profile(name)?;
    let reference = continual_blocks(seconds)[0];
    p.schedule.base_train_s = 0.8 * reference;
    p.schedule.reference_start_s = 0.0;
    p.schedule.reference_end_s = 0.75 * reference;
    p.schedule.online_period_s = (0.1 * seconds).max(5.0);
    fit_score_window(&mut p, continual_blocks(seconds)[1]);
    p.vision.keyframe_spacing_s = 0.25;
    // 0.25 s spacing: room for the 10 s label horizon and a job in flight.
    p.vision.keyframe_capacity = 64;
    // t_b (a deviation from the paper's 100 iterations, which come with thousands of steps
    // per terrain): a terrain block of this log gives about `keyframes / 2` steps per pass,
    // and `t_b` = keyframes / 5 updates `B^R` about 2.5 times per pass over a terrain (5 for
    // a 120 s log; with 100, B^R was filled once, after the 9th terrain).
    let keyframes_per_block = continual_blocks(seconds)[1] / p.vision.keyframe_spacing_s;
    p.vision.replay_interval = ((keyframes_per_block / 5.0).round() as usize).max(1);
    p.validate()?;
    Ok(p)
}

/// Shrinks the score window (W rows plus the trailing minimum) to half a terrain block when
/// it is longer: otherwise no score of a block comes from that block's terrain alone. Husky's
/// paper window (W = 1000 rows = 10 s, trailing minimum 10 s) against the 8 s blocks of a
/// 160 s log labelled every block with a mixture of its predecessors (mean `T_V` 0.84-0.98
/// on husky 1 and 7); it becomes 2 s + 2 s there. Spot's (1 s + 2.5 s) fits and is kept.
/// W stays at least the kernel support and the stride at most W.
pub fn fit_score_window(p: &mut Profile, block_s: f64) {
    let span = p.window.rows as f64 / p.window.base_rate_hz + p.trailing_min_s;
    if span <= 0.5 * block_s {
        return;
    }
    let f = 0.5 * block_s / span;
    let support = p.vae.kernels[0] + p.vae.kernels[1] - 1;
    p.window.rows = ((p.window.rows as f64 * f).round() as usize).max(support);
    p.window.stride = p.window.stride.min(p.window.rows);
    p.trailing_min_s *= f;
}

/// Applies `key = value` overrides (JSON values) to `profile`, validated (a rejected one leaves
/// it as it was). A key without a dot names a `[vision]` setting; a dotted key (`score.scale`,
/// `plan.w_trav`) a setting of that profile section; `profile.KEY` a top-level setting
/// (`profile.vae_channels`).
pub fn override_profile(
    profile: &mut Profile,
    overrides: &[(String, String)],
) -> Result<(), RuntimeError> {
    let bad = |reason: String| RuntimeError::Eval { reason };
    let mut v = serde_json::to_value(&*profile).map_err(|e| bad(e.to_string()))?;
    for (key, value) in overrides {
        let (path, name): (Vec<&str>, String) = match key.strip_prefix("profile.") {
            Some(top) => (vec![top], key.clone()),
            None if key.contains('.') => (key.split('.').collect(), key.clone()),
            None => (vec!["vision", key.as_str()], format!("vision.{key}")),
        };
        let mut slot = &mut v;
        for part in &path {
            slot = slot
                .get_mut(*part)
                .ok_or_else(|| bad(format!("no profile setting `{name}`")))?;
        }
        *slot = serde_json::from_str(value).map_err(|e| bad(format!("{name} = {value}: {e}")))?;
    }
    let changed: Profile = serde_json::from_value(v).map_err(|e| bad(e.to_string()))?;
    changed.validate()?;
    *profile = changed;
    Ok(())
}

/// [`EvalReport::labels_per_increment`] of `frames`.
fn labels_per_increment(
    effort: &[f64],
    frames: &[TrainFrame],
) -> BTreeMap<String, IncrementLabels> {
    let mut out = BTreeMap::new();
    for (k, t) in TERRAINS.iter().enumerate() {
        let (mut n, mut sum, mut labelled, mut patches) = (0, 0.0, 0usize, 0usize);
        for f in frames.iter().filter(|f| f.increment == k) {
            n += 1;
            patches += f.frame.t_v.len();
            for v in f.frame.t_v.iter().filter(|v| v.is_finite()) {
                sum += f64::from(*v);
                labelled += 1;
            }
        }
        out.insert(
            t.name.to_string(),
            IncrementLabels {
                index: k,
                frames: n,
                mean_t_v: sum / labelled.max(1) as f64,
                labelled_fraction: labelled as f64 / patches.max(1) as f64,
                gt_effort: effort.get(k).copied().unwrap_or(f64::NAN),
            },
        );
    }
    out
}

/// The increment of a frame at `stamp` (s): the furthest field of the continual course the
/// robot has reached by then (`ids`: `/gt/terrain_id` as `(log time ns, id)`, time order).
/// The fields are visited in terrain-id order, so the robot reaches field `k + 1` when it
/// first stands on terrain `k + 1` after field `k`; a decoration disc it brushes (another
/// terrain, never `k + 1`) does not move it on. A robot running late on the schedule
/// ([`continual_blocks`]) still gets each frame into the increment of the field it is in, not
/// of the block the clock is in.
fn increment_at(ids: &[(u64, u8)], stamp: f64) -> usize {
    let ns = (stamp * 1e9).max(0.0) as u64;
    let mut field = 0usize;
    for &(_, id) in ids.iter().take_while(|&&(t, _)| t <= ns) {
        if id as usize == field + 1 {
            field += 1;
        }
    }
    field.min(TERRAINS.len() - 1)
}

/// Runs the whole evaluation; `progress(stage, fraction)`.
pub fn evaluate(
    opts: &EvalOptions,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Evaluated, RuntimeError> {
    let mut timing = BTreeMap::new();
    let start = Instant::now();
    std::fs::create_dir_all(&opts.out_dir).map_err(|e| RuntimeError::Io {
        path: opts.out_dir.clone(),
        source: e,
    })?;
    let mut profile = eval_profile(opts.robot, opts.seconds)?;
    override_profile(&mut profile, &opts.vision)?;
    let runs = variants(opts)?;
    let other = other_robot(opts.robot);
    let mut logs = vec![
        (opts.out_dir.join("train.mcap"), opts.robot, opts.seed),
        (opts.out_dir.join("test.mcap"), opts.robot, opts.seed + 1000),
    ];
    if runs.iter().any(|r| r.key().other_robot) {
        let path = opts.out_dir.join(format!("train-{}.mcap", other.name()));
        logs.push((path, other, opts.seed));
    }
    for (path, robot, seed) in &logs {
        if opts.keep_logs && path.exists() {
            continue;
        }
        let cfg = SimConfig {
            robot: *robot,
            scenario: Scenario::Continual,
            seconds: opts.seconds,
            seed: *seed,
            camera_hz: CAMERA_HZ,
            ..SimConfig::default()
        };
        cotrate_sim::simulate(&cfg, path, &mut |f| progress("simulate", f)).map_err(|e| {
            RuntimeError::Eval {
                reason: format!("simulating {}: {e}", path.display()),
            }
        })?;
    }
    timing.insert("simulate_s".into(), start.elapsed().as_secs_f64());

    // The keyframes of every variant: this robot's VAE-labelled set first (the probe and
    // the label diagnostics read it), then each other label source, mask setting or world
    // once, in the order the variants ask for them.
    let other_profile = eval_profile(other, opts.seconds)?;
    let mut keys = vec![FrameKey::vae()];
    for r in &runs {
        if !keys.contains(&r.key()) {
            keys.push(r.key());
        }
    }
    let mut sets = Vec::with_capacity(keys.len());
    for key in keys {
        let t = Instant::now();
        let mut p = if key.other_robot {
            other_profile.clone()
        } else {
            profile.clone()
        };
        override_profile(&mut p, &key.vision)?;
        let log = &logs[if key.other_robot { 2 } else { 0 }].0;
        let what = format!("train log ({})", key.timing_key());
        let frames = training_frames(&p, log, opts, key.labels, &mut |f| progress(&what, f))?;
        timing.insert(key.timing_key(), t.elapsed().as_secs_f64());
        sets.push(KeyFrames {
            key,
            profile: p,
            frames,
            stats: fidelity::LabelStats::from_frames(&[], &BTreeMap::new()),
        });
    }

    let t = Instant::now();
    let mut backbone = load_backbone(&profile, &opts.model)?;
    let (gh, gw) = backbone.grid();
    let shape = HeadShape::new(&profile.vision, [gh, gw], backbone.dim())?;
    let mut overlay_frames = Vec::new();
    let mut test = read_test_set(
        &profile,
        &logs[1].0,
        &mut backbone,
        shape,
        &mut overlay_frames,
        &mut |f| progress("test log", f),
    )?;
    timing.insert("test_features_s".into(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let gts = probe::gt_patch_grids(&logs[0].0, [gh, gw])?;
    let probe = probe::probe(shape, backbone.model_dim(), &sets[0].frames, &gts, &test);
    timing.insert("probe_s".into(), t.elapsed().as_secs_f64());
    let other_gts = match logs.get(2) {
        Some((log, _, _)) => probe::gt_patch_grids(log, [gh, gw])?,
        None => BTreeMap::new(),
    };
    let t = Instant::now();
    for set in &mut sets {
        let log = &logs[if set.key.other_robot { 2 } else { 0 }].0;
        let v = &set.profile.vision;
        let (copies, strength) = (v.augment_copies, v.augment_strength);
        if let Some(cam) = set.profile.camera.as_ref().map(|c| c.image_topic.clone()) {
            let frames = &mut set.frames;
            augmented::augment_frames(
                log,
                &cam,
                &mut backbone,
                frames,
                copies,
                strength,
                opts.seed,
            )?;
        }
        // The labels each frame set trains towards, per ground-truth terrain.
        let gts = if set.key.other_robot {
            &other_gts
        } else {
            &gts
        };
        set.stats = fidelity::LabelStats::from_frames(&set.frames, gts);
    }
    timing.insert("augment_s".into(), t.elapsed().as_secs_f64());
    let (_, effort) = cotrate_sim::effort::effort_table(opts.robot);
    let truth: Vec<f64> = effort.iter().map(|u| 1.0 - u).collect();

    let names: Vec<String> = TERRAINS.iter().map(|t| t.name.to_string()).collect();
    let mut methods = BTreeMap::new();
    let mut heads = BTreeMap::new();
    for (i, run) in runs.iter().enumerate() {
        let t = Instant::now();
        progress(&run.name, i as f64 / runs.len() as f64);
        let set = sets
            .iter()
            .find(|s| s.key == run.key())
            .expect("every variant's keyframes were made");
        let mut p = set.profile.clone();
        override_profile(&mut p, &run.head)?;
        // A variant may change the head's layers and loss, not what the test set holds.
        let run_shape = HeadShape::new(&p.vision, [gh, gw], backbone.dim())?;
        if run_shape.label_scale != shape.label_scale {
            return Err(RuntimeError::Eval {
                reason: format!("{}: the head's label grid differs", run.name),
            });
        }
        let training = methods::Training {
            method: run.method,
            cfg: &p.vision,
            shape: run_shape,
            frames: &set.frames,
            names: &names,
            labels: &set.stats,
            test_labels: if set.key.other_robot {
                &sets[0].stats
            } else {
                &set.stats
            },
            truth: &truth,
            gts: if set.key.other_robot {
                &other_gts
            } else {
                &gts
            },
        };
        let (r, mut predictor) = training.run(&mut test, opts.seed, opts.head_seeds)?;
        timing.insert(format!("{}_s", run.name), t.elapsed().as_secs_f64());
        methods.insert(run.name.clone(), r);
        if *run == Variant::of(Method::Cotrate) {
            if let Some(dir) = &opts.real_images {
                write_real_overlays(dir, &opts.out_dir, &mut backbone, &mut predictor)?;
            }
        }
        heads.insert(run.name.clone(), predictor);
    }
    let frames = &sets[0].frames;
    write_test_overlays(opts, &test, &overlay_frames, &mut heads)?;
    timing.insert("wall_s".into(), start.elapsed().as_secs_f64());
    let report = EvalReport {
        robot: opts.robot.name().to_string(),
        seed: opts.seed,
        backbone: opts.model.display().to_string(),
        methods,
        timing,
        train_frames: frames.len(),
        test_frames: test.frames(),
        seconds: opts.seconds,
        vision: profile.vision.clone(),
        labels_per_increment: labels_per_increment(&effort, frames),
        probe,
        train_fit_terrain_means: methods::terrain_mean_fit(frames, &gts, &sets[0].stats),
    };
    write_outputs(opts, &report)?;
    for (path, _, _) in logs.iter().filter(|_| !opts.keep_logs) {
        let _ = std::fs::remove_file(path);
    }
    Ok(Evaluated { report, heads })
}

/// `eval.json` and `forgetting.png` into the output directory.
fn write_outputs(opts: &EvalOptions, report: &EvalReport) -> Result<(), RuntimeError> {
    let json = opts.out_dir.join("eval.json");
    let text = serde_json::to_string_pretty(report).map_err(|e| RuntimeError::Eval {
        reason: format!("eval.json: {e}"),
    })?;
    std::fs::write(&json, text).map_err(|e| RuntimeError::Io {
        path: json.clone(),
        source: e,
    })?;
    // The x axis: the increments of the longest curve (joint and the others share them).
    let axis: Vec<String> = report
        .methods
        .values()
        .max_by_key(|m| m.forgetting.len())
        .map(|m| m.forgetting.iter().map(|p| p.after.clone()).collect())
        .unwrap_or_default();
    let curve = |f: fn(&ForgettingPoint) -> f64| -> Vec<(String, Vec<f64>)> {
        report
            .methods
            .iter()
            .map(|(n, m)| (n.clone(), m.forgetting.iter().map(f).collect()))
            .collect()
    };
    let (miou, band) = (curve(|p| p.miou_2d), curve(|p| p.miou_2d_label_band));
    // Per method, each test terrain's mean prediction after each increment, and its label.
    let mut levels = Vec::new();
    let panels: Vec<(String, crate::plot::Series)> = report
        .methods
        .iter()
        .map(|(n, m)| {
            let rating = |p: &ForgettingPoint, t: &str| {
                p.prediction_mean.get(t).copied().unwrap_or(f64::NAN)
            };
            let terrains: Vec<&String> = m
                .forgetting
                .last()
                .map(|p| p.prediction_mean.keys().collect())
                .unwrap_or_default();
            levels.push(
                terrains
                    .iter()
                    .map(|t| {
                        let f = m.fidelity.label_fidelity.get(*t);
                        f.map_or(f64::NAN, |f| f.label_mean)
                    })
                    .collect(),
            );
            let lines = terrains
                .iter()
                .map(|t| {
                    let ys = m.forgetting.iter().map(|p| rating(p, t)).collect();
                    ((*t).clone(), ys)
                })
                .collect();
            (n.clone(), lines)
        })
        .collect();
    let title = format!("{} seed {}", report.robot, report.seed);
    crate::plot::forgetting_figure(
        &opts.out_dir.join("forgetting.png"),
        &title,
        &axis,
        [&miou, &band],
        &panels,
        &levels,
    )?;
    crate::plot::terrain_ratings(&opts.out_dir.join("ratings.png"), &axis, &panels)
}

/// One set of training keyframes ([`FrameKey`]) with the profile that made it and its
/// label statistics.
struct KeyFrames {
    key: FrameKey,
    profile: Profile,
    frames: Vec<TrainFrame>,
    stats: fidelity::LabelStats,
}

/// `opts.methods` as variants, then `opts.variants`; names must be unique.
fn variants(opts: &EvalOptions) -> Result<Vec<Variant>, RuntimeError> {
    let runs: Vec<Variant> = opts
        .methods
        .iter()
        .map(|&m| Variant::of(m))
        .chain(opts.variants.iter().cloned())
        .collect();
    for (i, r) in runs.iter().enumerate() {
        if runs[..i].iter().any(|o| o.name == r.name) {
            return Err(RuntimeError::Eval {
                reason: format!("method `{}` asked for twice", r.name),
            });
        }
    }
    Ok(runs)
}

/// Replays the training log as `run --model` does and keeps every finished keyframe.
fn training_frames(
    profile: &Profile,
    log: &Path,
    opts: &EvalOptions,
    labels: LabelSource,
    progress: &mut dyn FnMut(f64),
) -> Result<Vec<TrainFrame>, RuntimeError> {
    let run = RunOptions {
        exec: ExecutiveConfig {
            seed: opts.seed,
            vision_model: Some(opts.model.clone()),
            labels,
            ..ExecutiveConfig::default()
        },
        record_frames: true,
        ..RunOptions::default()
    };
    let report = run_log(profile, log, &run, progress)?;
    let ids = read_terrain_ids(log)?;
    Ok(report
        .frames
        .into_iter()
        .map(|(frame, reference)| TrainFrame {
            increment: increment_at(&ids, frame.stamp),
            frame,
            reference,
            augmented: Vec::new(),
        })
        .collect())
}

/// Test frames kept for the overlays: every this many scored test frames.
const OVERLAY_EVERY: usize = 60;

/// A test frame kept for the overlays: index in the test set, image, label ids per pixel.
type KeptFrame = (usize, Rgb8Frame, Vec<u8>);

/// `DIR/overlays.png`: the kept test frames with every method's traversability side by
/// side (columns in `heads`' order, named in `DIR/overlays.txt`).
fn write_test_overlays(
    opts: &EvalOptions,
    test: &TestSet,
    kept: &[KeptFrame],
    heads: &mut BTreeMap<String, Predictor>,
) -> Result<(), RuntimeError> {
    let Some(grid) = heads.values().next().map(|h| h.shape().label_grid()) else {
        return Ok(());
    };
    // values[frame][method]
    let mut values = vec![vec![vec![f32::NAN; grid[0] * grid[1]]; heads.len()]; kept.len()];
    for ((i, _, _), v) in kept.iter().zip(values.iter_mut()) {
        for (head, out) in heads.values_mut().zip(v.iter_mut()) {
            head.predict(test.features(*i), out)?;
        }
    }
    let frames: Vec<overlay::OverlayFrame> = kept
        .iter()
        .zip(&values)
        .map(|((_, rgb, ids), v)| overlay::OverlayFrame {
            width: rgb.width,
            height: rgb.height,
            rgb: &rgb.rgb,
            grid,
            predictions: v.iter().map(Vec::as_slice).collect(),
            terrain: Some(ids),
        })
        .collect();
    let scales = overlay::write_overlays(&opts.out_dir.join("overlays.png"), &frames, 320)?;
    let names: Vec<&str> = heads.keys().map(String::as_str).collect();
    write_scales(&opts.out_dir.join("overlays.txt"), &names, &scales)
}

/// The columns of an overlay PNG and their colour scales, beside it.
fn write_scales(path: &Path, names: &[&str], scales: &[[f32; 2]]) -> Result<(), RuntimeError> {
    let mut text = "columns: image, one traversability overlay per method, ground-truth terrains\n"
        .to_string();
    for (name, [lo, hi]) in names.iter().zip(scales) {
        text.push_str(&format!("{name}: red = {lo:.3}, green = {hi:.3}\n"));
    }
    std::fs::write(path, text).map_err(|e| RuntimeError::Io {
        path: path.to_path_buf(),
        source: e,
    })
}

/// `OUT/real_frames.png`: every PNG of `dir` through the backbone and `predictor`.
fn write_real_overlays(
    dir: &Path,
    out_dir: &Path,
    backbone: &mut Backbone,
    predictor: &mut Predictor,
) -> Result<(), RuntimeError> {
    let io = |path: &Path, e: std::io::Error| RuntimeError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    paths.sort();
    let grid = predictor.shape().label_grid();
    let mut features = vec![0.0; backbone.features_len()];
    let mut images = Vec::new();
    for p in &paths {
        let img = image::open(p)
            .map_err(|e| RuntimeError::Eval {
                reason: format!("{}: {e}", p.display()),
            })?
            .to_rgb8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        backbone.features_rgb8(w, h, img.as_raw(), &mut features)?;
        let mut v = vec![f32::NAN; grid[0] * grid[1]];
        predictor.predict(&features, &mut v)?;
        images.push((img, v));
    }
    let frames: Vec<overlay::OverlayFrame> = images
        .iter()
        .map(|(img, v)| overlay::OverlayFrame {
            width: img.width() as usize,
            height: img.height() as usize,
            rgb: img.as_raw(),
            grid,
            predictions: vec![v.as_slice()],
            terrain: None,
        })
        .collect();
    let scales = overlay::write_overlays(&out_dir.join("real_frames.png"), &frames, 320)?;
    write_scales(&out_dir.join("real_frames.txt"), &["cotrate"], &scales)
}

/// Backbone features and label grids of every [`TEST_STRIDE`]-th camera frame of the test
/// log; every [`OVERLAY_EVERY`]-th of those is also kept whole in `kept`.
fn read_test_set(
    profile: &Profile,
    log: &Path,
    backbone: &mut Backbone,
    shape: HeadShape,
    kept: &mut Vec<KeptFrame>,
    progress: &mut dyn FnMut(f64),
) -> Result<TestSet, RuntimeError> {
    let camera = profile.camera.as_ref().ok_or_else(|| RuntimeError::Eval {
        reason: "the profile has no camera".into(),
    })?;
    let topics = [
        (camera.image_topic.clone(), BulkKind::Image),
        ("/gt/terrain_label".to_string(), BulkKind::Image),
    ];
    let mut reader = BulkReader::open(log, &topics)?;
    let mut test = TestSet::new(shape);
    let mut rgb = Rgb8Frame::default();
    let mut label = Rgb8Frame::default();
    let mut features = vec![0.0; backbone.features_len()];
    let (mut images, mut have_rgb) = (0usize, false);
    while let Some(m) = reader.next()? {
        let msg: Image = cdr::decode(m.payload, "sensor_msgs/msg/Image")?;
        if m.topic == 0 {
            images += 1;
            have_rgb = images.is_multiple_of(TEST_STRIDE);
            if have_rgb {
                decode_image(&msg, &mut rgb)?;
            }
            continue;
        }
        if !have_rgb {
            continue;
        }
        have_rgb = false;
        // The label image is mono8 terrain ids: its "grey" channel is the id.
        decode_image(&msg, &mut label)?;
        backbone.features_rgb8(rgb.width, rgb.height, &rgb.rgb, &mut features)?;
        let ids: Vec<u8> = label.rgb.chunks_exact(3).map(|p| p[0]).collect();
        test.push(&features, &ids, label.width, label.height)?;
        if (test.frames() - 1).is_multiple_of(OVERLAY_EVERY) && ids.len() == rgb.width * rgb.height
        {
            kept.push((test.frames() - 1, rgb.clone(), ids));
        }
        if test.frames().is_multiple_of(16) {
            progress((test.frames() * TEST_STRIDE) as f64 / 1000.0);
        }
    }
    Ok(test)
}

#[cfg(test)]
mod tests {
    use super::{eval_profile, increment_at, override_profile, DEFAULT_SECONDS};
    use cotrate_adapters::profile::load_profile;
    use cotrate_sim::Robot;

    #[test]
    fn overrides_reach_vision_and_dotted_sections_and_reject_unknown_keys() {
        let mut p = load_profile("husky-sim").unwrap();
        let kv = |k: &str, v: &str| (k.to_string(), v.to_string());
        override_profile(
            &mut p,
            &[
                kv("head_epochs", "6"),
                kv("score.scale", "2.5"),
                kv("plan.w_trav", "4.0"),
                kv("profile.vae_channels", r#"["imu_az", "cmd_vx"]"#),
            ],
        )
        .unwrap();
        assert_eq!(
            p.vae_channels,
            Some(vec!["imu_az".to_string(), "cmd_vx".to_string()])
        );
        assert_eq!(p.vision.head_epochs, 6);
        assert_eq!(p.score.scale, 2.5);
        assert_eq!(p.plan.w_trav, 4.0);
        let before = p.clone();
        for bad in [
            kv("no_such_key", "1"),
            kv("score.no_such_key", "1"),
            kv("profile.no_such_key", "1"),
            kv("score.scale", "x"),
        ] {
            let e = override_profile(&mut p, &[bad.clone()])
                .unwrap_err()
                .to_string();
            assert!(e.contains(&bad.0), "{bad:?}: {e}");
        }
        // An invalid value is caught by the profile's own validation.
        assert!(override_profile(&mut p, &[kv("head_epochs", "0")]).is_err());
        assert_eq!(
            p, before,
            "a rejected override leaves the profile as it was"
        );
    }

    #[test]
    fn the_score_window_fits_in_half_a_terrain_block() {
        // 160 s: 8 s blocks. Husky's 10 s + 10 s becomes 2 s + 2 s; Spot's 1 s + 2.5 s stays.
        let husky = eval_profile(Robot::Husky, DEFAULT_SECONDS).unwrap();
        assert_eq!(husky.window.rows, 200);
        assert!((husky.trailing_min_s - 2.0).abs() < 1e-9);
        assert_eq!(husky.window.stride, 50);
        let spot = eval_profile(Robot::Spot, DEFAULT_SECONDS).unwrap();
        let shipped = load_profile("spot-sim").unwrap();
        assert_eq!(spot.window, shipped.window);
        assert_eq!(spot.trailing_min_s, shipped.trailing_min_s);
        // 600 s: 30 s blocks, 20 s > 15 s, shrunk by 0.75. 1000 s: 70 s blocks, kept.
        let long = eval_profile(Robot::Husky, 600.0).unwrap();
        assert_eq!(long.window.rows, 750);
        let longer = eval_profile(Robot::Husky, 1000.0).unwrap();
        assert_eq!(longer.window.rows, 1000);
        assert_eq!(longer.trailing_min_s, 10.0);
    }

    #[test]
    fn increments_follow_the_fields_reached_not_the_clock() {
        let s = 1_000_000_000u64;
        // Asphalt, then field 1 at 10 s, a decoration disc of terrain 7 at 12 s (ignored),
        // back on field 1, field 2 at 20 s.
        let ids = [(0, 0u8), (10 * s, 1), (12 * s, 7), (13 * s, 1), (20 * s, 2)];
        assert_eq!(increment_at(&ids, 5.0), 0);
        assert_eq!(increment_at(&ids, 10.0), 1);
        assert_eq!(increment_at(&ids, 12.5), 1);
        assert_eq!(increment_at(&ids, 19.9), 1);
        assert_eq!(increment_at(&ids, 25.0), 2);
        assert_eq!(increment_at(&[], 25.0), 0);
    }
}
