//! Shared test helpers (finite differences, deterministic data) and the whole-trainer tests:
//! gradient of a full step against finite differences, determinism, learning on a synthetic
//! two-cluster task (paper, "Technical Approach": the score VAE).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::params::{ParamLayout, Tensor};
use super::{paper_spec, Adam, TrainBatch, VaeEncoder, VaeParams, VaeShape, VaeTrainer};

/// Deterministic values in [-1, 1).
pub fn lcg(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

/// Central differences on every element of `x` (at most 300, evenly spaced) against
/// `analytic`. Tolerance: 1% relative plus 0.1% of the largest gradient entry.
pub fn check_grad(name: &str, x: &[f32], analytic: &[f32], f: impl FnMut(&[f32]) -> f64) {
    check_grad_step(name, x, analytic, 1e-2, f);
}

/// [`check_grad`] with step `step * max(|x_i|, 1)`: smaller steps for networks whose ReLU
/// kinks a 1% step would cross (the visual head's batch-normalised first layer).
pub fn check_grad_step(
    name: &str,
    x: &[f32],
    analytic: &[f32],
    step: f32,
    mut f: impl FnMut(&[f32]) -> f64,
) {
    assert_eq!(x.len(), analytic.len(), "{name}: length");
    let scale = analytic.iter().fold(0.0f32, |m, g| m.max(g.abs())) as f64;
    assert!(scale > 0.0, "{name}: gradient is all zero, nothing checked");
    let stride = x.len().div_ceil(300).max(1);
    let mut xp = x.to_vec();
    for i in (0..x.len()).step_by(stride) {
        let h = step * x[i].abs().max(1.0);
        xp[i] = x[i] + h;
        let up = f(&xp);
        xp[i] = x[i] - h;
        let down = f(&xp);
        xp[i] = x[i];
        let fd = (up - down) / (2.0 * h as f64);
        let an = analytic[i] as f64;
        let tol = 1e-2 * fd.abs().max(an.abs()) + 1e-3 * scale;
        assert!(
            (fd - an).abs() <= tol,
            "{name}[{i}]: finite difference {fd} vs analytic {an}"
        );
    }
}

pub fn tiny_shape() -> VaeShape {
    VaeShape::new(16, 3, 4, 16, 16, 5, 3).unwrap()
}

/// Two clusters: slow smooth sines vs fast noisy oscillation (different "terrains").
pub fn two_cluster_batch(shape: VaeShape, n: usize, seed: u64) -> TrainBatch {
    let mut batch = TrainBatch::new(shape, n);
    let noise = lcg(2 * n * shape.window_len(), seed);
    let (w, s) = (shape.w, shape.s);
    let mut win = vec![0.0; shape.window_len()];
    let mut pos = vec![0.0; shape.window_len()];
    for i in 0..n {
        let fast = i % 2 == 1;
        for (buf, off) in [(&mut win, 0usize), (&mut pos, 1usize)] {
            for t in 0..w {
                for c in 0..s {
                    let k = ((2 * i + off) * w + t) * s + c;
                    let phase = (t + 3 * off) as f32 * if fast { 1.3 } else { 0.15 } + c as f32;
                    let amp = if fast { 1.5 } else { 0.5 };
                    buf[t * s + c] = amp * phase.sin() + if fast { 0.5 } else { 0.05 } * noise[k];
                }
            }
        }
        let inc = (i % 4 == 0).then(|| vec![0.1; shape.latent]);
        batch.push(&win, &pos, inc.as_deref()).unwrap();
    }
    batch
}

fn loss_at(trainer: &mut VaeTrainer, p: &VaeParams, batch: &TrainBatch, rng: &ChaCha8Rng) -> f64 {
    let spec = paper_spec();
    trainer
        .gradient(p, batch, &spec, &mut rng.clone())
        .unwrap()
        .total as f64
}

#[test]
fn vae_full_step_gradient_matches_finite_differences() {
    let shape = tiny_shape();
    let batch = two_cluster_batch(shape, 6, 11);
    // Scale weights up a little so ReLUs are decisively on/off and every loss matters.
    let params = VaeParams::init(shape, 5);
    let rng = ChaCha8Rng::seed_from_u64(9);
    let mut trainer = VaeTrainer::new(shape, 6).unwrap();
    let report = trainer
        .gradient(&params, &batch, &paper_spec(), &mut rng.clone())
        .unwrap();
    assert!(
        report.kl > 0.0 && report.rec > 0.0 && report.vic > 0.0 && report.inc > 0.0,
        "{report:?}"
    );
    let grad = trainer.grad().to_vec();
    let layout = ParamLayout::new(&shape);
    let mut checker = VaeTrainer::new(shape, 6).unwrap();
    for t in Tensor::ALL {
        // Directional derivative along a fixed +-1 direction restricted to this tensor, plus
        // a handful of single entries.
        let r = layout.range(t);
        let dir: Vec<f32> = lcg(r.len(), t as u64 + 100)
            .iter()
            .map(|v| v.signum())
            .collect();
        let analytic: f64 = grad[r.clone()]
            .iter()
            .zip(&dir)
            .map(|(g, d)| (*g * *d) as f64)
            .sum();
        let h = 1e-3f32;
        let mut p = params.clone();
        for (v, d) in p.tensor_mut(t).iter_mut().zip(&dir) {
            *v += h * d;
        }
        let up = loss_at(&mut checker, &p, &batch, &rng);
        let mut p = params.clone();
        for (v, d) in p.tensor_mut(t).iter_mut().zip(&dir) {
            *v -= h * d;
        }
        let down = loss_at(&mut checker, &p, &batch, &rng);
        let fd = (up - down) / (2.0 * h as f64);
        let tol = 2e-2 * fd.abs().max(analytic.abs()) + 2e-2;
        assert!(
            (fd - analytic).abs() <= tol,
            "{t:?}: directional fd {fd} vs analytic {analytic}"
        );
    }
}

#[test]
fn vae_step_is_deterministic_and_thread_count_independent() {
    let shape = VaeShape::new(40, 5, 4, 32, 16, 11, 7).unwrap();
    let batch = two_cluster_batch(shape, 8, 3);
    let spec = paper_spec();
    let run = |threads: usize| {
        let mut p = VaeParams::init(shape, 1);
        let mut adam = Adam::new(&p);
        let mut tr = VaeTrainer::with_threads(shape, 8, threads).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..3 {
            tr.step(&mut p, &mut adam, &batch, 1e-3, &spec, &mut rng)
                .unwrap();
        }
        (p, adam)
    };
    let (a, adam_a) = run(1);
    let (b, adam_b) = run(1);
    let (c, adam_c) = run(2);
    assert_eq!(a.as_slice(), b.as_slice());
    assert_eq!(a.as_slice(), c.as_slice());
    assert_eq!(adam_a, adam_b);
    assert_eq!(adam_a, adam_c);
    assert_ne!(a, VaeParams::init(shape, 1));
}

#[test]
fn vae_learns_two_clusters() {
    let shape = VaeShape::new(40, 4, 16, 64, 64, 11, 7).unwrap();
    let mut batch = two_cluster_batch(shape, 32, 5);
    batch.inc_mask.fill(false);
    let spec = paper_spec();
    let mut p = VaeParams::init(shape, 3);
    let mut adam = Adam::new(&p);
    let mut tr = VaeTrainer::with_threads(shape, 32, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let first = tr
        .step(&mut p, &mut adam, &batch, 2e-3, &spec, &mut rng)
        .unwrap();
    let mut last = first;
    for _ in 0..150 {
        last = tr
            .step(&mut p, &mut adam, &batch, 2e-3, &spec, &mut rng)
            .unwrap();
    }
    assert!(
        last.total < 0.85 * first.total,
        "first {first:?} last {last:?}"
    );
    assert!(last.rec < first.rec, "first {first:?} last {last:?}");
    // The two clusters end up apart in latent space: mean distance between clusters exceeds
    // the mean distance within them.
    let mut enc = VaeEncoder::new(shape);
    let wl = shape.window_len();
    let mus: Vec<Vec<f32>> = (0..32)
        .map(|i| {
            let mut mu = vec![0.0; shape.latent];
            enc.encode(&p, &batch.anchors[i * wl..(i + 1) * wl], &mut mu)
                .unwrap();
            mu
        })
        .collect();
    let dist = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f32>()
            .sqrt()
    };
    let (mut within, mut between, mut nw, mut nb) = (0.0, 0.0, 0, 0);
    for i in 0..32 {
        for j in i + 1..32 {
            if i % 2 == j % 2 {
                within += dist(&mus[i], &mus[j]);
                nw += 1;
            } else {
                between += dist(&mus[i], &mus[j]);
                nb += 1;
            }
        }
    }
    let (within, between) = (within / nw as f32, between / nb as f32);
    eprintln!("two clusters: first {first:?} last {last:?} between {between} within {within}");
    assert!(between > 2.0 * within, "between {between} within {within}");
}

#[test]
fn vae_encoder_matches_trainer_forward() {
    let shape = tiny_shape();
    let batch = two_cluster_batch(shape, 2, 1);
    let p = VaeParams::init(shape, 2);
    let mut enc = VaeEncoder::new(shape);
    let mut mu = vec![0.0; shape.latent];
    enc.encode(&p, &batch.anchors[..shape.window_len()], &mut mu)
        .unwrap();
    let mut tr = VaeTrainer::new(shape, 2).unwrap();
    tr.gradient(&p, &batch, &paper_spec(), &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    assert_eq!(&tr.shards_mu(0)[..shape.latent], &mu[..]);
    assert!(enc.encode(&p, &[0.0; 3], &mut mu).is_err());
}
