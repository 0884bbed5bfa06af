//! Zero-allocation proof for the signal path of `cotrate-core` (every stage allocates in `new`,
//! never per call: docs/architecture.md, "Conventions"): after `new`, `ChannelSync::push` / `pop_row`,
//! `WindowRing::push_row` / `copy_window`, `RunningNorm::update` / `apply`,
//! `TrailingMin::push`, the three baselines' `push_row`, `ReferenceLatent::push` / `score`
//! and `CostCalibration::score` / `fit_in_place` allocate nothing. Counted on this thread only
//! (a thread-local flag), so other tests running in parallel cannot disturb the count.

mod common;

use cotrate_core::baselines::{TorqueSource, TractionSource, VibrationSource};
use cotrate_core::normalize::RunningNorm;
use cotrate_core::profile::{ScoreMetric, ScoreSpec};
use cotrate_core::score::{CostCalibration, ReferenceLatent, TrailingMin};
use cotrate_core::source::ScoreSource;
use cotrate_core::sync::ChannelSync;
use cotrate_core::window::WindowRing;

use common::alloc::allocations_in;

common::alloc::install_counting_allocator!();

#[test]
fn signal_path_allocates_nothing_after_new() {
    let profile = common::husky_borealtc();
    let streams = common::borealtc_streams("SNOW", "06");
    // Merge once, outside the counted region: (channel, t, value) in time order.
    let mut samples: Vec<(usize, f64, f32)> = streams
        .iter()
        .enumerate()
        .flat_map(|(c, s)| s.iter().map(move |&(t, v)| (c, t, v)))
        .collect();
    samples.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    // A few bad samples so the drop paths run too.
    samples.insert(5000, (3, f64::NAN, 0.0));
    samples.insert(6000, (4, 1.0, f32::INFINITY));
    samples.insert(7000, (11, 1.0, 0.0));

    let s = profile.s();
    let mut sync = ChannelSync::new(&profile).unwrap();
    let mut ring = WindowRing::new(profile.w(), s);
    let mut norm = RunningNorm::new(s);
    let mut tmin = TrailingMin::for_profile(&profile).unwrap();
    let mut sources: Vec<Box<dyn ScoreSource>> = vec![
        Box::new(VibrationSource::new(&profile).unwrap()),
        Box::new(TractionSource::new(&profile).unwrap()),
        Box::new(TorqueSource::new(&profile).unwrap()),
    ];
    let mut reference = ReferenceLatent::new(profile.vae.latent);
    // Both score metrics (allocated here, outside the measured loop).
    let metrics = [
        ScoreSpec::default(),
        ScoreSpec {
            metric: ScoreMetric::Distance,
            scale: 3.0,
            ..ScoreSpec::default()
        },
    ];
    let calibration = CostCalibration::from_parts(1.0, 0.5);
    let mut row = vec![0.0f32; s];
    let mut normalised = vec![0.0f32; s];
    let mut window = vec![0.0f32; profile.w() * s];
    let mut latent = vec![0.0f32; profile.vae.latent];
    let mut cost_scratch = vec![0.0f32; 64];
    let mut fit_scratch: Vec<f32> = (0..64).map(|i| i as f32 * 0.1).collect();
    let mut fitted = 0.0f32;
    let (mut rows, mut costs, mut checksum) = (0usize, 0usize, 0.0f64);

    let mut cycle = |batch: &[(usize, f64, f32)]| {
        for &(c, t, v) in batch {
            let _ = sync.push(c, t, v);
            while let Some(meta) = sync.pop_row(&mut row) {
                rows += 1;
                norm.update(&row);
                norm.apply(&row, &mut normalised);
                ring.push_row(&normalised, meta.t, meta.valid);
                for (i, source) in sources.iter_mut().enumerate() {
                    if let Some(cost) = source.push_row(meta.t, &row) {
                        costs += 1;
                        cost_scratch[costs % 64] = cost;
                        checksum += f64::from(tmin.push(meta.t, calibration.score(cost)));
                        checksum += i as f64;
                    }
                }
                if ring.is_full() && ring.pushed().is_multiple_of(profile.window.stride as u64) {
                    ring.copy_window(&mut window);
                    norm.apply_in_place(&mut window[..s]);
                    latent.copy_from_slice(&window[..profile.vae.latent.min(window.len())]);
                    reference.push(&latent);
                    for spec in &metrics {
                        checksum += f64::from(reference.score(spec, &latent).unwrap_or(0.0));
                    }
                    checksum += f64::from(ring.window_valid() as u8);
                }
            }
        }
    };

    // Warm-up: the first 20 s (grid start, first full window, first PSD).
    let split = samples.iter().position(|x| x.1 > 20.0).unwrap();
    cycle(&samples[..split]);
    let counted = allocations_in(|| {
        cycle(&samples[split..]);
        fitted = CostCalibration::fit_in_place(&mut fit_scratch)
            .unwrap()
            .median;
    });
    assert_eq!(counted, 0, "allocations on the signal path after warm-up");
    assert!(
        rows > 10_000 && costs > 300 && checksum.is_finite(),
        "{rows} {costs} {checksum}"
    );
    assert!(cost_scratch.iter().all(|c| c.is_finite()) && (fitted - 3.15).abs() < 1e-5);
    assert_eq!(sync.drops().total(), 3);
}
