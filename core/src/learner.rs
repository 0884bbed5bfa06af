//! The score-creation learner: base training and online continual learning of the score VAE
//! over sensor windows, with full bounded replay (paper, "Traversability score" and
//! "Experimental Settings": 13 base epochs on the first terrains, then 1 online epoch per new
//! terrain with a 20:80 old:new replay mix and the `L_INC` consistency loss).
//!
//! [`VaeLearner`] owns everything learned: weights, optimiser state, the frozen channel
//! normalisation, the reference latent `P_A` and the [`SensorReplay`]. It allocates in `new`
//! only; [`VaeLearner::learn`] reuses its buffers. It is what the runtime's trainer thread
//! runs and what `score-eval` drives directly.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::normalize::RunningNorm;
use crate::profile::{Profile, VaeSpec};
use crate::replay::SensorReplay;
use crate::score::ReferenceLatent;
use crate::vae::{Adam, LossReport, TrainBatch, VaeEncoder, VaeParams, VaeShape, VaeTrainer};
use crate::window_set::WindowSet;
use crate::CoreError;

/// Which phase a training job belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Base training on the first terrains: `base_epochs` at `base_lr`, no replay.
    Base,
    /// Online learning of new data: `online_epochs` at `online_lr`, 20:80 old:new replay.
    Online,
}

/// What one job did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct JobReport {
    pub steps: u64,
    pub windows: usize,
    pub last: LossReportSer,
    /// New windows the replay reservoir did not keep.
    pub replay_rejected: usize,
}

/// Serializable copy of [`LossReport`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LossReportSer {
    pub total: f32,
    pub kl: f32,
    pub rec: f32,
    pub vic: f32,
    pub inc: f32,
}

impl From<LossReport> for LossReportSer {
    fn from(l: LossReport) -> Self {
        LossReportSer {
            total: l.total,
            kl: l.kl,
            rec: l.rec,
            vic: l.vic,
            inc: l.inc,
        }
    }
}

/// All learned state that a checkpoint must carry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    pub params: VaeParams,
    pub adam: Adam,
    pub norm: RunningNorm,
    pub reference: Option<ReferenceLatent>,
    pub replay: SensorReplay,
    pub rng: ChaCha8Rng,
    pub steps: u64,
}

/// Base + online learner of the score VAE.
pub struct VaeLearner {
    shape: VaeShape,
    spec: VaeSpec,
    state: LearnerState,
    trainer: VaeTrainer,
    encoder: VaeEncoder,
    batch: TrainBatch,
    order: Vec<u32>,
    norm_scratch: Vec<f32>,
    mu: Vec<f32>,
    ref_acc: ReferenceLatent,
}

impl VaeLearner {
    /// Allocate everything for the profile's shapes; `max_job_windows` bounds a job. The
    /// training step runs on the calling thread.
    pub fn new(profile: &Profile, max_job_windows: usize, seed: u64) -> Result<Self, CoreError> {
        Self::with_threads(profile, max_job_windows, seed, 1)
    }

    /// As [`VaeLearner::new`], with the training step split over `threads` (1 or 2; results
    /// are bit-identical either way).
    pub fn with_threads(
        profile: &Profile,
        max_job_windows: usize,
        seed: u64,
        threads: usize,
    ) -> Result<Self, CoreError> {
        let shape = VaeShape::from_profile(profile)?;
        let spec = profile.vae.clone();
        let window_len = shape.w * shape.s;
        let state = LearnerState {
            params: VaeParams::init(shape, seed),
            adam: Adam::new(&VaeParams::init(shape, seed)),
            norm: RunningNorm::new(shape.s),
            reference: None,
            replay: SensorReplay::new(window_len, shape.latent, spec.replay_bytes),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_cafe),
            steps: 0,
        };
        Ok(VaeLearner {
            trainer: VaeTrainer::with_threads(shape, spec.batch, threads)?,
            encoder: VaeEncoder::new(shape),
            batch: TrainBatch::new(shape, spec.batch),
            order: Vec::with_capacity(max_job_windows),
            norm_scratch: vec![0.0; window_len],
            mu: vec![0.0; shape.latent],
            ref_acc: ReferenceLatent::new(shape.latent),
            shape,
            spec,
            state,
        })
    }

    pub fn shape(&self) -> VaeShape {
        self.shape
    }

    pub fn state(&self) -> &LearnerState {
        &self.state
    }

    /// Restore learned state (checkpoint resume). Shapes must match the profile.
    pub fn restore(&mut self, state: LearnerState) {
        self.state = state;
    }

    pub fn params(&self) -> &VaeParams {
        &self.state.params
    }

    /// `P_A` and its spread, once a reference was set.
    pub fn reference(&self) -> Option<&ReferenceLatent> {
        self.state.reference.as_ref()
    }

    /// Set the (frozen) channel normalisation used for every window from now on.
    pub fn set_norm(&mut self, norm: &RunningNorm) {
        self.state.norm = norm.clone();
    }

    pub fn norm(&self) -> &RunningNorm {
        &self.state.norm
    }

    /// Latent mean `P_t` of a raw window under the current weights.
    pub fn encode(&mut self, raw_window: &[f32], mu_out: &mut [f32]) -> Result<(), CoreError> {
        normalize_window(
            &self.state.norm,
            self.shape.s,
            raw_window,
            &mut self.norm_scratch,
        );
        self.encoder
            .encode(&self.state.params, &self.norm_scratch, mu_out)
    }

    /// Learn one job: the new windows of `set` for the phase's epochs (online jobs mix in
    /// replayed old windows with their `L_INC` targets), then store the new windows in the
    /// replay with their freshly learned latents. After a base job, the reference latent
    /// `P_A` is the mean latent of the set's reference windows (if any).
    pub fn learn(&mut self, set: &WindowSet, phase: Phase) -> Result<JobReport, CoreError> {
        let (epochs, lr) = match phase {
            Phase::Base => (self.spec.base_epochs, self.spec.base_lr),
            Phase::Online => (self.spec.online_epochs, self.spec.online_lr),
        };
        let b = self.spec.batch;
        let use_old = phase == Phase::Online && self.learned_count() > 0;
        let n_old = if use_old {
            ((b as f32 * self.spec.replay_old_fraction).round() as usize).min(b - 2)
        } else {
            0
        };
        let n_new_per_batch = b - n_old;
        let mut report = JobReport {
            windows: set.len(),
            ..JobReport::default()
        };
        let n = set.len();
        for _ in 0..epochs {
            self.order.clear();
            self.order.extend((0..n as u32).take(self.order.capacity()));
            self.order.shuffle(&mut self.state.rng);
            let mut start = 0;
            while start < self.order.len() {
                let end = (start + n_new_per_batch).min(self.order.len());
                if end - start + n_old < 2 {
                    break;
                }
                self.fill_batch(set, start, end, n_old);
                let loss = self.trainer.step(
                    &mut self.state.params,
                    &mut self.state.adam,
                    &self.batch,
                    lr,
                    &self.spec,
                    &mut self.state.rng,
                )?;
                report.last = loss.into();
                report.steps += 1;
                self.state.steps += 1;
                start = end;
            }
        }
        if phase == Phase::Base {
            self.compute_reference(set)?;
        }
        report.replay_rejected = self.store_learned(set)?;
        Ok(report)
    }

    fn learned_count(&self) -> usize {
        (0..self.state.replay.len())
            .filter(|&i| self.state.replay.meta(i).learned)
            .count()
    }

    fn fill_batch(&mut self, set: &WindowSet, start: usize, end: usize, n_old: usize) {
        let s = self.shape.s;
        let wl = self.shape.w * s;
        let l = self.shape.latent;
        let h = self.spec.vic_h_s;
        let mut k = 0;
        for idx in start..end {
            let i = self.order[idx] as usize;
            let p = set.positive(i, h);
            let a = &mut self.batch.anchors[k * wl..(k + 1) * wl];
            normalize_window(&self.state.norm, s, set.window(i), a);
            let q = &mut self.batch.positives[k * wl..(k + 1) * wl];
            normalize_window(&self.state.norm, s, set.window(p), q);
            self.batch.inc_mask[k] = false;
            self.batch.inc_target[k * l..(k + 1) * l].fill(0.0);
            k += 1;
        }
        let replay = &self.state.replay;
        let mut tries = 0;
        let mut added = 0;
        while added < n_old && tries < 64 * n_old.max(1) && !replay.is_empty() {
            tries += 1;
            let i = self.state.rng.gen_range(0..replay.len());
            if !replay.meta(i).learned {
                continue;
            }
            let p = replay.positive(i, h);
            let a = &mut self.batch.anchors[k * wl..(k + 1) * wl];
            normalize_window(&self.state.norm, s, replay.window(i), a);
            let q = &mut self.batch.positives[k * wl..(k + 1) * wl];
            normalize_window(&self.state.norm, s, replay.window(p), q);
            self.batch.inc_mask[k] = true;
            self.batch.inc_target[k * l..(k + 1) * l].copy_from_slice(replay.latent(i));
            k += 1;
            added += 1;
        }
        self.batch.len = k;
    }

    fn compute_reference(&mut self, set: &WindowSet) -> Result<(), CoreError> {
        let windows = (0..set.len())
            .filter(|&i| set.meta(i).reference)
            .map(|i| set.window(i));
        self.mean_reference(windows)
    }

    /// Set `P_A` from explicit reference windows (e.g. a named terrain in score-eval).
    pub fn set_reference_from(&mut self, windows: &[&[f32]]) -> Result<(), CoreError> {
        self.mean_reference(windows.iter().copied())
    }

    /// `P_A` = mean latent of `windows` under the current weights, with their spread (kept
    /// if there are none).
    fn mean_reference<'w>(
        &mut self,
        windows: impl Iterator<Item = &'w [f32]>,
    ) -> Result<(), CoreError> {
        self.ref_acc.clear();
        for w in windows {
            self.encode_mu(w)?;
            self.ref_acc.push(&self.mu);
        }
        if self.ref_acc.count() > 0 {
            // In place after the first time (no allocation on later reference updates).
            match &mut self.state.reference {
                Some(r) => r.copy_from(&self.ref_acc),
                None => self.state.reference = Some(self.ref_acc.clone()),
            }
        }
        Ok(())
    }

    /// Encode a raw window into the learner's own latent buffer `self.mu`.
    fn encode_mu(&mut self, raw_window: &[f32]) -> Result<(), CoreError> {
        normalize_window(
            &self.state.norm,
            self.shape.s,
            raw_window,
            &mut self.norm_scratch,
        );
        self.encoder
            .encode(&self.state.params, &self.norm_scratch, &mut self.mu)
    }

    fn store_learned(&mut self, set: &WindowSet) -> Result<usize, CoreError> {
        let mut rejected = 0;
        for i in 0..set.len() {
            let m = set.meta(i);
            let offered =
                self.state
                    .replay
                    .offer(set.window(i), m.t_end, m.segment, &mut self.state.rng);
            match offered {
                Some(slot) => {
                    self.encode_mu(set.window(i))?;
                    self.state.replay.set_latent(slot, &self.mu);
                }
                None => rejected += 1,
            }
        }
        Ok(rejected)
    }
}

/// Normalise a raw row-major `W x S` window with frozen channel statistics.
pub fn normalize_window(norm: &RunningNorm, s: usize, raw: &[f32], out: &mut [f32]) {
    for (r, o) in raw.chunks_exact(s).zip(out.chunks_exact_mut(s)) {
        norm.apply(r, o);
    }
}
