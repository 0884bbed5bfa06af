//! `cotrate bench vae-step`: one full score-VAE training step (batch 128, both windows of
//! each VICReg pair forward and backward, all four losses, Adam update) timed over repeated
//! runs, for comparison in the same session against `bench/pytorch_vae_step.py`.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use cotrate_core::profile::Profile;
use cotrate_core::vae::{Adam, TrainBatch, VaeParams, VaeShape, VaeTrainer};
use cotrate_core::CoreError;

/// The bench JSON (exact keys).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub median_ms: f64,
    pub min_ms: f64,
    pub runs: usize,
    pub threads: usize,
}

/// Time `runs` training steps after `warmup` untimed ones.
pub fn vae_step(
    profile: &Profile,
    warmup: usize,
    runs: usize,
    threads: usize,
    seed: u64,
) -> Result<BenchReport, CoreError> {
    let shape = VaeShape::from_profile(profile)?;
    let spec = &profile.vae;
    let n = spec.batch;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut batch = TrainBatch::new(shape, n);
    for x in batch.anchors.iter_mut().chain(batch.positives.iter_mut()) {
        *x = rng.gen_range(-1.0..1.0);
    }
    // 20:80 old:new, as in an online step: the old fifth carries L_INC targets.
    let n_old = (n as f32 * spec.replay_old_fraction) as usize;
    for k in 0..n_old {
        batch.inc_mask[k] = true;
    }
    for x in batch.inc_target.iter_mut() {
        *x = rng.gen_range(-1.0..1.0);
    }
    batch.len = n;
    let mut params = VaeParams::init(shape, seed);
    let mut adam = Adam::new(&params);
    let mut trainer = VaeTrainer::with_threads(shape, n, threads)?;
    let mut ms = Vec::with_capacity(runs.max(1));
    for i in 0..warmup + runs.max(1) {
        let t = Instant::now();
        trainer.step(
            &mut params,
            &mut adam,
            &batch,
            spec.online_lr,
            spec,
            &mut rng,
        )?;
        if i >= warmup {
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    ms.sort_by(f64::total_cmp);
    Ok(BenchReport {
        median_ms: ms[ms.len() / 2],
        min_ms: ms[0],
        runs: ms.len(),
        threads,
    })
}
