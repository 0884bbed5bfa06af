//! Unit tests of the score stage.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{cosine_score, distance_score, CostCalibration, ReferenceLatent, TrailingMin};
use crate::profile::{ScoreMetric, ScoreSpec};

#[test]
fn cosine_score_maps_to_unit_interval() {
    assert!((cosine_score(&[1.0, 2.0], &[2.0, 4.0]) - 1.0).abs() < 1e-7);
    assert!(cosine_score(&[1.0, 2.0], &[-2.0, -4.0]).abs() < 1e-7);
    assert!((cosine_score(&[1.0, 0.0], &[0.0, 3.0]) - 0.5).abs() < 1e-7);
    // 60 degrees: cos = 0.5 -> 0.75.
    let s = cosine_score(&[1.0, 0.0], &[0.5, 0.75f32.sqrt()]);
    assert!((s - 0.75).abs() < 1e-6, "{s}");
    assert_eq!(cosine_score(&[0.0, 0.0], &[1.0, 1.0]), 0.5);
    assert!(cosine_score(&[f32::NAN, 0.0], &[1.0, 1.0]).is_nan());
}

#[test]
fn distance_score_is_a_gaussian_kernel() {
    assert_eq!(distance_score(&[1.0, 2.0], 1.0, &[1.0, 2.0]), 1.0);
    let s = distance_score(&[0.0, 0.0], 2.0, &[3.0, 4.0]); // d = 5, b = 2
    assert!((s - (-25.0f32 / 8.0).exp()).abs() < 1e-7, "{s}");
    // Monotone in the distance, and a zero bandwidth is floored, not a division by zero.
    assert!(distance_score(&[0.0], 1.0, &[0.5]) > distance_score(&[0.0], 1.0, &[1.0]));
    assert_eq!(distance_score(&[0.0], 0.0, &[0.0]), 1.0);
    assert_eq!(distance_score(&[0.0], 0.0, &[1.0]), 0.0);
    assert!(distance_score(&[f32::NAN], 1.0, &[0.0]).is_nan());
}

#[test]
fn reference_latent_is_the_mean_of_pushed_latents() {
    let mut r = ReferenceLatent::new(3);
    let cosine = ScoreSpec::default();
    assert!(r.mean().is_none() && r.score(&cosine, &[1.0, 0.0, 0.0]).is_none());
    let latents = [[1.0, 2.0, 3.0], [3.0, 2.0, 1.0], [2.0, 5.0, -1.0]];
    for l in &latents {
        assert!(r.push(l));
    }
    assert!(!r.push(&[f32::NAN, 0.0, 0.0]));
    assert_eq!(r.count(), 3);
    assert_eq!(r.mean().unwrap(), &[2.0, 3.0, 1.0]);
    assert!((r.score(&cosine, &[4.0, 6.0, 2.0]).unwrap() - 1.0).abs() < 1e-7);
    // Spread: RMS distance to the mean, sqrt((6 + 2 + 8) / 3).
    let spread = (16.0f32 / 3.0).sqrt();
    assert!((r.spread() - spread).abs() < 1e-5, "{}", r.spread());
    let distance = ScoreSpec {
        metric: ScoreMetric::Distance,
        scale: 2.0,
        ..ScoreSpec::default()
    };
    assert_eq!(r.score(&distance, &[2.0, 3.0, 1.0]), Some(1.0));
    // One bandwidth (2 spreads) away: exp(-1/2).
    let b = 2.0 * spread;
    let s = r.score(&distance, &[2.0 + b, 3.0, 1.0]).unwrap();
    assert!((s - (-0.5f32).exp()).abs() < 1e-6, "{s}");
    let fixed = ReferenceLatent::from_mean(&[2.0, 3.0, 1.0], 0.5);
    assert_eq!(fixed.mean(), r.mean());
    assert_eq!(fixed.spread(), 0.5);
    let mut copy = ReferenceLatent::new(3);
    copy.copy_from(&r);
    assert_eq!(copy, r);
    r.clear();
    assert!(r.mean().is_none() && r.spread() == 0.0);
}

#[test]
fn trailing_min_matches_brute_force_on_random_data() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for window_s in [0.0, 0.35, 2.5, 10.0] {
        let mut tmin = TrailingMin::new(window_s, 4096).unwrap();
        let mut history: Vec<(f64, f32)> = Vec::new();
        let mut t = 0.0;
        for _ in 0..3000 {
            t += rng.gen_range(0.0..0.1); // repeated times included
            let v = if rng.gen_bool(0.02) {
                f32::NAN
            } else {
                rng.gen_range(0.0..1.0)
            };
            let got = tmin.push(t, v);
            if !v.is_nan() {
                history.push((t, v));
            }
            let want = history
                .iter()
                .filter(|(ti, _)| *ti >= t - window_s)
                .map(|&(_, v)| v)
                .fold(f32::INFINITY, f32::min);
            if want.is_finite() {
                assert_eq!(got, want, "window {window_s} t {t}");
            } else {
                assert!(got.is_nan());
            }
        }
        assert_eq!(tmin.overflows(), 0);
    }
}

#[test]
fn trailing_min_counts_overflow_and_clamps_backwards_time() {
    let mut tmin = TrailingMin::new(10.0, 3).unwrap();
    for (i, v) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
        tmin.push(i as f64, v);
    }
    assert_eq!(tmin.overflows(), 1);
    assert_eq!(tmin.current(), Some(0.2));
    // A time going backwards counts as the last time: nothing expires.
    assert_eq!(tmin.push(-100.0, 0.25), 0.2);
    tmin.reset();
    assert_eq!(tmin.current(), None);
}

#[test]
fn cost_calibration_is_one_at_the_reference_and_halves_per_scale() {
    let reference: Vec<f32> = (0..101)
        .map(|i| 10.0 + (i as f32 - 50.0) * 0.05)
        .chain([f32::NAN, 1e6])
        .collect();
    let cal = CostCalibration::fit(&reference).unwrap();
    // 10 +- 2.5 plus one outlier: median 10.025, MAD 1.275 (the outlier barely moves them).
    assert!((cal.median - 10.025).abs() < 1e-4, "{cal:?}");
    assert!((cal.scale - 1.4826 * 1.275).abs() < 1e-3, "{cal:?}");
    assert_eq!(cal.score(cal.median), 1.0);
    assert_eq!(cal.score(0.0), 1.0);
    assert!((cal.score(cal.median + cal.scale) - 0.5).abs() < 1e-6);
    assert!((cal.score(cal.median + 3.0 * cal.scale) - 0.125).abs() < 1e-6);
    assert!(cal.score(f32::NAN).is_nan());
    // A constant reference gets the relative floor on its scale.
    let flat = CostCalibration::fit(&[4.0; 10]).unwrap();
    assert!((flat.scale - 0.4).abs() < 1e-6);
    assert!(CostCalibration::fit(&[f32::NAN]).is_err());
}
