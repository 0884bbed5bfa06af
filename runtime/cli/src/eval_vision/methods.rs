//! The four continual-learning methods of the vision evaluation (paper, "Continual Terrain
//! Learning", the replay ablation): each trains a fresh head on the same finished keyframes
//! of the training log, in time order, and is scored on the test set after every terrain
//! increment.
//!
//! | method | training |
//! |---|---|
//! | `cotrate` | [`ReplayMode::Features`]: `B^R`, feature cut-mix, `L_replay` weight 20 |
//! | `no-replay` | [`ReplayMode::Off`]: the same head, one epoch, nothing against forgetting |
//! | `image-replay` | [`ReplayMode::Images`]: a bank of 5 past frames; two of them appended to each batch of two new frames (`vision.image_replay`) |
//! | `i-most` | [`ReplayMode::Imost`]: as `image-replay`, the bank's 5 frames chosen by I-MOST's incremental dynamic memory (Ma et al. 2024; [`cotrate_core::vision::imost`]) |
//! | `vae-replay` | [`ReplayMode::Generative`]: a VAE of past labelled patch features trained online, its samples pasted into unlabelled patches with their labels (Lee et al. 2025; [`cotrate_core::vision::feature_vae`]) |
//! | `wvn` | WVN as published (Frey et al. 2023; [`cotrate_core::vision::wvn`]): its MLP with reconstruction confidence on the backbone patches, trained on the footprint patches' traction labels (no masks), low-confidence patches masked |
//! | `joint` | every frame at once, shuffled, [`JOINT_EPOCHS`] epochs in batches of [`JOINT_BATCH`] (the paper's 30 and 16; upper bound), scored once at the end |
//! | `wvn-traction` | as `no-replay`, on keyframes labelled with the traction score in place of the VAE's (WVN's signal, [`cotrate_runtime::executive::labels`]) |
//! | `zero-shot` | as `cotrate`, on the *other* robot's continual world of the same seed (its profile and VAE), scored on this robot's test set in this robot's label bands |
//!
//! The online methods make `vision.head_epochs` passes over each increment's frames, one
//! step per two new frames (image replay's `paired` option: one per new frame).

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

use serde::Serialize;

use cotrate_core::metrics::pearson;
use cotrate_core::vision::learner::patch_of;
use cotrate_core::vision::predictor::{Predictor, TravPredictor, WvnPredictor};
use cotrate_core::vision::wvn::WvnConfig;
use cotrate_core::vision::{
    HeadLearner, HeadShape, LabelledFrame, Miou2d, ReplayMode, ReplayStats, VisionConfig,
};

use super::fidelity::{Fidelity, LabelStats};
use super::test_set::TestSet;
use cotrate_runtime::executive::labels::LabelSource;
use cotrate_runtime::RuntimeError;

/// Epochs of the joint upper bound (the paper's 30; never fewer than the online methods'
/// `vision.head_epochs`). It is trained once, on every increment's frames: it has no
/// increments to forget, so its forgetting curve is its final point.
pub const JOINT_EPOCHS: usize = 30;

/// Frames per step of the joint upper bound (the paper's 16; the online methods keep
/// `vision.batch`, the paper's 2).
pub const JOINT_BATCH: usize = 16;

/// A method of the evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Cotrate,
    NoReplay,
    ImageReplay,
    Imost,
    VaeReplay,
    Wvn,
    Joint,
    WvnTraction,
    ZeroShot,
}

/// The training keyframes a method learns from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameSet {
    /// This robot's world, VAE labels.
    Vae,
    /// This robot's world, traction labels.
    Traction,
    /// The other robot's world, its VAE's labels.
    OtherRobot,
}

impl Method {
    pub const ALL: [Method; 9] = [
        Method::Cotrate,
        Method::NoReplay,
        Method::ImageReplay,
        Method::Imost,
        Method::VaeReplay,
        Method::Wvn,
        Method::Joint,
        Method::WvnTraction,
        Method::ZeroShot,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Method::Cotrate => "cotrate",
            Method::NoReplay => "no-replay",
            Method::ImageReplay => "image-replay",
            Method::Imost => "i-most",
            Method::VaeReplay => "vae-replay",
            Method::Wvn => "wvn",
            Method::Joint => "joint",
            Method::WvnTraction => "wvn-traction",
            Method::ZeroShot => "zero-shot",
        }
    }

    /// The keyframes the method trains on.
    pub fn frames(self) -> FrameSet {
        match self {
            Method::WvnTraction | Method::Wvn => FrameSet::Traction,
            Method::ZeroShot => FrameSet::OtherRobot,
            _ => FrameSet::Vae,
        }
    }

    /// The score its keyframes are labelled with.
    pub fn label_source(self) -> LabelSource {
        match self.frames() {
            FrameSet::Traction => LabelSource::Traction,
            FrameSet::Vae | FrameSet::OtherRobot => LabelSource::Vae,
        }
    }

    pub fn parse(s: &str) -> Result<Method, RuntimeError> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| RuntimeError::Eval {
                reason: format!(
                    "unknown method `{s}` (cotrate, no-replay, image-replay, i-most, \
                     vae-replay, wvn, joint, wvn-traction, zero-shot)"
                ),
            })
    }
}

/// A finished keyframe of the training log with its terrain increment.
#[derive(Debug, Clone)]
pub struct TrainFrame {
    pub frame: LabelledFrame,
    pub reference: bool,
    /// Index of the continual block (terrain increment) the frame was taken in.
    pub increment: usize,
    /// Augmented copies (`vision.augment_copies`, [`super::augmented`]).
    pub augmented: Vec<LabelledFrame>,
}

impl TrainFrame {
    /// The version of the frame pass `e` trains on: copy `e mod (copies + 1)`, copy 0 the
    /// frame itself.
    pub fn pass(&self, e: usize) -> &LabelledFrame {
        match e % (self.augmented.len() + 1) {
            0 => &self.frame,
            k => &self.augmented[k - 1],
        }
    }
}

/// One point of a forgetting curve.
#[derive(Debug, Clone, Serialize)]
pub struct ForgettingPoint {
    pub after: String,
    pub miou_2d: f64,
    /// The 2-D mIoU in the bands of the method's labels ([`super::fidelity`]).
    pub miou_2d_label_band: f64,
    /// `mu_k` of the prediction over each test terrain at this point: whether a terrain's
    /// rating was never learned or learned and then lost.
    pub prediction_mean: BTreeMap<String, f64>,
}

/// What one method scored.
#[derive(Debug, Clone, Serialize)]
pub struct MethodResult {
    /// The mean over the head seeds of `miou_2d_runs`.
    pub miou_2d: f64,
    /// The 2-D mIoU of each head seed (one entry with `--head-seeds 1`).
    pub miou_2d_runs: Vec<f64>,
    pub iou_2d: BTreeMap<String, f64>,
    pub forgetting: Vec<ForgettingPoint>,
    pub train_steps: u64,
    /// Diagnostics: `[mu_k, s_k]` of the final prediction over each test terrain.
    pub prediction_mean_std: BTreeMap<String, [f64; 2]>,
    /// Mean alignment loss over the first and the last 10 % of the steps (online methods;
    /// the last joint run for `joint`).
    pub align_loss_first_last: [f64; 2],
    /// `B^T` / `B^R` counts of the first repeat (methods with feature replay).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayStats>,
    /// Bytes the method keeps against forgetting at the end of training (first repeat):
    /// `B^R` and `B^T` with their targets (`cotrate`), the image bank's frames (`image-replay`,
    /// `i-most`, with I-MOST's descriptors), the generative model's parameters and statistics
    /// (`vae-replay`); 0 for the methods that keep nothing.
    pub replay_bytes: usize,
    /// The label-band 2-D mIoU of each head seed.
    pub miou_2d_label_band_runs: Vec<f64>,
    /// How the first head fits its own training labels (every labelled patch of the
    /// training keyframes, [`train_fit`]): `[mean |prediction - T_V|, Pearson r]`. Against
    /// the test-world figures it tells an underfitting head from features that do not carry
    /// over to another world.
    pub train_fit: [f64; 2],
    /// Spearman, over the terrains, of the first head's mean prediction on its own training
    /// keyframes (per ground-truth terrain) against the terrain's label mean: the test-world
    /// `spearman_pred_label` without the change of world.
    pub train_spearman_pred_label: f64,
    /// Does the final head reproduce its labels ([`super::fidelity`]; means over the head
    /// seeds): `label_fidelity`, `spearman_pred_label`, `spearman_pred_truth`,
    /// `mae_pred_label`, `miou_2d_label_band`.
    #[serde(flatten)]
    pub fidelity: Fidelity,
}

/// What one method trains on: its settings, the head's shapes and the finished keyframes in
/// time order (`names[k]` is increment `k`'s terrain).
pub struct Training<'a> {
    pub method: Method,
    pub cfg: &'a VisionConfig,
    pub shape: HeadShape,
    pub frames: &'a [TrainFrame],
    pub names: &'a [String],
    /// The `T_V` statistics per terrain of `frames`: what the head trains towards (its
    /// training ranking is scored against them).
    pub labels: &'a LabelStats,
    /// The label bands the test world is scored in: `labels`, except for `zero-shot`, whose
    /// head learned the other robot's labels and is judged by this robot's.
    pub test_labels: &'a LabelStats,
    /// `1 - u` per terrain id (the simulator's effort table).
    pub truth: &'a [f64],
    /// Ground-truth majority terrain per patch of the training log's frames, by stamp (ms).
    pub gts: &'a BTreeMap<i64, Vec<u32>>,
}

impl Training<'_> {
    /// [`Training::run_once`] from `repeats` differently seeded heads ([`head_seed`]: the
    /// init, `F_A`'s samples, the image bank, the joint shuffle); the 2-D keys, per terrain
    /// and per increment, and the losses are the means over the repeats, `miou_2d_runs`
    /// lists each, the steps and prediction statistics are the first repeat's, as is the
    /// returned predictor. One repeat is exactly [`Training::run_once`].
    pub fn run(
        &self,
        test: &mut TestSet,
        seed: u64,
        repeats: usize,
    ) -> Result<(MethodResult, Predictor), RuntimeError> {
        let (mut first, predictor) = self.run_once(test, seed)?;
        let mut others = Vec::new();
        for r in 1..repeats {
            others.push(self.run_once(test, head_seed(seed, r))?.0);
        }
        let runs: Vec<&MethodResult> = std::iter::once(&first).chain(&others).collect();
        let mean = |v: &mut dyn Iterator<Item = f64>| {
            let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
            sum / n.max(1) as f64
        };
        let miou_2d_runs: Vec<f64> = runs.iter().map(|r| r.miou_2d).collect();
        let band_runs: Vec<f64> = runs.iter().map(|r| r.fidelity.miou_2d_label_band).collect();
        let fidelity: Vec<Fidelity> = runs.iter().map(|r| r.fidelity.clone()).collect();
        let miou_2d = mean(&mut miou_2d_runs.iter().copied());
        let iou_2d: BTreeMap<String, f64> = first
            .iou_2d
            .keys()
            .map(|k| {
                let v = mean(&mut runs.iter().filter_map(|r| r.iou_2d.get(k).copied()));
                (k.clone(), v)
            })
            .collect();
        let forgetting: Vec<(f64, f64, BTreeMap<String, f64>)> = (0..first.forgetting.len())
            .map(|i| {
                let points = || runs.iter().filter_map(|r| r.forgetting.get(i));
                let miou = mean(&mut points().map(|q| q.miou_2d));
                let band = mean(&mut points().map(|q| q.miou_2d_label_band));
                let means = first.forgetting[i]
                    .prediction_mean
                    .keys()
                    .map(|k| {
                        let v =
                            mean(&mut points().filter_map(|q| q.prediction_mean.get(k)).copied());
                        (k.clone(), v)
                    })
                    .collect();
                (miou, band, means)
            })
            .collect();
        let losses = [0, 1].map(|k| mean(&mut runs.iter().map(|r| r.align_loss_first_last[k])));
        first.miou_2d = miou_2d;
        first.miou_2d_runs = miou_2d_runs;
        first.iou_2d = iou_2d;
        first.miou_2d_label_band_runs = band_runs;
        first.fidelity = Fidelity::mean(&fidelity);
        for (p, (miou, band, means)) in first.forgetting.iter_mut().zip(forgetting) {
            p.miou_2d = miou;
            p.miou_2d_label_band = band;
            p.prediction_mean = means;
        }
        first.align_loss_first_last = losses;
        Ok((first, predictor))
    }

    /// Trains a head seeded `seed` on the frames and scores it on `test` after every
    /// increment; returns the result and the final predictor.
    fn run_once(
        &self,
        test: &mut TestSet,
        seed: u64,
    ) -> Result<(MethodResult, Predictor), RuntimeError> {
        let &Training {
            method,
            cfg,
            shape,
            frames,
            names,
            labels,
            test_labels,
            truth,
            gts,
        } = self;
        let mut trainee = Trainee::new(method, cfg, shape, seed)?;
        let mut forgetting = Vec::new();
        let mut losses = Vec::new();
        let last = frames.iter().map(|f| f.increment).max().unwrap_or(0);
        let terrains: Vec<(u8, &'static str)> = test.terrains().collect();
        let means = |m: &Miou2d| -> BTreeMap<String, f64> {
            terrains
                .iter()
                .filter(|&&(id, _)| m.mean[id as usize].is_finite())
                .map(|&(id, name)| (name.to_string(), m.mean[id as usize]))
                .collect()
        };
        let mut done = 0;
        for k in 0..=last {
            let end = frames[done..]
                .iter()
                .position(|f| f.increment > k)
                .map_or(frames.len(), |p| done + p);
            // Joint trains once, on everything (the last increment); nothing to score before.
            if method == Method::Joint && k < last {
                continue;
            }
            trainee.train(method, &frames[done..end], frames, seed, &mut losses)?;
            done = end;
            let predictor = trainee.predictor();
            if predictor.ready() {
                let m = test.score(predictor)?;
                forgetting.push(ForgettingPoint {
                    after: names.get(k).cloned().unwrap_or_else(|| format!("block{k}")),
                    miou_2d: m.miou,
                    miou_2d_label_band: test.score_in_label_bands(test_labels).miou,
                    prediction_mean: means(&m),
                });
            }
        }
        let m = test.score(trainee.predictor())?;
        let bands = test.score_in_label_bands(test_labels);
        let fidelity = Fidelity::new(&m, &bands, test_labels, truth);
        let fit = train_fit(trainee.predictor(), frames)?;
        let train_spearman_pred_label = train_ranking(trainee.predictor(), frames, gts, labels)?;
        let iou_2d = test
            .terrains()
            .filter(|&(id, _)| m.iou[id as usize].is_finite())
            .map(|(id, name)| (name.to_string(), m.iou[id as usize]))
            .collect();
        let prediction_mean_std = test
            .terrains()
            .filter(|&(id, _)| m.mean[id as usize].is_finite())
            .map(|(id, name)| (name.to_string(), [m.mean[id as usize], m.std[id as usize]]))
            .collect();
        let tenth = (losses.len() / 10).max(1);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let first_last = [
            mean(&losses[..tenth.min(losses.len())]),
            mean(&losses[losses.len().saturating_sub(tenth)..]),
        ];
        let result = MethodResult {
            miou_2d: m.miou,
            miou_2d_runs: vec![m.miou],
            iou_2d,
            forgetting,
            train_steps: trainee.steps(),
            prediction_mean_std,
            align_loss_first_last: first_last,
            replay: trainee.replay_stats(),
            replay_bytes: trainee.replay_bytes(),
            miou_2d_label_band_runs: vec![fidelity.miou_2d_label_band],
            train_fit: fit,
            train_spearman_pred_label,
            fidelity,
        };
        Ok((result, trainee.into_predictor()))
    }
}

/// What a method trains: the COTRATE head (every replay mode, joint) or WVN's MLP.
enum Trainee {
    Head(Box<HeadLearner>),
    /// WVN with its passes and frames per step (the online head's `head_epochs`, `batch`).
    Wvn {
        w: Box<WvnPredictor>,
        epochs: usize,
        batch: usize,
    },
}

impl Trainee {
    fn new(
        method: Method,
        cfg: &VisionConfig,
        shape: HeadShape,
        seed: u64,
    ) -> Result<Trainee, RuntimeError> {
        let mode = match method {
            Method::Cotrate | Method::ZeroShot => ReplayMode::Features,
            Method::ImageReplay => ReplayMode::Images,
            Method::Imost => ReplayMode::Imost,
            Method::VaeReplay => ReplayMode::Generative,
            Method::NoReplay | Method::Joint | Method::WvnTraction => ReplayMode::Off,
            Method::Wvn => {
                let w = WvnPredictor::new(shape, cfg.batch, WvnConfig::default(), seed)?;
                return Ok(Trainee::Wvn {
                    w: Box::new(w),
                    epochs: cfg.head_epochs,
                    batch: cfg.batch,
                });
            }
        };
        let joint_cfg;
        let cfg = if method == Method::Joint {
            joint_cfg = VisionConfig {
                batch: JOINT_BATCH,
                ..cfg.clone()
            };
            &joint_cfg
        } else {
            cfg
        };
        Ok(Trainee::Head(Box::new(HeadLearner::new(
            cfg, shape, mode, seed,
        )?)))
    }

    /// Trains on one increment's frames `new` (`all`: every frame, for joint), alignment
    /// (or WVN) losses into `losses`.
    fn train(
        &mut self,
        method: Method,
        new: &[TrainFrame],
        all: &[TrainFrame],
        seed: u64,
        losses: &mut Vec<f64>,
    ) -> Result<(), RuntimeError> {
        match self {
            Trainee::Head(learner) if method == Method::Joint => {
                train_joint(learner, all, seed, losses)
            }
            Trainee::Head(learner) => {
                for e in 0..learner.epochs() {
                    for f in new {
                        // A step that fails on its data is skipped, as the trainer thread does.
                        if let Ok(Some(r)) = learner.learn(f.pass(e), f.reference) {
                            losses.push(r.align_loss);
                        }
                    }
                }
                Ok(())
            }
            Trainee::Wvn { w, epochs, batch } => train_wvn(w, new, *epochs, *batch, losses),
        }
    }

    fn predictor(&mut self) -> &mut dyn TravPredictor {
        match self {
            Trainee::Head(learner) => &mut learner.predictor,
            Trainee::Wvn { w, .. } => w.as_mut(),
        }
    }

    fn steps(&self) -> u64 {
        match self {
            Trainee::Head(learner) => learner.steps(),
            Trainee::Wvn { w, .. } => w.model.steps(),
        }
    }

    fn replay_stats(&self) -> Option<ReplayStats> {
        match self {
            Trainee::Head(l) if l.mode() == ReplayMode::Features => Some(l.replay_stats()),
            _ => None,
        }
    }

    fn replay_bytes(&self) -> usize {
        match self {
            Trainee::Head(learner) => learner.replay_bytes(),
            Trainee::Wvn { .. } => 0,
        }
    }

    fn into_predictor(self) -> Predictor {
        match self {
            Trainee::Head(learner) => Predictor::Head(Box::new(learner.predictor)),
            Trainee::Wvn { w, .. } => Predictor::Wvn(w),
        }
    }
}

/// WVN on one increment: `epochs` passes as the head's online methods make (WVN's
/// supervision graph, from which its learning node samples batches of past nodes, is not
/// kept: the same steps over the same frames as every online method), `per_step` frames per
/// step in order; WVN is supervised where the robot walked only (the footprint's patches
/// with their traction label; no masks grown from them).
fn train_wvn(
    w: &mut WvnPredictor,
    frames: &[TrainFrame],
    epochs: usize,
    per_step: usize,
    losses: &mut Vec<f64>,
) -> Result<(), RuntimeError> {
    let (mut features, mut labels) = (Vec::new(), Vec::new());
    for e in 0..epochs {
        for chunk in frames.chunks(per_step) {
            features.clear();
            labels.clear();
            for f in chunk {
                let frame = f.pass(e);
                features.extend_from_slice(&frame.features);
                labels.extend(frame.t_v.iter().zip(&frame.footprint).map(|(&t, &fp)| {
                    if fp > 0.0 {
                        t
                    } else {
                        f32::NAN
                    }
                }));
            }
            // A step that fails on its data is skipped, as for the head.
            if let Ok(r) = w.model.step(&features, &labels) {
                if r.trained {
                    w.mark_trained();
                    losses.push(r.loss);
                }
            }
        }
    }
    Ok(())
}

/// `[mean |prediction - T_V|, Pearson r]` of `predictor` over the labelled patches of
/// `frames` (each patch's label against the prediction at its label-grid positions).
pub fn train_fit(
    predictor: &mut dyn TravPredictor,
    frames: &[TrainFrame],
) -> Result<[f64; 2], RuntimeError> {
    let shape = *predictor.shape();
    let mut out = vec![f32::NAN; shape.label_positions()];
    let (mut pred, mut label) = (Vec::new(), Vec::new());
    for f in frames {
        if !predictor.predict(&f.frame.features, &mut out)? {
            continue;
        }
        for (q, &p) in out.iter().enumerate() {
            let t = f.frame.t_v[patch_of(&shape, q)];
            if t.is_finite() && p.is_finite() {
                pred.push(p);
                label.push(t);
            }
        }
    }
    Ok(mae_and_r(&pred, &label))
}

/// Spearman over the terrains of `predictor`'s mean prediction on the labelled patches of
/// `frames` whose ground-truth terrain (in `gts`) is `k`, against `labels.mean[k]`.
pub fn train_ranking(
    predictor: &mut dyn TravPredictor,
    frames: &[TrainFrame],
    gts: &BTreeMap<i64, Vec<u32>>,
    labels: &LabelStats,
) -> Result<f64, RuntimeError> {
    let shape = *predictor.shape();
    let mut out = vec![f32::NAN; shape.label_positions()];
    let (mut sum, mut n) = ([0.0f64; 256], [0u64; 256]);
    for f in frames {
        let ms = (f.frame.stamp * 1000.0).round() as i64;
        let Some((_, gt)) = gts.range(ms - 1..=ms + 1).next() else {
            continue;
        };
        if !predictor.predict(&f.frame.features, &mut out)? {
            continue;
        }
        for (q, &p) in out.iter().enumerate() {
            let patch = patch_of(&shape, q);
            let g = gt[patch] as usize;
            if f.frame.t_v[patch].is_finite() && p.is_finite() && g < 256 && labels.count[g] > 0 {
                sum[g] += f64::from(p);
                n[g] += 1;
            }
        }
    }
    let (pred, lab): (Vec<f64>, Vec<f64>) = (0..256)
        .filter(|&k| n[k] > 0)
        .map(|k| (sum[k] / n[k] as f64, labels.mean[k]))
        .unzip();
    Ok(cotrate_core::metrics::spearman(&pred, &lab))
}

/// `[mean |label mean of the patch's terrain - T_V|, Pearson r]` over the labelled patches of
/// `frames` with a ground truth in `gts`: the fit of a head that knew each patch's terrain
/// and predicted its label mean, the best any function of the terrain reaches against labels
/// that vary within a terrain.
pub fn terrain_mean_fit(
    frames: &[TrainFrame],
    gts: &BTreeMap<i64, Vec<u32>>,
    labels: &LabelStats,
) -> [f64; 2] {
    let (mut pred, mut label) = (Vec::new(), Vec::new());
    for f in frames {
        let ms = (f.frame.stamp * 1000.0).round() as i64;
        let Some((_, gt)) = gts.range(ms - 1..=ms + 1).next() else {
            continue;
        };
        for (&t, &g) in f.frame.t_v.iter().zip(gt) {
            if t.is_finite() && (g as usize) < 256 && labels.count[g as usize] > 0 {
                pred.push(labels.mean[g as usize] as f32);
                label.push(t);
            }
        }
    }
    mae_and_r(&pred, &label)
}

/// The head seed of repeat `r` (`seed` itself for the first).
pub fn head_seed(seed: u64, r: usize) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(r as u64)
}

/// The joint upper bound: the reference frames first (for `F_A`), then every frame
/// shuffled, `max(`[`JOINT_EPOCHS`]`, head_epochs)` times; alignment losses into `losses`.
fn train_joint(
    learner: &mut HeadLearner,
    frames: &[TrainFrame],
    seed: u64,
    losses: &mut Vec<f64>,
) -> Result<(), RuntimeError> {
    for f in frames.iter().filter(|f| f.reference) {
        let _ = learner.learn(&f.frame, true);
    }
    let mut order: Vec<usize> = (0..frames.len()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x101E);
    for e in 0..JOINT_EPOCHS.max(learner.epochs()) {
        order.shuffle(&mut rng);
        for &i in &order {
            if let Ok(Some(r)) = learner.learn(frames[i].pass(e), false) {
                losses.push(r.align_loss);
            }
        }
    }
    Ok(())
}

/// Mean absolute error and Pearson r of `pred` against `label`.
fn mae_and_r(pred: &[f32], label: &[f32]) -> [f64; 2] {
    let mae = pred
        .iter()
        .zip(label)
        .map(|(p, l)| f64::from((p - l).abs()))
        .sum::<f64>()
        / pred.len().max(1) as f64;
    [mae, f64::from(pearson(pred, label))]
}
