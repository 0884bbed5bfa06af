//! The cyclic executive (DESIGN "The realtime shape"): rate groups driven by the input's
//! time, bounded input queues with counted drops, the proprioceptive score path and the
//! hand-over of training jobs and weights to and from the trainer thread.
//!
//! One cycle is one base period of the profile's sync grid. [`Executive::cycle`] drains the
//! input queue into the sync stage, then runs the due [`RATE_GROUPS`]: the proprio group
//! (every cycle) on every grid row that became available (window ring, training-set
//! collection, VAE scoring, trailing minimum, output), the learning group (10 Hz: weight
//! adoption at a cycle boundary, then job submission on the schedule). Everything is allocated in [`Executive::new`]; a counting-allocator test proves
//! `cycle` allocates nothing after warm-up.
//!
//! Determinism: in [`Mode::Deterministic`] a job submitted at cycle `c` is adopted at the
//! first learning-group cycle at or after `c + adopt_delay_cycles`, the executive waiting if
//! the trainer is late, so outputs do not depend on thread timing. In [`Mode::Live`] the cycle
//! never waits: results are adopted at the first learning-group cycle after they arrive.
//!
//! Windows are cut by [`StridedFrames`] and scores filtered by
//! [`TrailingMin::for_profile`], the same path `score-eval` takes. A training job that failed
//! on its data is counted (`train_jobs_failed`) and its cause kept
//! ([`Executive::last_train_failure`]); the weights in use stay, the next job goes on.

use heapless::Deque;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use cotrate_core::frames::{Frame, StridedFrames};
use cotrate_core::learner::{normalize_window, LearnerState, Phase};
use cotrate_core::normalize::RunningNorm;
use cotrate_core::pose::PoseBuffer;
use cotrate_core::profile::Profile;
use cotrate_core::score::{ReferenceLatent, TrailingMin};
use cotrate_core::sync::ChannelSync;
use cotrate_core::vae::{VaeEncoder, VaeParams, VaeShape};
use cotrate_core::window_set::{WindowMeta, WindowSet};
use cotrate_core::CoreError;

use crate::digest::Digest;
use crate::map_group::{MapGroup, MapSnapshot};
use crate::timing::{Timing, CYCLE};
use crate::trainer::{TrainJob, TrainResult, TrainerOptions, TrainerThread};
use crate::vision_group::VisionGroup;
use crate::vision_state::{VisionCounters, VisionSnapshot};
use crate::RuntimeError;

pub mod labels;
use labels::{LabelSource, TractionLabels};

pub use crate::rate_group::{Mode, RateGroup, RATE_GROUPS};

/// Executive settings that are not part of the robot profile.
#[derive(Debug, Clone)]
pub struct ExecutiveConfig {
    pub mode: Mode,
    pub seed: u64,
    pub trainer: TrainerOptions,
    /// Backbone ONNX file: with a profile camera, the vision rate group runs.
    pub vision_model: Option<std::path::PathBuf>,
    /// The score published and given to the vision group ([`labels`]; default the VAE's).
    pub labels: LabelSource,
}

impl Default for ExecutiveConfig {
    fn default() -> Self {
        ExecutiveConfig {
            mode: Mode::Deterministic,
            seed: 0,
            trainer: TrainerOptions::default(),
            vision_model: None,
            labels: LabelSource::Vae,
        }
    }
}

/// Samples the input queue holds between two cycles (a base period of every channel with
/// a wide margin); more are dropped and counted.
pub const INPUT_CAPACITY: usize = 4096;
/// Published scores kept until the driver drains them; the oldest is overwritten (counted).
pub const OUTPUT_CAPACITY: usize = 1024;

/// Rows the proprio group processes in one cycle at most (normally one per cycle).
pub const MAX_ROWS_PER_CYCLE: usize = 64;

/// One scalar sample for channel `channel` (profile order) at time `t` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub channel: u16,
    pub t: f64,
    pub value: f32,
}

/// Everything the executive counts. Drops are never silent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    pub cycles: u64,
    pub samples_in: u64,
    pub input_queue_dropped: u64,
    pub sync_dropped: u64,
    pub rows: u64,
    pub windows: u64,
    pub windows_invalid: u64,
    pub windows_scored: u64,
    pub job_windows_dropped: u64,
    pub train_jobs: u64,
    /// Jobs whose data made training fail (skipped; the weights in use stay).
    pub train_jobs_failed: u64,
    pub train_steps: u64,
    pub weight_adoptions: u64,
    pub outputs_overrun: u64,
    /// Odometry poses received for the pose buffer.
    pub poses_in: u64,
    /// Poses refused (non-finite, not after the previous one), or sent to a profile
    /// without `[pose]`.
    pub poses_dropped: u64,
}

/// Where the schedule stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
enum Stage {
    Collecting,
    Online,
}

/// A job in flight: its id, the cycle its result is due (deterministic mode) and, once
/// received, the result itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
struct InFlight {
    id: u64,
    due: u64,
}

/// The serialisable part of the executive (checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ExecState {
    sync: ChannelSync,
    frames: StridedFrames,
    norm: RunningNorm,
    tmin: TrailingMin,
    collecting: WindowSet,
    weights: VaeParams,
    reference: ReferenceLatent,
    scoring: bool,
    counters: Counters,
    /// Odometry poses (`odom <- base_link`) by stamp, when the profile has `[pose]`.
    poses: Option<PoseBuffer>,
    digest: Digest,
    cycle: u64,
    t0: Option<f64>,
    /// Time of cycle 0 (`None` until the first input); cycle k runs at `t_start + k / rate`.
    t_start: Option<f64>,
    segment: u32,
    stage: Stage,
    next_online_t: f64,
    next_job_id: u64,
    in_flight: Option<InFlight>,
}

/// A finished job kept across a checkpoint; it is adopted at the due cycle of the
/// restored `in_flight` entry.
#[derive(Clone, Serialize, Deserialize)]
pub struct ReadyResult {
    params: VaeParams,
    reference: Option<ReferenceLatent>,
    steps: u64,
    /// The job failed on its data (its cause is not carried across a checkpoint).
    failed: bool,
}

/// Everything a checkpoint holds.
#[derive(Serialize, Deserialize)]
pub struct Snapshot {
    pub profile_name: String,
    pub exec: ExecState,
    pub ready: Option<ReadyResult>,
    /// Samples queued for the next cycle.
    pub input: Vec<Sample>,
    /// Messages of the log consumed before the snapshot (set by the driver; resume skips
    /// exactly these, whatever their stamps).
    pub input_position: u64,
    pub learner: LearnerState,
    /// The vision group's state (a run with a backbone and a profile camera).
    pub vision: Option<VisionSnapshot>,
    /// The LiDAR and planning groups' state (profiles with a `[lidar]`).
    pub map: Option<MapSnapshot>,
}

/// The cyclic executive.
pub struct Executive {
    profile: Profile,
    mode: Mode,
    adopt_delay: u64,
    st: ExecState,
    trainer: TrainerThread,
    /// Result received in live mode or early in deterministic mode, waiting for its cycle.
    ready: Option<TrainResult>,
    restored_ready: Option<ReadyResult>,
    // Boxed: the trainer's jobs own `Box<WindowSet>`s, handed back and forth without copying.
    #[allow(clippy::vec_box)]
    spare_sets: Vec<Box<WindowSet>>,
    spare_weights: Option<Box<VaeParams>>,
    spare_reference: Option<Box<ReferenceLatent>>,
    /// Cause of the last failed training job (not part of checkpoints).
    last_train_failure: Option<CoreError>,
    input: Box<Deque<Sample, INPUT_CAPACITY>>,
    outputs: Box<Deque<(f64, f32), OUTPUT_CAPACITY>>,
    encoder: VaeEncoder,
    row: Vec<f32>,
    /// The row restricted to the VAE's channels (`Profile::vae_channels`).
    vae_row: Vec<f32>,
    vae_idx: Vec<usize>,
    window: Vec<f32>,
    normed: Vec<f32>,
    mu: Vec<f32>,
    /// The vision rate group (a backbone model and a profile camera given).
    vision: Option<VisionGroup>,
    /// The LiDAR and planning rate groups (profiles with a `[lidar]`).
    map: Option<MapGroup>,
    /// Traction scores in place of the VAE's ([`LabelSource::Traction`]).
    traction: Option<TractionLabels>,
    /// Execution time per rate group ([`crate::timing`]); never read by the groups.
    timing: Timing,
    /// What became of the profile's `[timing]` thread placement for the executive.
    policy_notes: Vec<String>,
}

impl Executive {
    /// Builds every stage, spawns the trainer threads and applies the profile's `[timing]`
    /// placement to the calling thread (the one that will drive the cycles).
    pub fn new(profile: &Profile, mut cfg: ExecutiveConfig) -> Result<Self, RuntimeError> {
        profile.validate()?;
        cfg.trainer.policy = profile.timing;
        let shape = VaeShape::from_profile(profile)?;
        // `s`: channels the VAE sees; the sync produces all `profile.s()` channels.
        let (s, w) = (shape.s, shape.w);
        let vae_idx = profile.vae_channel_indices()?;
        let wl = s * w;
        let rate = profile.window.base_rate_hz;
        let stride = profile.window.stride as f64;
        let sched = &profile.schedule;
        let per_base = (sched.base_train_s * rate / stride).ceil() as usize;
        let per_online = (sched.online_period_s * rate / stride).ceil() as usize;
        // A job holds one period's windows, slack for a late trainer in live mode, and never
        // more than the replay's byte budget could keep.
        let replay_windows = (profile.vae.replay_bytes / (wl * std::mem::size_of::<f32>())).max(16);
        let job_cap = (per_base.max(per_online) * 2 + 16).min(replay_windows);
        let st = ExecState {
            sync: ChannelSync::new(profile)?,
            frames: StridedFrames::for_profile(profile),
            norm: RunningNorm::new(s),
            tmin: TrailingMin::for_profile(profile)?,
            collecting: WindowSet::new(wl, job_cap),
            weights: VaeParams::init(shape, cfg.seed),
            reference: ReferenceLatent::new(shape.latent),
            scoring: false,
            counters: Counters::default(),
            poses: profile.pose.as_ref().map(|p| p.buffer()),
            digest: Digest::default(),
            cycle: 0,
            t0: None,
            t_start: None,
            segment: 0,
            stage: Stage::Collecting,
            next_online_t: f64::INFINITY,
            next_job_id: 0,
            in_flight: None,
        };
        let trainer = TrainerThread::spawn(profile, job_cap, cfg.seed, cfg.trainer.clone())?;
        let vision = crate::vision_group::load(
            profile,
            cfg.vision_model.as_deref(),
            cfg.seed,
            &cfg.trainer,
        )?;
        Ok(Executive {
            profile: profile.clone(),
            mode: cfg.mode,
            adopt_delay: sched.adopt_delay_cycles,
            spare_sets: vec![Box::new(WindowSet::new(wl, job_cap))],
            spare_weights: Some(Box::new(VaeParams::init(shape, cfg.seed))),
            spare_reference: Some(Box::new(ReferenceLatent::new(shape.latent))),
            last_train_failure: None,
            trainer,
            ready: None,
            restored_ready: None,
            input: Box::new(Deque::new()),
            outputs: Box::new(Deque::new()),
            encoder: VaeEncoder::new(shape),
            row: vec![0.0; profile.s()],
            vae_row: vec![0.0; s],
            vae_idx,
            window: vec![0.0; wl],
            normed: vec![0.0; wl],
            mu: vec![0.0; shape.latent],
            map: MapGroup::for_profile(profile, &profile.map, &profile.plan)?,
            vision,
            st,
            traction: match cfg.labels {
                LabelSource::Vae => None,
                LabelSource::Traction => Some(TractionLabels::new(profile)?),
            },
            timing: Timing::for_profile(profile),
            policy_notes: crate::timing::apply_executive_policy(&profile.timing),
        })
    }

    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    pub fn counters(&self) -> Counters {
        self.st.counters
    }

    /// Why the last failed training job failed (`counters().train_jobs_failed` counts them).
    pub fn last_train_failure(&self) -> Option<&CoreError> {
        self.last_train_failure.as_ref()
    }

    /// The sync stage's drops by reason.
    pub fn sync_drops(&self) -> cotrate_core::sync::DropCounters {
        self.st.sync.drops()
    }

    /// Execution times per rate group so far.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// One line per `[timing]` thread setting asked for: applied, or refused and why.
    pub fn policy_notes(&self) -> &[String] {
        &self.policy_notes
    }

    pub fn cycle_index(&self) -> u64 {
        self.st.cycle
    }

    /// Base period of the grid, seconds.
    pub fn period(&self) -> f64 {
        1.0 / self.profile.window.base_rate_hz
    }

    /// Run every cycle whose time is before `t` (input time drives the executive: call this
    /// before pushing samples stamped `t`). The first call starts the clock at `t`.
    pub fn advance_to(&mut self, t: f64) -> Result<(), RuntimeError> {
        let start = *self.st.t_start.get_or_insert(t);
        let period = self.period();
        loop {
            let next = start + self.st.cycle as f64 * period;
            if next >= t {
                return Ok(());
            }
            self.cycle(next)?;
        }
    }

    /// One more cycle at the end of the input, so queued samples are processed.
    pub fn finish(&mut self) -> Result<(), RuntimeError> {
        let start = self.st.t_start.unwrap_or(0.0);
        self.cycle(start + self.st.cycle as f64 * self.period())
    }

    /// The vision group's counters (`None` without vision).
    pub fn vision_counters(&self) -> Option<VisionCounters> {
        self.vision.as_ref().map(|v| v.counters())
    }

    /// Time of the first proprio row (`None` before it).
    pub fn start_time(&self) -> Option<f64> {
        self.st.t0
    }

    /// The vision group, if vision runs.
    pub fn vision_mut(&mut self) -> Option<&mut VisionGroup> {
        self.vision.as_mut()
    }

    /// Queue a decoded rgb8 camera frame for the vision group (ignored without vision).
    pub fn push_image(
        &mut self,
        stamp_ns: u64,
        frame_id: &str,
        width: usize,
        height: usize,
        rgb: &[u8],
    ) {
        if let Some(v) = self.vision.as_mut() {
            v.push_frame(stamp_ns, frame_id, width, height, rgb);
        }
    }

    /// Running output digest (hex), counters folded in.
    pub fn digest_hex(&self) -> String {
        let mut d = self.st.digest;
        if let Some(v) = &self.vision {
            let c = v.counters();
            d.u64(v.digest().value());
            for x in [
                c.maps,
                c.footprint_labels,
                c.head_train_steps,
                c.head_adoptions,
            ] {
                d.u64(x);
            }
        }
        let c = self.st.counters;
        for x in [
            c.windows_scored,
            c.train_steps,
            c.weight_adoptions,
            c.sync_dropped,
        ] {
            d.u64(x);
        }
        d.hex()
    }

    /// Queue one input sample; a full queue drops it (counted).
    pub fn push_sample(&mut self, s: Sample) -> bool {
        self.st.counters.samples_in += 1;
        if self.input.push_back(s).is_err() {
            self.st.counters.input_queue_dropped += 1;
            return false;
        }
        true
    }

    /// Record the odometry pose `odom <- base_link` at stamp `t` (s). Poses go straight into
    /// the bounded pose buffer (they are read by stamp, not by cycle); a refused pose is
    /// counted (`poses_dropped`) and the buffer keeps what it had.
    pub fn push_pose(&mut self, t: f64, pose: &Isometry3<f64>) -> bool {
        let c = &mut self.st.counters;
        c.poses_in += 1;
        let ok = self
            .st
            .poses
            .as_mut()
            .is_some_and(|b| b.push(t, pose).is_ok());
        if !ok {
            c.poses_dropped += 1;
        }
        ok
    }

    /// The odometry pose at stamp `t` (interpolated), if the buffer spans it.
    pub fn pose_at(&self, t: f64) -> Option<Isometry3<f64>> {
        self.st.poses.as_ref()?.at(t)
    }

    /// The oldest published `(t, score)` not yet taken.
    pub fn pop_output(&mut self) -> Option<(f64, f32)> {
        self.outputs.pop_front()
    }

    /// Hand every published `(t, score)` to `f`, oldest first.
    pub fn drain_outputs(&mut self, mut f: impl FnMut(f64, f32)) {
        while let Some((t, s)) = self.outputs.pop_front() {
            f(t, s);
        }
    }

    /// Run one cycle at time `now` (s). Allocation-free after warm-up.
    pub fn cycle(&mut self, now: f64) -> Result<(), RuntimeError> {
        let cycle = self.st.cycle;
        let t_cycle = self.timing.start();
        let t_group = t_cycle;
        // Input: drain the bounded queue into the sync stage (timed with the proprio group).
        while let Some(s) = self.input.pop_front() {
            if self.st.sync.push(s.channel as usize, s.t, s.value).is_err() {
                self.st.counters.sync_dropped += 1;
            }
        }
        // Proprio rate group (every cycle): the grid rows that became available, at most
        // MAX_ROWS_PER_CYCLE so a burst (a gap closing, a bogus far-future stamp) is spread
        // over the next cycles instead of overrunning this one.
        if self
            .st
            .cycle
            .is_multiple_of(RATE_GROUPS[0].period_cycles(self.profile.window.base_rate_hz))
        {
            let mut n = 0;
            while n < MAX_ROWS_PER_CYCLE {
                let Some(meta) = self.st.sync.pop_row(&mut self.row) else {
                    break;
                };
                self.proprio_row(meta.t, meta.valid);
                n += 1;
            }
            self.timing.stop(0, t_group, cycle);
        }
        // Learning rate group: adoption at a cycle boundary, then the training schedule.
        if self
            .st
            .cycle
            .is_multiple_of(RATE_GROUPS[1].period_cycles(self.profile.window.base_rate_hz))
        {
            let t_group = self.timing.start();
            self.adopt_due()?;
            self.schedule(now)?;
            let waited = self.trainer.take_waited_ns();
            self.timing.stop_waited(1, t_group, cycle, waited);
        }
        // Vision rate group: after the proprio outputs of this cycle are out.
        if self
            .st
            .cycle
            .is_multiple_of(RATE_GROUPS[2].period_cycles(self.profile.window.base_rate_hz))
        {
            if let Some(v) = self.vision.as_mut() {
                let t_group = self.timing.start();
                let poses = &self.st.poses;
                let pose_at = |t: f64| poses.as_ref()?.at(t);
                let maps = v.counters().maps;
                v.run(self.st.cycle, now, self.st.t0, self.mode, &pose_at)?;
                if v.counters().maps > maps {
                    hand_to_map(v, self.map.as_mut());
                }
                let waited = v.take_trainer_wait_ns();
                self.timing.stop_waited(2, t_group, cycle, waited);
            }
        }
        self.map_groups(now);
        self.timing.stop(CYCLE, t_cycle, cycle);
        self.st.cycle += 1;
        self.st.counters.cycles += 1;
        Ok(())
    }

    /// The LiDAR group (clouds into the voxel map) and the planning group (2.5-D map cut, A*
    /// to the goal, map and path folded into the digest), when the profile has a `[lidar]`.
    fn map_groups(&mut self, now: f64) {
        let Some(map) = self.map.as_mut() else {
            return;
        };
        let rate = self.profile.window.base_rate_hz;
        let poses = &self.st.poses;
        let pose_at = |t: f64| poses.as_ref()?.at(t);
        if self
            .st
            .cycle
            .is_multiple_of(RATE_GROUPS[3].period_cycles(rate))
        {
            let t_group = self.timing.start();
            map.lidar_cycle(&pose_at);
            self.timing.stop(3, t_group, self.st.cycle);
        }
        if self
            .st
            .cycle
            .is_multiple_of(RATE_GROUPS[4].period_cycles(rate))
        {
            let robot = pose_at(now).or_else(|| poses.as_ref()?.latest().map(|(_, p)| p));
            let t_group = self.timing.start();
            map.planning_cycle(now, robot);
            map.fold_digest(&mut self.st.digest);
            self.timing.stop(4, t_group, self.st.cycle);
        }
    }

    /// Queue a decoded `sensor_msgs/PointCloud2` stamped `t` (s) for the LiDAR group; a bad
    /// layout or a full queue is counted ([`MapGroup::counters`]). False without a `[lidar]`.
    pub fn push_cloud(&mut self, t: f64, cloud: &cotrate_adapters::ros2_msgs::PointCloud2) -> bool {
        self.map.as_mut().is_some_and(|m| m.push_cloud(t, cloud))
    }

    /// Set (or clear) the planning goal (m, `odom`). False without a `[lidar]` or for a
    /// non-finite goal (counted).
    pub fn set_goal(&mut self, goal: Option<[f64; 2]>) -> bool {
        self.map.as_mut().is_some_and(|m| m.set_goal(goal))
    }

    /// The LiDAR and planning groups (map, path, counters), if the profile has a `[lidar]`.
    pub fn map(&self) -> Option<&MapGroup> {
        self.map.as_ref()
    }

    fn proprio_row(&mut self, t: f64, valid: bool) {
        for (dst, &i) in self.vae_row.iter_mut().zip(&self.vae_idx) {
            *dst = self.row[i];
        }
        let st = &mut self.st;
        st.counters.rows += 1;
        let t0 = *st.t0.get_or_insert(t);
        if let Some(traction) = self.traction.as_mut() {
            let (rel, sched) = (t - t0, &self.profile.schedule);
            let reference = rel >= sched.reference_start_s && rel <= sched.reference_end_s;
            traction.push_row(t, &self.row, valid, reference);
        }
        if valid && st.stage == Stage::Collecting {
            st.norm.update(&self.vae_row);
        }
        let frame = st.frames.push_row(&self.vae_row, t, valid);
        if !valid {
            // A gap: windows before and after it are different segments for VICReg.
            st.segment = st.segment.wrapping_add(1);
        }
        match frame {
            Frame::NotDue => return,
            Frame::Invalid => {
                st.counters.windows += 1;
                st.counters.windows_invalid += 1;
                return;
            }
            Frame::Ready => st.counters.windows += 1,
        }
        st.frames.copy_window(&mut self.window);
        let rel = t - t0;
        let sched = &self.profile.schedule;
        let meta = WindowMeta {
            t_end: t,
            segment: st.segment,
            reference: rel >= sched.reference_start_s && rel <= sched.reference_end_s,
        };
        // A full job set (live mode, late trainer) rejects the window: counted.
        if st.collecting.push(&self.window, meta).is_err() {
            st.counters.job_windows_dropped += 1;
        }
        if st.scoring {
            normalize_window(&st.norm, self.vae_row.len(), &self.window, &mut self.normed);
            if self
                .encoder
                .encode(&st.weights, &self.normed, &mut self.mu)
                .is_err()
            {
                // Shapes are fixed at `new`; an error here means corrupted state: count it.
                st.counters.windows_invalid += 1;
                return;
            }
            // Scoring is on only once a reference was adopted; NaN otherwise.
            let raw = match self.traction.as_mut() {
                Some(traction) => traction.score(),
                None => st
                    .reference
                    .score(&self.profile.score, &self.mu)
                    .unwrap_or(f32::NAN),
            };
            let score = st.tmin.push(t, raw);
            if let Some(v) = self.vision.as_mut() {
                v.push_window(t, score);
            }
            st.counters.windows_scored += 1;
            st.digest.f64(t);
            st.digest.f32(score);
            if self.outputs.is_full() {
                self.outputs.pop_front();
                st.counters.outputs_overrun += 1;
            }
            let _ = self.outputs.push_back((t, score));
        } else if let Some(v) = self.vision.as_mut() {
            // No score before the VAE's reference exists, but the footprint still marks
            // which keyframe patches the robot walked on: the terrain regions `F_A` is
            // sampled from (the reference interval usually ends before base training).
            v.push_window(t, f32::NAN);
        }
    }

    fn schedule(&mut self, now: f64) -> Result<(), RuntimeError> {
        let Some(t0) = self.st.t0 else { return Ok(()) };
        let rel = now - t0;
        let (base_train_s, online_period_s) = (
            self.profile.schedule.base_train_s,
            self.profile.schedule.online_period_s,
        );
        match self.st.stage {
            Stage::Collecting if rel >= base_train_s && self.st.collecting.len() >= 2 => {
                self.st.norm.freeze();
                self.submit(Phase::Base)?;
                self.st.stage = Stage::Online;
                self.st.next_online_t = rel + online_period_s;
            }
            Stage::Online
                if rel >= self.st.next_online_t
                    && self.st.collecting.len() >= 2
                    && self.st.in_flight.is_none()
                    && self.ready.is_none() =>
            {
                self.submit(Phase::Online)?;
                self.st.next_online_t = rel + online_period_s;
            }
            _ => {}
        }
        Ok(())
    }

    fn submit(&mut self, phase: Phase) -> Result<(), RuntimeError> {
        let (Some(mut fresh), Some(out), Some(out_reference)) = (
            self.spare_sets.pop(),
            self.spare_weights.take(),
            self.spare_reference.take(),
        ) else {
            return Ok(()); // live mode with a late trainer: keep collecting
        };
        // Swap contents, not boxes: the filled set travels in the recycled box.
        fresh.clear();
        std::mem::swap(&mut self.st.collecting, &mut *fresh);
        // The frozen statistics travel once, with the base job (warm-up, before the
        // zero-allocation steady state).
        let norm = (phase == Phase::Base).then(|| Box::new(self.st.norm.clone()));
        let id = self.st.next_job_id;
        self.st.next_job_id += 1;
        self.trainer.submit(TrainJob {
            id,
            cycle: self.st.cycle,
            phase,
            set: fresh,
            norm,
            out,
            out_reference,
        })?;
        self.st.in_flight = Some(InFlight {
            id,
            due: self.st.cycle + self.adopt_delay,
        });
        self.st.counters.train_jobs += 1;
        Ok(())
    }

    fn adopt_due(&mut self) -> Result<(), RuntimeError> {
        let Some(job) = self.st.in_flight else {
            return Ok(());
        };
        if let Some(r) = self.restored_ready.take() {
            if self.st.cycle >= job.due {
                if r.failed {
                    self.st.counters.train_jobs_failed += 1;
                } else {
                    self.st.weights = r.params;
                    self.adopted(r.reference.as_ref(), r.steps);
                }
                self.st.in_flight = None;
            } else {
                self.restored_ready = Some(r);
            }
            return Ok(());
        }
        if self.ready.is_none() {
            self.ready = match self.mode {
                Mode::Deterministic if self.st.cycle >= job.due => {
                    Some(self.trainer.wait_result(job.id)?)
                }
                Mode::Deterministic => None,
                Mode::Live => self.trainer.try_result()?,
            };
        }
        let due = match self.mode {
            Mode::Deterministic => self.st.cycle >= job.due,
            Mode::Live => true,
        };
        if due {
            if let Some(r) = self.ready.take() {
                self.adopt(r);
                self.st.in_flight = None;
            }
        }
        Ok(())
    }

    /// Swap the back buffer in at the cycle boundary and recycle every box; a failed job
    /// is counted instead, its cause kept, and the weights in use stay.
    fn adopt(&mut self, mut r: TrainResult) {
        match r.outcome {
            Ok(report) => {
                std::mem::swap(&mut self.st.weights, &mut *r.params);
                self.adopted(Some(&*r.reference), report.steps);
            }
            Err(cause) => {
                self.st.counters.train_jobs_failed += 1;
                self.last_train_failure = Some(cause);
            }
        }
        self.spare_weights = Some(r.params);
        self.spare_reference = Some(r.reference);
        self.spare_sets.push(r.set);
    }

    /// Bookkeeping of an adoption: a set reference latent (from base training on, refreshed
    /// under every new encoder if the profile says so) is copied in and turns scoring on.
    fn adopted(&mut self, reference: Option<&ReferenceLatent>, steps: u64) {
        if let Some(reference) = reference.filter(|r| r.count() > 0) {
            self.st.reference.copy_from(reference);
            self.st.scoring = true;
        }
        self.st.counters.train_steps += steps;
        self.st.counters.weight_adoptions += 1;
    }

    /// Wait for the trainer to finish everything and capture all state (checkpoint). The
    /// run may go on afterwards exactly as if no snapshot had been taken.
    pub fn snapshot(&mut self) -> Result<Snapshot, RuntimeError> {
        if let (Some(job), None, None) = (self.st.in_flight, &self.ready, &self.restored_ready) {
            self.ready = Some(self.trainer.wait_result(job.id)?);
        }
        let ready = match (&self.ready, &self.restored_ready, self.st.in_flight) {
            (Some(r), _, Some(_)) => Some(ReadyResult {
                params: (*r.params).clone(),
                reference: Some((*r.reference).clone()),
                steps: r.outcome.as_ref().map_or(0, |rep| rep.steps),
                failed: r.outcome.is_err(),
            }),
            (None, Some(r), _) => Some(r.clone()),
            _ => None,
        };
        Ok(Snapshot {
            profile_name: self.profile.name.clone(),
            exec: self.st.clone(),
            ready,
            input: self.input.iter().copied().collect(),
            input_position: 0,
            learner: *self.trainer.snapshot()?,
            vision: self
                .vision
                .as_mut()
                .map(VisionGroup::snapshot)
                .transpose()?,
            map: self.map.as_ref().map(MapGroup::snapshot),
        })
    }

    /// Resume from a snapshot taken by [`Executive::snapshot`] with the same profile.
    pub fn restore(&mut self, snap: Snapshot) -> Result<(), RuntimeError> {
        let what = |v: bool| if v { "vision state" } else { "no vision state" }.to_string();
        let map_ok = match (self.map.as_mut(), snap.map) {
            (Some(m), Some(s)) => m.restore(s),
            (m, s) => m.is_none() && s.is_none(),
        };
        if !map_ok {
            return Err(RuntimeError::CheckpointMap);
        }
        match (self.vision.as_mut(), snap.vision) {
            (Some(v), Some(s)) => v.restore(s)?,
            (None, None) => {}
            (v, s) => {
                return Err(RuntimeError::CheckpointVision {
                    expected: what(v.is_some()),
                    found: what(s.is_some()),
                })
            }
        }
        self.st = snap.exec;
        self.ready = None;
        self.restored_ready = snap.ready;
        self.input.clear();
        for s in snap.input {
            if self.input.push_back(s).is_err() {
                self.st.counters.input_queue_dropped += 1;
            }
        }
        self.trainer.restore(Box::new(snap.learner))?;
        Ok(())
    }

    // Accessors for hosts that drive the executive by hand (the C ABI).

    /// Time of cycle `k` (s), as [`Executive::advance_to`] runs it; `None` before the first
    /// input started the clock.
    pub fn cycle_time(&self, k: u64) -> Option<f64> {
        Some(self.st.t_start? + k as f64 * self.period())
    }

    /// Queue a cloud of `points` (x y z in the LiDAR frame) stamped `t` (s) for the LiDAR
    /// group, as [`Executive::push_cloud`] does with a decoded one. False without a `[lidar]`
    /// or when it was not queued (counted, [`MapGroup::push_points`]).
    pub fn push_points(&mut self, t: f64, points: &[[f32; 3]]) -> bool {
        self.map.as_mut().is_some_and(|m| m.push_points(t, points))
    }
}

/// The vision group's new traversability map into the LiDAR group's predictions (paper:
/// points take the traversability of the camera prediction they project into).
fn hand_to_map(v: &VisionGroup, map: Option<&mut MapGroup>) {
    let (Some(m), Some(map)) = (v.last_map(), map) else {
        return;
    };
    if let Ok(img) = cotrate_core::map::TravImage::new(&m.values, m.size[1], m.size[0]) {
        map.push_prediction(m.stamp_ns as f64 * 1e-9, &img);
    }
}
