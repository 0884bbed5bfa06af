//! Zero-allocation proof for the vision stages the runtime drives (paper, "Visual
//! Traversability Estimation Model", "Continual Terrain Learning"): after warm-up, the
//! [`FrameLabeller`] (keyframes, footprints, finished frames with masks), the
//! [`HeadLearner`] in every replay mode (steps, `B^T` pushes, FPS, reservoir and balanced updates,
//! stored outputs, cut-mix, the image bank, I-MOST's memory, the generator's steps and
//! samples) and [`HeadPredictor::predict`] allocate nothing, frame after frame; nor do WVN's
//! steps and its masked prediction through [`Predictor`]; nor does the labeller under the
//! superpixel masks (SLIC on every stored keyframe's image).

mod common;

use common::alloc::allocations_in;
use common::scene::camera_overhead;
use cotrate_core::vision::predictor::{Predictor, TravPredictor, WvnPredictor};
use cotrate_core::vision::wvn::WvnConfig;
use cotrate_core::vision::{
    FrameLabeller, HeadLearner, HeadShape, LabelledFrame, MaskKind, ReplayMode, ReplaySelection,
    ReplaySpace, ReplayTargets, VisionConfig,
};
use nalgebra::Isometry3;

common::alloc::install_counting_allocator!();

#[test]
fn vision_labeller_learner_and_predictor_allocate_nothing_after_warm_up() {
    let cfg = VisionConfig {
        keyframe_capacity: 8,
        keyframe_spacing_s: 0.0,
        label_horizon_s: 2.0,
        replay_interval: 3,
        temp_features: 64,
        replay_features: 16,
        ..VisionConfig::default()
    };
    let (grid, dim) = ([8, 8], 16);
    let (camera, odom_from_camera) = camera_overhead();
    let shape = HeadShape::new(&cfg, grid, dim).unwrap();
    // Two terrains: the left half of the grid and the right half.
    let features: Vec<f32> = (0..grid[0] * grid[1] * dim)
        .map(|i| {
            let (p, k) = (i / dim, i % dim);
            f32::from(u8::from((p % grid[1] < grid[1] / 2) == (k < dim / 2)))
                + 0.01 * ((i * 7919 % 101) as f32 / 101.0)
        })
        .collect();
    let (fps, reservoir) = (ReplaySelection::Fps, ReplaySelection::Reservoir);
    let balanced = ReplaySelection::Balanced;
    let runs = [
        (ReplayMode::Features, ReplaySpace::Features, fps, 0.0),
        (ReplayMode::Features, ReplaySpace::Traversability, fps, 0.0),
        (ReplayMode::Features, ReplaySpace::Labels, fps, 0.0),
        (
            ReplayMode::Features,
            ReplaySpace::Traversability,
            reservoir,
            0.0,
        ),
        (
            ReplayMode::Features,
            ReplaySpace::Traversability,
            reservoir,
            0.25,
        ),
        (
            ReplayMode::Features,
            ReplaySpace::Traversability,
            balanced,
            0.0,
        ),
        (ReplayMode::Off, ReplaySpace::Features, fps, 0.0),
        (ReplayMode::Images, ReplaySpace::Features, fps, 0.0),
        (ReplayMode::Imost, ReplaySpace::Features, fps, 0.0),
        (ReplayMode::Generative, ReplaySpace::Features, fps, 0.0),
    ];
    for (mode, space, selection, recent) in runs {
        let cfg = VisionConfig {
            replay_space: space,
            replay_selection: selection,
            replay_recent_fraction: recent,
            replay_targets: match selection {
                ReplaySelection::Fps => ReplayTargets::Kept,
                ReplaySelection::Reservoir => ReplayTargets::Refreshed,
                ReplaySelection::Balanced => ReplayTargets::Kept,
            },
            ..cfg.clone()
        };
        let mut labeller = FrameLabeller::new(&cfg, &camera, [100, 100], grid, dim).unwrap();
        let mut learner = HeadLearner::new(&cfg, shape, mode, 3).unwrap();
        let mut frame = LabelledFrame::new(shape.patches(), dim);
        let mut map = vec![0.0; shape.label_positions()];
        let (mut finished, mut stepped, mut predicted) = (0, 0, 0);
        let mut step = |k: usize| {
            let stamp = k as f64;
            labeller
                .push_frame(stamp, &odom_from_camera, &features, None)
                .unwrap();
            // The robot drives along -x on the left terrain (odom y > 0 is image left).
            let pose = Isometry3::translation(-(k as f64 % 20.0), 10.0, 0.0);
            labeller.label(stamp + 0.5, &pose, Some(0.8)).unwrap();
            while labeller.next_finished(stamp, &mut frame).unwrap() {
                finished += 1;
                stepped += usize::from(learner.learn(&frame, k < 8).unwrap().is_some());
            }
            predicted += usize::from(learner.predictor.predict(&features, &mut map).unwrap());
        };
        for k in 0..16 {
            step(k);
        }
        let counted = allocations_in(|| {
            for k in 16..40 {
                step(k);
            }
        });
        assert_eq!(
            counted, 0,
            "{mode:?} {space:?} {selection:?}: allocations after warm-up"
        );
        assert!(
            finished > 30 && stepped > 10 && predicted > 30,
            "{mode:?}: {finished} {stepped} {predicted}"
        );
        assert!(map.iter().all(|v| (0.0..=1.0).contains(v)), "{mode:?}");
        assert!(learner.steps() as usize >= stepped);
    }
}

#[test]
fn vision_slic_labeller_allocates_nothing_after_warm_up() {
    let cfg = VisionConfig {
        keyframe_capacity: 8,
        keyframe_spacing_s: 0.0,
        label_horizon_s: 2.0,
        masks: MaskKind::Slic,
        ..VisionConfig::default()
    };
    let (grid, dim) = ([8, 8], 4);
    let (camera, odom_from_camera) = camera_overhead();
    let features = vec![1.0f32; grid[0] * grid[1] * dim];
    // A 100 x 100 frame, left half green, right half grey.
    let rgb: Vec<u8> = (0..100 * 100)
        .flat_map(|i| {
            if i % 100 < 50 {
                [40, 140, 40]
            } else {
                [150, 150, 150]
            }
        })
        .collect();
    let mut labeller = FrameLabeller::new(&cfg, &camera, [100, 100], grid, dim).unwrap();
    let mut frame = LabelledFrame::new(grid[0] * grid[1], dim);
    assert!(labeller
        .push_frame(0.0, &odom_from_camera, &features, None)
        .is_err());
    let (mut finished, mut labelled) = (0, 0);
    let mut step = |k: usize| {
        let stamp = k as f64;
        labeller
            .push_frame(stamp, &odom_from_camera, &features, Some((100, 100, &rgb)))
            .unwrap();
        let pose = Isometry3::translation(-(k as f64 % 20.0), 10.0, 0.0);
        labeller.label(stamp + 0.5, &pose, Some(0.8)).unwrap();
        while labeller.next_finished(stamp, &mut frame).unwrap() {
            finished += 1;
            labelled += frame.t_v.iter().filter(|v| v.is_finite()).count();
        }
    };
    for k in 0..8 {
        step(k);
    }
    let counted = allocations_in(|| {
        for k in 8..24 {
            step(k);
        }
    });
    assert_eq!(counted, 0, "SLIC masks: allocations after warm-up");
    assert!(
        finished > 10 && labelled > 0,
        "{finished} frames, {labelled} patches"
    );
}

#[test]
fn vision_wvn_steps_and_masked_prediction_allocate_nothing_after_warm_up() {
    let cfg = VisionConfig::default();
    let (grid, dim) = ([6, 8], 12);
    let shape = HeadShape::new(&cfg, grid, dim).unwrap();
    let p = shape.patches();
    let features: Vec<f32> = (0..2 * p * dim)
        .map(|i| ((i * 7919 % 101) as f32 / 101.0) - 0.5)
        .collect();
    // The left half of each frame walked (labelled 0.7), the rest not.
    let labels: Vec<f32> = (0..2 * p)
        .map(|q| {
            if q % grid[1] < grid[1] / 2 {
                0.7
            } else {
                f32::NAN
            }
        })
        .collect();
    let mut wvn = WvnPredictor::new(shape, 2, WvnConfig::default(), 5).unwrap();
    let mut out = vec![0.0; shape.label_positions()];
    let step = |wvn: &mut WvnPredictor| {
        assert!(wvn.model.step(&features, &labels).unwrap().trained);
        wvn.mark_trained();
    };
    step(&mut wvn);
    let mut predictor = Predictor::Wvn(Box::new(wvn));
    assert!(predictor.predict(&features[..p * dim], &mut out).unwrap());
    let Predictor::Wvn(mut wvn) = predictor else {
        unreachable!()
    };
    let counted = allocations_in(|| {
        for _ in 0..20 {
            step(&mut wvn);
            TravPredictor::predict(wvn.as_mut(), &features[..p * dim], &mut out).unwrap();
        }
    });
    assert_eq!(counted, 0, "WVN: allocations after warm-up");
    assert!(out.iter().all(|v| (0.0..=1.0).contains(v)));
}
