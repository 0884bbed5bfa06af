//! # Vision (paper, "Visual Traversability Estimation Model" and "Continual Terrain Learning")
//!
//! The camera half of COTRATE, pure and allocation-free per call:
//!
//! | stage | paper | type |
//! |---|---|---|
//! | [`config`] | "Experimental Settings" | [`VisionConfig`] (the profile's `[vision]`) |
//! | [`keyframe`] | past frames with pose and calibration | [`KeyframeStore`] |
//! | [`footprint`] | visual footprints `T_F` | [`FootprintProjector`] |
//! | [`masks`] | terrain masks `T_M`, `T_V` = mean `T_F` per segment | [`TerrainMasks`], [`mask_quality`] |
//! | [`slic`] | the mask ablation's superpixel `T_M` (SLIC, as WVN segments) | [`Slic`] |
//! | [`head`] | conv-BN-ReLU-conv head, `C` = 64, bilinear up-sampling | [`VisualHead`], [`HeadParams`] over [`conv2d`], [`batch_norm`], [`upsample`] |
//! | [`augment`] | "Experimental Settings": flip, colour jitter, grayscale, Gaussian blur on a keyframe's image | [`augment::ImageAugment`] |
//! | [`align`] | `F_A`, `L_align = mean((cos(F_A, F_t) - T_V)^2)`, inference `clamp(cos, 0, 1)` | [`ReferenceFeature`], [`alignment_loss`], [`traversability_map`] |
//! | [`replay`] | `B^T`, `B^R = FPS(B^R u B^T)` every `t_b`, stored outputs `F^{B_R}`, feature cut-mix, `L_replay` | [`FeatureReplay`], [`replay_loss`] |
//! | [`balanced`] | `B^R` by class-balanced reservoir over `T_V` (a deviation) | [`balanced::LabelBalance`] |
//! | [`labeller`] | finished keyframes with `T_V`: store + footprints + masks | [`FrameLabeller`], [`LabelledFrame`] |
//! | [`learner`] | `F_A` from `N_A` reference frames, one epoch per frame, replay modes | [`HeadLearner`], [`HeadPredictor`] |
//! | [`imost`] | the I-MOST baseline's replay memory (Ma et al. 2024: information expansion, diversity) | [`imost::ImostMemory`] |
//! | [`feature_vae`], [`generative_replay`] | the VAE-based replay baseline (Lee et al. 2025): a generator of labelled patch features, its samples pasted into unlabelled patches | [`feature_vae::FeatureVae`], [`generative_replay::GenerativeReplay`] |
//! | [`wvn`] | WVN as published (Frey et al. 2023): MLP with reconstruction confidence on patch features | [`wvn::Wvn`] |
//! | [`predictor`] | any trained model's traversability on the label grid | [`predictor::Predictor`], [`predictor::TravPredictor`] |
//! | [`centroid`] | backbone check: nearest-centroid patch accuracy against ground truth | [`NearestCentroid`] |
//! | [`miou`] | Table I's 2-D mIoU (mean +- 2 std bands of the prediction, or of the labels) over (values, labels) | [`miou_2d`], [`miou_2d_in_bands`] |
//! | [`train`] | SGD momentum 0.9, weight decay 1e-4, batch 2 | [`HeadTrainer`] with [`Sgd`] |
//!
//! ```
//! use cotrate_core::camera::CameraSpec;
//! use cotrate_core::vision::{FootprintProjector, KeyframeStore, TerrainMasks, VisionConfig};
//! use nalgebra::Isometry3;
//! // A camera 1 m above base_link looking straight down, an 8 x 8 patch grid of 4-d features.
//! let cam = CameraSpec {
//!     image_topic: "/cam".into(), info_topic: "/cam_info".into(), frame: "cam".into(),
//!     width: 64, height: 64, fx: 32.0, fy: 32.0, cx: 32.0, cy: 32.0,
//!     translation: [0.0, 0.0, 1.0], rotation: [1.0, 0.0, 0.0, 0.0],
//! };
//! let cfg = VisionConfig { footprint_length_m: 0.2, footprint_width_m: 0.2, ..Default::default() };
//! let mut store = KeyframeStore::new(&cfg, &cam, [64, 64], [8, 8], 4).unwrap();
//! store.push(0.0, &cam.base_from_camera(), &[1.0; 8 * 8 * 4]).unwrap();
//! let projector = FootprintProjector::new(&cfg).unwrap();
//! let stats = projector.project(&mut store, 1.0, &Isometry3::identity(), Some(0.7)).unwrap();
//! assert_eq!(stats.keyframes_labelled, 1);
//! let kf = store.get(0).unwrap();
//! let mut masks = TerrainMasks::new(64, 4);
//! masks.build(kf.features, kf.score_sum, kf.weight, cfg.mask_threshold).unwrap();
//! // All features are equal: the whole grid is the footprint's terrain.
//! assert!(masks.t_v().iter().all(|t| (t - 0.7).abs() < 1e-6));
//! ```

pub mod align;
pub mod augment;
pub mod balanced;
pub mod batch_norm;
pub mod centroid;
pub mod config;
pub mod conv2d;
pub mod feature_vae;
pub mod footprint;
pub mod generative_replay;
pub mod head;
pub mod imost;
pub mod keyframe;
pub mod labeller;
pub mod learner;
pub mod masks;
pub mod miou;
pub mod predictor;
pub mod replay;
pub mod sgd;
pub mod slic;
pub mod train;
pub mod upsample;
pub mod wvn;

pub use align::{
    alignment_loss, regression_loss, regression_map, traversability_map, ReferenceFeature,
};
pub use head::{HeadParams, HeadShape, VisualHead};
pub use replay::{replay_loss, FeatureReplay, ReplayStats};
pub use sgd::Sgd;
pub use slic::Slic;
pub use train::{HeadStepReport, HeadTrainer};

pub use centroid::NearestCentroid;
pub use config::{
    BnStatistics, ColourStatistics, HeadLoss, ImageReplay, LabelTime, MaskKind, PhotometricNorm,
    ReplayLayout, ReplaySelection, ReplaySpace, ReplayTargets, VisionConfig,
};
pub use footprint::{FootprintProjector, ProjectionStats};
pub use keyframe::{Keyframe, KeyframeStore, PushOutcome};
pub use labeller::{FrameLabeller, LabelledFrame};
pub use learner::{HeadLearner, HeadPredictor, ReplayMode, IMAGE_BANK};
pub use masks::{mask_quality, MaskQuality, MaskStats, TerrainMasks, UNLABELLED};
pub use miou::{label_moments, miou_2d, miou_2d_in_bands, Miou2d, IGNORE_LABEL};

#[cfg(test)]
pub(crate) mod tests;
