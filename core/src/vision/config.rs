//! `[vision]` settings of a robot profile (paper, "Visual Traversability Estimation Model",
//! "Continual Terrain Learning" and "Experimental Settings"): the robot footprint and its
//! projection into keyframes, the keyframe store, the terrain-mask threshold `c`, the head
//! (`C` = 64, kernels), its SGD, and the feature replay (`t_b`, `t_r`, `B^R`, weight 20).
//!
//! Every field has a default, so `[vision]` may be empty; unknown keys are rejected. The
//! backbone's patch grid and feature width `D` are not settings: they come from the model.

use serde::{Deserialize, Serialize};

use crate::CoreError;

/// What `L_replay` compares on the cut-mixed `B^R` patches (paper: "enforces constant
/// predictions of `F^{B_R}` with a MSE loss").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplaySpace {
    /// The C-dim head outputs, unit-normalised ([`crate::vision::replay_loss`]).
    Features,
    /// The prediction itself: `cos(F_A, .)` of the output against that of the stored
    /// output, i.e. `L_align` with the stored prediction as the label.
    Traversability,
    /// `L_align` with the feature's own label as the label: the `T_V` its patch had when it
    /// entered `B^T`, kept with it in `B^R` (a deviation: the paper holds the head to its
    /// stored predictions, this holds it to what the feet measured).
    Labels,
}

/// Where a scored window's footprint is placed. A window's score describes the rows of the
/// window (`rows / base_rate_hz` seconds) and, through the trailing minimum, the windows
/// before it, but exists only at the window's end, when the robot has moved on: on a terrain
/// boundary the first metres of the new terrain take the old terrain's score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LabelTime {
    /// The pose at the window's end, when its score exists (the paper's: the robot's pose
    /// when the label is made).
    #[default]
    End,
    /// The pose at the centre of the window: the ground its rows were recorded on.
    WindowCentre,
    /// The pose at the centre of the span the trailing minimum looks back over (the window
    /// and the trailing-minimum length before its end).
    SpanCentre,
}

impl LabelTime {
    /// How long before the window's end its footprint is placed (s), for a window of
    /// `window_s` seconds and a trailing minimum of `trailing_min_s`.
    pub fn delay_s(self, window_s: f64, trailing_min_s: f64) -> f64 {
        match self {
            LabelTime::End => 0.0,
            LabelTime::WindowCentre => 0.5 * window_s,
            LabelTime::SpanCentre => 0.5 * (window_s + trailing_min_s),
        }
    }
}

/// How footprints grow into the terrain masks `T_M` (paper, the `T_S` and `T_M` table).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MaskKind {
    /// Footprint patches joined by feature cosine above `mask_threshold` (the paper's).
    #[default]
    Cosine,
    /// SLIC superpixels of the keyframe's image ([`crate::vision::slic`], as WVN segments):
    /// every patch of a superpixel that a footprint hit takes the superpixel's mean `T_F`.
    Slic,
}

/// What the head is trained to output (paper, Table "components": its first row against
/// `L_align`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeadLoss {
    /// `L_align`: `cos(F_A, F_t)` towards `T_V`; inference `clamp(cos, 0, 1)`.
    #[default]
    Align,
    /// A regression head: the first output channel towards `T_V` by mean squared error,
    /// no `F_A`; inference `clamp(F_t[0], 0, 1)` (the paper's DeepLabv3-style MSE row).
    Regression,
}

/// Where the replayed `B^R` features meet the head (paper, Table "components": `+ L_replay`
/// against `+ FCM`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReplayLayout {
    /// Feature cut-mix (FCM): pasted into the unlabelled patches of the step's new maps, so
    /// the head's convolution sees them beside real patches.
    #[default]
    CutMix,
    /// `L_replay` alone: the features fill one extra map of their own in the step (every
    /// patch a replayed feature, `cut_mix_fraction` of them), the new maps keep theirs.
    Separate,
}

/// When the stored outputs `F^{B_R}` are written (paper: "we perform a forward pass through
/// our decoder and save their correlating current predictions `F^{B_R}`").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplayTargets {
    /// Once, when a feature enters `B^R`; a feature FPS keeps at a later `t_b` keeps the
    /// output stored when it entered (what the head predicted right after learning it).
    Kept,
    /// For the whole new `B^R` at every `t_b` (the replay then only holds the head to its
    /// state `t_b` steps ago).
    Refreshed,
    /// Once, when a feature enters `B^R`, then at every `t_b` replaced by the head's current
    /// output wherever that one's prediction lies closer to the feature's own label `T_V`:
    /// a target stored before the head had learned the feature's terrain (it entered during
    /// the terrain's first steps) moves to what the head learned, and never away from the
    /// label (a deviation for terrains of tens of steps, where the paper's `t_b` = 100
    /// stores most targets after the terrain was learned).
    Closer,
}

/// How `B^R` is chosen from `B^R u B^T` at every `t_b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplaySelection {
    /// Furthest-point sampling (the paper's): the most spread-out features, which keeps
    /// the outliers of the feature space once they have entered.
    Fps,
    /// Reservoir sampling: every labelled feature that entered `B^T` since the start has
    /// the same chance to be in `B^R` (deterministic: the draw is a hash of the count).
    Reservoir,
    /// Class-balanced reservoir sampling over tenths of `T_V`
    /// ([`crate::vision::balanced::LabelBalance`]): a terrain met late, with few frames,
    /// still gets its share of `B^R`.
    Balanced,
}

/// How the image-replay baseline puts its bank of past frames into a training step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageReplay {
    #[default]
    /// Experience replay: the step's two new frames plus two frames of the bank, one step
    /// per two new frames, so image replay makes as many steps over the same new frames as
    /// cotrate and no-replay.
    Appended,
    /// Each new frame paired with one bank frame, one step per new frame: twice the steps
    /// of the other methods (the baseline before 2026-12-20).
    Paired,
}

/// Which per-patch colour statistics are appended to the backbone features (with
/// `colour_stats_weight` > 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourStatistics {
    /// Mean and standard deviation of the normalised R, G, B.
    Rgb,
    /// Mean chromaticity and coefficient of variation of R, G, B: unchanged by the light's
    /// intensity (another run's sun, an overcast sky); a tint leaves the coefficients as
    /// they are and shifts the chromaticity by its ratio.
    Chromaticity,
}

/// The per-frame photometric normalisation before the backbone (a real camera's auto-exposure
/// and auto white balance; the backbone crate's `photometric` module applies it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhotometricNorm {
    /// The image as the camera gave it.
    #[default]
    Off,
    /// One gain per frame: its mean brightness to a fixed level (auto-exposure).
    Brightness,
    /// One gain per channel and frame: each channel's mean to that level (grey-world white
    /// balance: also takes out a tint of the light).
    GreyWorld,
}

/// Which statistics the head's batch norm normalises with in training.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BnStatistics {
    /// The batch's own (the paper's conv-BN head, PyTorch's training mode).
    #[default]
    Batch,
    /// The running statistics, as at inference ([`crate::vision::batch_norm`]; a deviation
    /// for batches of one terrain).
    Running,
}

/// Vision parameters; [`VisionConfig::validate`] once, then plain values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// Footprint rectangle along base_link x (m). Default 1.1 m (Spot's body; Husky 0.99).
    pub footprint_length_m: f64,
    /// Footprint rectangle along base_link y (m). Default 0.5 m (Spot; Husky 0.67).
    pub footprint_width_m: f64,
    /// Height of the ground in base_link (m): the footprint lies in the plane `z = this`.
    /// Default 0 (a base_link on the ground); a walking robot sets minus its body height.
    pub footprint_ground_z_m: f64,
    /// The footprint is sub-sampled `n x n` (cell centres, each `1/n^2` of the area) before
    /// projection. Default 8.
    pub footprint_samples: usize,
    /// Keyframes kept (a preallocated ring). Default 32.
    pub keyframe_capacity: usize,
    /// A frame becomes a keyframe when at least this long after the last one (s)...
    /// Default 0.5 s.
    pub keyframe_spacing_s: f64,
    /// ... or when the camera moved at least this far since the last one (m). Default 0.5 m.
    pub keyframe_spacing_m: f64,
    /// Footprints are projected only into keyframes at most this much older than the
    /// scored window (s). Default 10 s.
    pub label_horizon_s: f64,
    /// Where a scored window's footprint is placed ([`LabelTime`]). Default `end`.
    pub label_time: LabelTime,
    /// Terrain-mask cosine threshold `c`. Paper: 0.95 (ViT-B, full resolution).
    pub mask_threshold: f32,
    /// Head feature width `C`. Paper: 64.
    pub head_channels: usize,
    /// Kernel sizes of the head's two convolutions (odd, padding "same"). Default [3, 1]:
    /// one 3x3 layer mixes each patch with its neighbours, the 1x1 layer maps to `F_t`.
    pub head_kernels: [usize; 2],
    /// The label grid is this many times the patch grid per axis (bilinear up-sampling of
    /// the head output). Default 4 (56 x 56 labels for a 16 x 16 grid).
    pub label_scale: usize,
    /// SGD learning rate. Paper: 1e-5 for DINOv3 features; ours are measured, default 1e-2.
    pub lr: f32,
    /// SGD momentum. Paper: 0.9.
    pub momentum: f32,
    /// SGD weight decay (L2, added to the gradient). Paper: 1e-4.
    pub weight_decay: f32,
    /// Images per training step. Paper: 2.
    pub batch: usize,
    /// Batch-norm running-statistics momentum (PyTorch's 0.1).
    pub bn_momentum: f32,
    /// `N_A`: reference images for `F_A`. Paper: 5.
    pub reference_images: usize,
    /// Head features sampled from the terrain regions of each reference image. Paper: 100.
    pub reference_samples: usize,
    /// `t_b`: iterations between replay-buffer updates. Paper: 100.
    pub replay_interval: usize,
    /// `t_r`: iterations between replay losses. Paper: 1.
    pub replay_every: usize,
    /// `|B^R|`: replay features kept. Paper: 200.
    pub replay_features: usize,
    /// Weight of the replay loss relative to the alignment loss. Paper: 20.
    pub replay_weight: f32,
    /// `|B^T|`: labelled features collected between replay updates. Default 2000.
    pub temp_features: usize,
    /// Passes of the head's learner over each batch of finished keyframes (a trainer job
    /// online, a terrain increment in `eval`). Paper: 1 epoch per terrain, over thousands
    /// of images; a short simulated log gives tens of keyframes per terrain, so the
    /// evaluation profile makes more passes (BENCHMARKS.md, "Table I and ablations"). Default 1.
    pub head_epochs: usize,
    /// Augmented copies of each training keyframe ([`crate::vision::augment`]: its image
    /// flipped, colour-jittered, greyed or blurred as the paper's training does, then run
    /// through the backbone again). Pass `e` over a keyframe takes copy `e mod (copies + 1)`,
    /// copy 0 being the keyframe itself. Default 0 (none).
    pub augment_copies: usize,
    /// Scales the augmentation ranges ([`crate::vision::augment::ImageAugment::with_strength`]:
    /// jitter, hue, the largest blur sigma, the grayscale probability), in (0, 1]. Default 1
    /// (SimCLR's strengths).
    pub augment_strength: f32,
    /// Weight of the per-patch colour statistics (mean and standard deviation of the
    /// normalised R, G, B over each 16 x 16 patch) appended to the backbone features;
    /// 0 = none (`D` stays the model's). Default 0.
    pub colour_stats_weight: f32,
    /// Which colour statistics (see [`ColourStatistics`]). Default `rgb`.
    pub colour_stats: ColourStatistics,
    /// Per-frame exposure / white balance before the backbone (see [`PhotometricNorm`]).
    /// Default `off`.
    pub photometric: PhotometricNorm,
    /// What `L_replay` compares (see [`ReplaySpace`]). Default `features`.
    pub replay_space: ReplaySpace,
    /// When `F^{B_R}` is stored (see [`ReplayTargets`]). Default `kept`.
    pub replay_targets: ReplayTargets,
    /// What the head is trained to output (see [`HeadLoss`]). Default `align`.
    pub head_loss: HeadLoss,
    /// Where replayed features meet the head (see [`ReplayLayout`]). Default `cut-mix`.
    pub replay_layout: ReplayLayout,
    /// How `B^R` is chosen (see [`ReplaySelection`]). Default `fps`.
    pub replay_selection: ReplaySelection,
    /// Fraction of a training map's unlabelled patches that feature cut-mix replaces with
    /// `B^R` features (evenly spaced over them; the rest keep their own features and take no
    /// loss). Default 1 (all).
    pub cut_mix_fraction: f32,
    /// Batch-norm statistics in training over the real patches only (the cut-mixed `B^R`
    /// patches are normalised with them but do not make them). Default false.
    pub bn_real_rows: bool,
    /// Share of `B^R` kept for the most recent labelled features under the reservoir
    /// selections (a ring refilled from each `B^T`, about the last 8 updates; the rest stays
    /// a uniform sample of everything seen). Default 0.
    pub replay_recent_fraction: f32,
    /// How the image-replay baseline replays its bank (see [`ImageReplay`]). Default
    /// `appended`.
    pub image_replay: ImageReplay,
    /// The statistics the head's batch norm trains with (see [`BnStatistics`]). Default
    /// `batch`.
    pub bn_statistics: BnStatistics,
    /// The I-MOST baseline's information-expansion distance: a frame whose descriptor lies
    /// further than this cosine distance from every cluster of its memory founds a new
    /// cluster ([`crate::vision::imost`]). Default 0.02 (tuning seeds spot and husky 100:
    /// 0.02 / 0.05 / 0.1 / 0.2 within 0.06 Spearman and 0.8 pp label-band mIoU; 0.02 highest
    /// on both).
    pub imost_expansion: f32,
    /// How footprints grow into `T_M` (see [`MaskKind`]). Default `cosine`.
    pub masks: MaskKind,
    /// Superpixels per frame for `masks = "slic"`; 0 = one per 16 patches (WVN's ratio: 200
    /// superpixels over the 56 x 56 patches of DINO ViT-S/8 at 448 px). Default 0.
    pub slic_segments: usize,
    /// SLIC compactness `m` (SLIC's and WVN's 10). Default 10.
    pub slic_compactness: f32,
}

impl Default for VisionConfig {
    fn default() -> Self {
        VisionConfig {
            footprint_length_m: 1.1,
            footprint_width_m: 0.5,
            footprint_ground_z_m: 0.0,
            footprint_samples: 8,
            keyframe_capacity: 32,
            keyframe_spacing_s: 0.5,
            keyframe_spacing_m: 0.5,
            label_horizon_s: 10.0,
            label_time: LabelTime::End,
            mask_threshold: 0.95,
            head_channels: 64,
            head_kernels: [3, 1],
            label_scale: 4,
            lr: 1e-2,
            momentum: 0.9,
            weight_decay: 1e-4,
            batch: 2,
            bn_momentum: 0.1,
            reference_images: 5,
            reference_samples: 100,
            replay_interval: 100,
            replay_every: 1,
            replay_features: 200,
            replay_weight: 20.0,
            temp_features: 2000,
            head_epochs: 1,
            augment_copies: 0,
            augment_strength: 1.0,
            colour_stats_weight: 0.0,
            colour_stats: ColourStatistics::Rgb,
            photometric: PhotometricNorm::Off,
            replay_space: ReplaySpace::Features,
            replay_targets: ReplayTargets::Kept,
            replay_layout: ReplayLayout::CutMix,
            head_loss: HeadLoss::Align,
            replay_selection: ReplaySelection::Fps,
            cut_mix_fraction: 1.0,
            bn_real_rows: false,
            replay_recent_fraction: 0.0,
            image_replay: ImageReplay::Appended,
            bn_statistics: BnStatistics::Batch,
            imost_expansion: 0.02,
            masks: MaskKind::Cosine,
            slic_segments: 0,
            slic_compactness: 10.0,
        }
    }
}

impl VisionConfig {
    /// Checks every field; the error names the first bad one (`vision.<field>`).
    pub fn validate(&self) -> Result<(), CoreError> {
        let bad = CoreError::invalid::<()>;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let unit = |v: f32| (0.0..1.0).contains(&v);
        if !positive(self.footprint_length_m) {
            return bad("vision.footprint_length_m", "must be finite and > 0");
        }
        if !positive(self.footprint_width_m) {
            return bad("vision.footprint_width_m", "must be finite and > 0");
        }
        if !self.footprint_ground_z_m.is_finite() {
            return bad("vision.footprint_ground_z_m", "must be finite");
        }
        if !(self.imost_expansion > 0.0 && self.imost_expansion <= 2.0) {
            return bad(
                "vision.imost_expansion",
                "must be in (0, 2] (a cosine distance)",
            );
        }
        if !(self.slic_compactness.is_finite() && self.slic_compactness > 0.0) {
            return bad("vision.slic_compactness", "must be finite and > 0");
        }
        if !(1..=64).contains(&self.footprint_samples) {
            return bad("vision.footprint_samples", "must lie in 1..=64");
        }
        if !(1..=1024).contains(&self.keyframe_capacity) {
            return bad("vision.keyframe_capacity", "must lie in 1..=1024");
        }
        if !(self.keyframe_spacing_s.is_finite() && self.keyframe_spacing_s >= 0.0) {
            return bad("vision.keyframe_spacing_s", "must be finite and >= 0");
        }
        if !(self.keyframe_spacing_m.is_finite() && self.keyframe_spacing_m >= 0.0) {
            return bad("vision.keyframe_spacing_m", "must be finite and >= 0");
        }
        if !positive(self.label_horizon_s) {
            return bad("vision.label_horizon_s", "must be finite and > 0");
        }
        if !(self.mask_threshold > -1.0 && self.mask_threshold < 1.0) {
            return bad("vision.mask_threshold", "must lie in (-1, 1)");
        }
        if !(1..=1024).contains(&self.head_channels) {
            return bad("vision.head_channels", "must lie in 1..=1024");
        }
        if self.head_kernels.iter().any(|k| k % 2 == 0 || *k > 7) {
            return bad("vision.head_kernels", "must be odd and <= 7");
        }
        if !(1..=32).contains(&self.label_scale) {
            return bad("vision.label_scale", "must lie in 1..=32");
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("vision.lr", "must be finite and > 0");
        }
        if !unit(self.momentum) {
            return bad("vision.momentum", "must lie in [0, 1)");
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return bad("vision.weight_decay", "must be finite and >= 0");
        }
        if !(1..=64).contains(&self.batch) {
            return bad("vision.batch", "must lie in 1..=64");
        }
        if !(self.bn_momentum > 0.0 && self.bn_momentum <= 1.0) {
            return bad("vision.bn_momentum", "must lie in (0, 1]");
        }
        if self.reference_images == 0 || self.reference_samples == 0 {
            return bad(
                "vision.reference_images",
                "reference images and samples must be > 0",
            );
        }
        if self.replay_interval == 0 {
            return bad("vision.replay_interval", "t_b must be > 0");
        }
        if self.replay_every == 0 {
            return bad("vision.replay_every", "t_r must be > 0");
        }
        if self.replay_features == 0 || self.temp_features == 0 {
            return bad(
                "vision.replay_features",
                "B^R and B^T must hold > 0 features",
            );
        }
        if !(self.replay_weight.is_finite() && self.replay_weight >= 0.0) {
            return bad("vision.replay_weight", "must be finite and >= 0");
        }
        if !(self.augment_strength > 0.0 && self.augment_strength <= 1.0) {
            return bad("vision.augment_strength", "must lie in (0, 1]");
        }
        if self.augment_copies > 64 {
            return bad("vision.augment_copies", "must be at most 64");
        }
        if !(1..=1000).contains(&self.head_epochs) {
            return bad("vision.head_epochs", "must lie in 1..=1000");
        }
        if !(0.0..1.0).contains(&self.replay_recent_fraction) {
            return bad("vision.replay_recent_fraction", "must lie in [0, 1)");
        }
        if !(0.0..=1.0).contains(&self.cut_mix_fraction) {
            return bad("vision.cut_mix_fraction", "must lie in [0, 1]");
        }
        if !(self.colour_stats_weight.is_finite() && self.colour_stats_weight >= 0.0) {
            return bad("vision.colour_stats_weight", "must be finite and >= 0");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vision_defaults_are_the_papers_and_valid() {
        let cfg = VisionConfig::default();
        cfg.validate().unwrap();
        assert_eq!(cfg.mask_threshold, 0.95);
        assert_eq!((cfg.head_channels, cfg.batch), (64, 2));
        assert_eq!((cfg.replay_interval, cfg.replay_features), (100, 200));
        assert_eq!(
            (cfg.momentum, cfg.weight_decay, cfg.replay_weight),
            (0.9, 1e-4, 20.0)
        );
    }

    #[test]
    fn vision_config_names_the_bad_field() {
        let cfg = VisionConfig {
            head_kernels: [2, 1],
            ..VisionConfig::default()
        };
        match cfg.validate() {
            Err(CoreError::InvalidProfile { field, .. }) => {
                assert_eq!(field, "vision.head_kernels")
            }
            other => panic!("{other:?}"),
        }
        let cfg = VisionConfig {
            mask_threshold: f32::NAN,
            ..VisionConfig::default()
        };
        assert!(cfg.validate().is_err());
    }

    #[test]
    fn the_label_time_places_a_footprint_where_the_windows_ground_was() {
        // A 1 s window with a 2.5 s trailing minimum (Spot's): the end, 0.5 s and 1.75 s back.
        assert_eq!(VisionConfig::default().label_time, LabelTime::End);
        assert_eq!(LabelTime::End.delay_s(1.0, 2.5), 0.0);
        assert_eq!(LabelTime::WindowCentre.delay_s(1.0, 2.5), 0.5);
        assert_eq!(LabelTime::SpanCentre.delay_s(1.0, 2.5), 1.75);
        let cfg: VisionConfig = toml::from_str("label_time = \"window-centre\"").unwrap();
        assert_eq!(cfg.label_time, LabelTime::WindowCentre);
    }
}
