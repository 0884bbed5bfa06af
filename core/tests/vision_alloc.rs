//! Zero-allocation proof for the vision path (paper, "Visual Traversability Estimation
//! Model"; STYLE: "a counting allocator test proves it"): after `new`, pushing keyframes,
//! projecting footprints, building terrain masks, head inference, sampling `F_A`, head
//! training steps with replay loss, and the replay buffers (`B^T` pushes, FPS update, stored
//! outputs, feature cut-mix) allocate nothing, frame after frame.

mod common;

use common::alloc::allocations_in;
use common::scene::camera_overhead;
use cotrate_core::vision::{
    traversability_map, FeatureReplay, FootprintProjector, HeadParams, HeadShape, HeadTrainer,
    KeyframeStore, PushOutcome, ReferenceFeature, TerrainMasks, VisionConfig, VisualHead,
};
use nalgebra::Isometry3;
use rand::SeedableRng;

common::alloc::install_counting_allocator!();

#[test]
fn vision_stages_allocate_nothing_after_new() {
    let cfg = VisionConfig {
        keyframe_capacity: 4,
        ..VisionConfig::default()
    };
    let (grid, dim) = ([16, 16], 32);
    let (camera, odom_from_camera) = camera_overhead();
    let mut store = KeyframeStore::new(&cfg, &camera, [224, 224], grid, dim).unwrap();
    let projector = FootprintProjector::new(&cfg).unwrap();
    let mut masks = TerrainMasks::new(grid[0] * grid[1], dim);
    let shape = HeadShape::new(&cfg, grid, dim).unwrap();
    let mut params = HeadParams::init(shape, 1);
    let mut head = VisualHead::new(shape, 1);
    let mut trainer = HeadTrainer::new(&cfg, shape).unwrap();
    let mut reference = ReferenceFeature::new(shape.channels);
    let mut replay = FeatureReplay::new(&cfg, &shape).unwrap();
    let mut targets = vec![0.0; 2 * shape.patches() * shape.channels];
    let mut pasted_labels = vec![f32::NAN; 2 * shape.patches()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    // Two terrains: the left half of the grid and the right half.
    let features: Vec<f32> = (0..grid[0] * grid[1] * dim)
        .map(|i| {
            let (p, k) = (i / dim, i % dim);
            f32::from(u8::from((p % grid[1] < grid[1] / 2) == (k < dim / 2)))
                + 0.01 * ((i * 7919 % 101) as f32 / 101.0)
        })
        .collect();
    let mut batch = vec![0.0; 2 * features.len()];
    let mut labels = vec![f32::NAN; 2 * shape.label_positions()];
    let mut f_a = vec![0.0; shape.channels];
    let mut map = vec![0.0; shape.label_positions()];
    let mut reports = Vec::with_capacity(16);

    let mut frame = |k: usize| {
        let stamp = k as f64;
        let pushed = store.push(stamp, &odom_from_camera, &features).unwrap();
        // The robot drives along -x on the left terrain (odom y > 0 is image left).
        let pose = Isometry3::translation(-(k as f64), 10.0, 0.0);
        let proj = projector
            .project(&mut store, stamp + 0.5, &pose, Some(0.8))
            .unwrap();
        let kf = store.get(store.len() - 1).unwrap();
        let mask = masks
            .build(kf.features, kf.score_sum, kf.weight, cfg.mask_threshold)
            .unwrap();
        let out = head.forward(&mut params, kf.features, None).unwrap();
        reference.add_samples(out, |q| q % 2 == 0, cfg.reference_samples, &mut rng);
        reference.mean(&mut f_a).unwrap();
        traversability_map(&f_a, out, &mut map);
        batch[..features.len()].copy_from_slice(kf.features);
        batch[features.len()..].copy_from_slice(kf.features);
        // Feature cut-mix into the second map, with B^R's stored outputs as targets.
        let n = shape.patches() * shape.channels;
        targets[..n].fill(f32::NAN);
        let pasted = replay.cut_mix(
            &mut batch[features.len()..],
            masks.t_v(),
            &mut targets[n..],
            &mut pasted_labels[shape.patches()..],
            k,
        );
        // T_V at patch resolution, nearest up to the label grid.
        let [_, lw] = shape.label_grid();
        for (q, l) in labels.iter_mut().enumerate() {
            let q = q % shape.label_positions();
            let p = (q / lw / shape.label_scale) * grid[1] + q % lw / shape.label_scale;
            *l = masks.t_v()[p];
        }
        let step = trainer
            .step(
                &mut params,
                &batch,
                &labels,
                Some(&targets),
                Some(&pasted_labels),
                &f_a,
            )
            .unwrap();
        for p in (0..grid[0] * grid[1]).filter(|&p| masks.t_v()[p].is_finite()) {
            replay
                .push_temp(&kf.features[p * dim..(p + 1) * dim], masks.t_v()[p])
                .unwrap();
        }
        let kept = replay.update();
        replay.store_targets(&mut head, &mut params).unwrap();
        assert!(k == 0 || pasted > 0, "cut-mix pastes once B^R is filled");
        (pushed, proj, mask, step, map[0], kept)
    };
    frame(0);
    let counted = allocations_in(|| {
        for k in 1..=8 {
            reports.push(frame(k));
        }
    });
    assert_eq!(counted, 0, "allocations on the vision path after new");
    for (pushed, proj, mask, step, m, kept) in &reports {
        assert!(*kept > 1, "FPS keeps more than one labelled feature");
        assert_eq!(*pushed, PushOutcome::Stored);
        assert!(
            proj.keyframes_labelled >= 1 && proj.samples_landed >= 64,
            "{proj:?}"
        );
        assert!(
            mask.footprint_patches >= 1 && mask.joined_patches > 50,
            "{mask:?}"
        );
        assert!(step.labelled > 0 && step.align_loss.is_finite(), "{step:?}");
        assert!(
            step.replayed > 0 && step.replay_loss.is_finite(),
            "{step:?}"
        );
        assert!((0.0..=1.0).contains(m));
    }
}

#[test]
fn vision_augmentation_and_closer_targets_allocate_nothing_after_new() {
    use cotrate_core::vision::augment::ImageAugment;
    use cotrate_core::vision::ReplayTargets;
    let (w, h) = (64, 48);
    let mut aug = ImageAugment::new(w, h).unwrap();
    let rgb: Vec<u8> = (0..3 * w * h).map(|i| (i % 251) as u8).collect();
    let mut out = vec![0u8; rgb.len()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cfg = VisionConfig {
        replay_targets: ReplayTargets::Closer,
        replay_features: 8,
        ..VisionConfig::default()
    };
    let shape = HeadShape::new(&cfg, [4, 4], 6).unwrap();
    let mut params = HeadParams::init(shape, 1);
    let mut head = VisualHead::new(shape, 1);
    let mut replay = FeatureReplay::new(&cfg, &shape).unwrap();
    for i in 0..8 {
        let f: Vec<f32> = (0..6).map(|k| ((i * 7 + k) % 5) as f32 - 2.0).collect();
        replay.push_temp(&f, 0.1 * i as f32).unwrap();
    }
    replay.update();
    replay.store_targets(&mut head, &mut params).unwrap();
    let f_a = vec![1.0; shape.channels];
    let n = allocations_in(|| {
        for _ in 0..8 {
            aug.apply(&rgb, &mut out, &mut rng).unwrap();
            replay
                .improve_targets(&mut head, &mut params, &f_a)
                .unwrap();
        }
    });
    assert_eq!(n, 0);
}
