//! The cyclic executive (DESIGN "The realtime shape"): rate groups driven by the input's
//! time, bounded input queues with counted drops, the proprioceptive score path and the
//! hand-over of training jobs and weights to and from the trainer thread; the perception and
//! map lanes fed and ticked ([`crate::lane`]).
//!
//! One cycle is one base period of the profile's sync grid. [`Executive::cycle`] runs on the
//! caller's thread, the proprioceptive lane: it drains the input queue into the sync stage,
//! runs the proprio group (every cycle) on every grid row that became available (window
//! ring, training-set collection, VAE scoring, trailing minimum, output) and the learning
//! group (10 Hz: weight adoption at a cycle boundary, then job submission on the schedule),
//! then issues the ticks of the lanes whose groups are due: the perception lane
//! ([`crate::perception_lane`], the vision group) and the map lane ([`crate::map_lane`], the
//! LiDAR and planning groups). Scored windows, camera frames, clouds, poses and goals reach
//! those lanes as commands in the order they were issued, so a lane's work does not depend
//! on when its thread runs. Everything is allocated in [`Executive::new`]; counting-allocator
//! tests prove every lane allocates nothing per cycle after warm-up.
//!
//! Determinism: in [`Mode::Deterministic`] a job submitted at cycle `c` is adopted at the
//! first learning-group cycle at or after `c + adopt_delay_cycles`, the executive waiting if
//! the trainer is late, so outputs do not depend on thread timing; the map lane takes the
//! perception lane's maps of cycle `c` at its own tick `c`, waiting for the perception lane
//! if it is late. In [`Mode::Live`] nothing waits: results are adopted when they arrive, and
//! a lane that is behind skips ticks (counted).
//!
//! Windows are cut by [`StridedFrames`] and scores filtered by
//! [`TrailingMin::for_profile`], the same path `score-eval` takes. A training job that failed
//! on its data is counted (`train_jobs_failed`) and its cause kept
//! ([`Executive::last_train_failure`]); the weights in use stay, the next job goes on.

use std::sync::Arc;
use std::time::Instant;

use heapless::Deque;
use nalgebra::Isometry3;
use parking_lot::Mutex;
use serde::{Deserialize, Serialize};

use cotrate_adapters::ros2_msgs::PointCloud2;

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
use crate::lane::{BufferPool, Lane, LaneId, LaneMode, LanePolicy, LaneReport, LaneStepper};
use crate::map_group::{MapGroup, MapSnapshot};
use crate::map_lane::{MapCmd, MapLane, MapTick, PointsBuf, CLOUD_BUFFERS, MAP_QUEUE};
use crate::perception_lane::{
    FrameBuf, Handoff, HandoffSlot, PerceptionCmd, PerceptionLane, PerceptionTick, FRAME_BUFFERS,
    PERCEPTION_QUEUE,
};
use crate::timing::{GroupReport, Timing, WaitReport, CYCLE};
use crate::trainer::{TrainJob, TrainResult, TrainerOptions, TrainerThread};
use crate::vision_group::VisionGroup;
use crate::vision_state::{VisionCounters, VisionSnapshot};
use crate::RuntimeError;

pub mod labels;
mod snapshot_check;
use labels::{BaselineLabels, LabelSource};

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
    /// The perception and map lanes on threads of their own, or stepped on the caller's.
    pub lanes: LaneMode,
}

impl Default for ExecutiveConfig {
    fn default() -> Self {
        ExecutiveConfig {
            mode: Mode::Deterministic,
            seed: 0,
            trainer: TrainerOptions::default(),
            vision_model: None,
            labels: LabelSource::Vae,
            lanes: LaneMode::Threads,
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
    /// The map lane's digest of maps and paths.
    pub map_digest: Digest,
    /// Traversability maps made by the perception lane and not yet fused by the map lane.
    pub handoff: Vec<HandoffSlot>,
}

/// Windows one training job holds for windows of `wl` floats: one period's windows, slack
/// for a late trainer in live mode, and never more than the replay's byte budget could keep.
pub(crate) fn job_capacity(profile: &Profile, wl: usize) -> usize {
    let rate = profile.window.base_rate_hz;
    let stride = profile.window.stride as f64;
    let sched = &profile.schedule;
    let per_base = (sched.base_train_s * rate / stride).ceil() as usize;
    let per_online = (sched.online_period_s * rate / stride).ceil() as usize;
    let replay_windows = (profile.vae.replay_bytes / (wl * std::mem::size_of::<f32>())).max(16);
    (per_base.max(per_online) * 2 + 16).min(replay_windows)
}

/// The longest stretch of input time [`Executive::advance_to`] catches up cycle by cycle
/// (s); a later stamp moves the schedule instead.
pub const MAX_CATCH_UP_S: f64 = 60.0;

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
    /// The perception lane: the vision rate group (a backbone model and a profile camera).
    perception: Option<Lane<PerceptionLane>>,
    /// Camera-frame buffers for the perception lane.
    frames: Option<BufferPool<FrameBuf>>,
    /// Point-cloud buffers for the map lane ([`Executive::push_points`]).
    clouds: Option<BufferPool<PointsBuf>>,
    /// The vision group's counters, as of its last command (readable without waiting).
    vision_counters: Arc<Mutex<VisionCounters>>,
    /// How long before a window's end its footprint is placed (s, `[vision] label_time`).
    footprint_delay_s: f64,
    /// The map lane: the LiDAR and planning rate groups (profiles with a `[lidar]`).
    map: Option<Lane<MapLane>>,
    /// Perception's maps on their way to the map lane.
    handoff: Option<Arc<Handoff>>,
    /// When the current `advance_to` call began: the due time of the cycles it runs.
    release: Option<Instant>,
    /// Input stamps that jumped more than [`MAX_CATCH_UP_S`] ahead (the schedule was moved
    /// to them instead of running every missed cycle).
    time_jumps: u64,
    /// Proprio cycles that started later than their budget after they were due.
    proprio_late: u64,
    /// A baseline's scores in place of the VAE's ([`LabelSource`]).
    baseline: Option<BaselineLabels>,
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
        let sched = &profile.schedule;
        let job_cap = job_capacity(profile, wl);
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
        let map = MapGroup::for_profile(profile, &profile.map, &profile.plan)?;
        let lanes = build_lanes(profile, &cfg, vision, map)?;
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
            perception: lanes.perception,
            frames: lanes.frames,
            clouds: lanes.clouds,
            vision_counters: lanes.vision_counters,
            footprint_delay_s: profile.vision.label_time.delay_s(
                profile.window.rows as f64 / profile.window.base_rate_hz,
                profile.trailing_min_s,
            ),
            map: lanes.map,
            handoff: lanes.handoff,
            release: None,
            time_jumps: 0,
            proprio_late: 0,
            st,
            baseline: BaselineLabels::new(profile, cfg.labels)?,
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

    /// Execution time and lateness per rate group so far, every lane's groups together.
    pub fn timing_report(&self) -> std::collections::BTreeMap<String, GroupReport> {
        let mut r = self.timing.report();
        let mut add = |t: &Timing| {
            for (k, v) in t.report() {
                r.entry(k).or_insert(v);
            }
        };
        if let Some(l) = &self.perception {
            add(&l.shared().timing.lock());
        }
        if let Some(l) = &self.map {
            add(&l.shared().timing.lock());
        }
        r
    }

    /// Figures of rate group `g` (index into [`crate::timing::GROUP_NAMES`]) from the lane
    /// that runs it; allocation-free (`None`: it never ran, or timing is off).
    pub fn group_timing(&self, g: usize) -> Option<GroupReport> {
        self.with_group_timing(g, |t| t.group(g))
    }

    /// A copy of rate group `g`'s execution-time histogram from the lane that runs it, e.g.
    /// to take the quantiles of an interval ([`crate::timing::LogHistogram::since`]).
    pub fn group_histogram(&self, g: usize) -> Option<crate::timing::LogHistogram> {
        self.with_group_timing(g, |t| t.histogram(g).cloned())
    }

    /// `f` on the timing of the lane that runs rate group `g`.
    fn with_group_timing<R>(&self, g: usize, f: impl FnOnce(&Timing) -> R) -> R {
        let lane = match g {
            2 => self.perception.as_ref().map(Lane::shared),
            3 | 4 => self.map.as_ref().map(Lane::shared),
            _ => None,
        };
        match lane {
            Some(l) => f(&l.timing.lock()),
            None => f(&self.timing),
        }
    }

    /// Deterministic mode's waits for late trainers, every lane's together.
    pub fn trainer_waits(&self) -> WaitReport {
        let mut w = self.timing.waits();
        if let Some(l) = &self.perception {
            w.add(&l.shared().timing.lock().waits());
        }
        w
    }

    /// Per lane: its thread, priority, CPU, ticks run, late and skipped.
    pub fn lane_reports(&self) -> std::collections::BTreeMap<String, LaneReport> {
        let spec = &self.profile.timing;
        let mut r = std::collections::BTreeMap::new();
        r.insert(
            LaneId::Proprio.name().to_string(),
            LaneReport {
                thread: "caller".into(),
                priority: if self.policy_notes.is_empty() {
                    "the caller's".into()
                } else {
                    self.policy_notes.join("; ")
                },
                cpu: spec.executive_cpu,
                cycles: self.st.cycle,
                late: self.proprio_late,
                skipped: 0,
            },
        );
        if let Some(l) = &self.perception {
            r.insert(l.id().name().to_string(), l.report());
        }
        if let Some(l) = &self.map {
            r.insert(l.id().name().to_string(), l.report());
        }
        r
    }

    /// External lane mode: apply what is queued for `lane` on the calling thread (the
    /// perception lane before the map lane, which waits for it). Returns the commands
    /// applied; the proprioceptive lane is the caller of [`Executive::cycle`] itself.
    pub fn step_lane(&self, lane: LaneId) -> Result<usize, RuntimeError> {
        self.lane_steppers().step(lane)
    }

    /// Handles for a host's tasks to step the perception and map lanes from their own
    /// threads ([`LaneMode::External`]; `None` for a lane that does not exist or runs
    /// otherwise).
    pub fn lane_steppers(&self) -> LaneSteppers {
        LaneSteppers {
            perception: self.perception.as_ref().and_then(Lane::stepper),
            map: self.map.as_ref().and_then(Lane::stepper),
        }
    }

    /// Waits until every lane has applied everything issued to it (a no-op in single mode),
    /// then reports the first error a lane met.
    pub fn sync_lanes(&self) -> Result<(), RuntimeError> {
        if let Some(l) = &self.perception {
            l.sync()?;
        }
        if let Some(l) = &self.map {
            l.sync()?;
        }
        Ok(())
    }

    /// One line per `[timing]` thread setting asked for: applied, or refused and why.
    pub fn policy_notes(&self) -> &[String] {
        &self.policy_notes
    }

    pub fn cycle_index(&self) -> u64 {
        self.st.cycle
    }

    /// Input stamps that jumped more than [`MAX_CATCH_UP_S`] ahead of the schedule.
    pub fn time_jumps(&self) -> u64 {
        self.time_jumps
    }

    /// Base period of the grid, seconds.
    pub fn period(&self) -> f64 {
        1.0 / self.profile.window.base_rate_hz
    }

    /// Run every cycle whose time is before `t` (input time drives the executive: call this
    /// before pushing samples stamped `t`). The first call starts the clock at `t`. A stamp
    /// more than [`MAX_CATCH_UP_S`] after the next due cycle (a host clock jump, a corrupt
    /// stamp) moves the schedule to it, counted in [`Executive::time_jumps`], instead of
    /// running every cycle in between: the call stays bounded whatever the stamp. A
    /// non-finite `t` runs nothing.
    pub fn advance_to(&mut self, t: f64) -> Result<(), RuntimeError> {
        if !t.is_finite() {
            return Ok(());
        }
        self.release = self.timing.start();
        let mut start = *self.st.t_start.get_or_insert(t);
        let period = self.period();
        let due = start + self.st.cycle as f64 * period;
        if t - due > MAX_CATCH_UP_S {
            start = t - self.st.cycle as f64 * period;
            self.st.t_start = Some(start);
            self.time_jumps += 1;
            // The sync grid would catch the jump up row by row too: the samples stamped
            // before it are dropped (counted), the grid starts again at the new time, and
            // one invalid row keeps any window from spanning the jump.
            let sync = &mut self.st.sync;
            let queued: usize = (0..sync.n_channels()).map(|c| sync.queued(c)).sum();
            self.st.counters.sync_dropped += (queued + self.input.len()) as u64;
            self.input.clear();
            sync.reset();
            self.proprio_row(t, false)?;
        }
        loop {
            let next = start + self.st.cycle as f64 * period;
            if next >= t {
                return Ok(());
            }
            self.cycle(next)?;
        }
    }

    /// One more cycle at the end of the input, so queued samples are processed.
    /// Every lane has applied all of it when this returns.
    pub fn finish(&mut self) -> Result<(), RuntimeError> {
        let start = self.st.t_start.unwrap_or(0.0);
        self.release = self.timing.start();
        self.cycle(start + self.st.cycle as f64 * self.period())?;
        self.sync_lanes()
    }

    /// The vision group's counters as of its last command (`None` without vision); exact
    /// after [`Executive::sync_lanes`].
    pub fn vision_counters(&self) -> Option<VisionCounters> {
        self.perception
            .as_ref()
            .map(|_| *self.vision_counters.lock())
    }

    /// Time of the first proprio row (`None` before it).
    pub fn start_time(&self) -> Option<f64> {
        self.st.t0
    }

    /// Whether the vision group runs (a backbone model and a profile camera).
    pub fn has_vision(&self) -> bool {
        self.perception.is_some()
    }

    /// The vision group, once the perception lane has applied everything issued to it.
    pub fn vision(&self) -> Result<Option<MappedGuard<'_, VisionGroup>>, RuntimeError> {
        self.perception
            .as_ref()
            .map(|l| l.synced(PerceptionLane::vision))
            .transpose()
    }

    /// The vision group if the perception lane is idle right now (live readers never wait).
    pub fn try_vision(&self) -> Option<MappedGuard<'_, VisionGroup>> {
        self.perception.as_ref()?.try_view(PerceptionLane::vision)
    }

    /// Queue a decoded rgb8 camera frame for the perception lane (ignored without vision); a
    /// frame over the profile's `[input]` maxima, or whose `rgb` is not `3 * width * height`
    /// bytes, is counted in `frames_dropped` and not queued. Deterministic mode waits for a free frame buffer; live mode drops the frame when the
    /// lane holds them all (counted in the lane's `skipped`). False when not queued.
    pub fn push_image(
        &mut self,
        stamp_ns: u64,
        frame_id: &str,
        width: usize,
        height: usize,
        rgb: &[u8],
    ) -> Result<bool, RuntimeError> {
        let (Some(lane), Some(pool)) = (self.perception.as_mut(), &self.frames) else {
            return Ok(false);
        };
        let (max_w, max_h) = self.profile.max_image_size();
        if width > max_w as usize || height > max_h as usize || rgb.len() != 3 * width * height {
            // Over the `[input]` maxima or not rgb8 of its size: counted, never copied.
            lane.send(PerceptionCmd::Undecodable)?;
            return Ok(false);
        }
        let Some(mut buf) = pool.take(lane)? else {
            return Ok(false);
        };
        buf.fill(stamp_ns, frame_id, width, height, rgb);
        lane.send(PerceptionCmd::Frame(buf))
    }

    /// Counts a camera message that did not decode (the vision group's `frames_dropped`).
    pub fn count_undecodable_frame(&mut self) -> Result<(), RuntimeError> {
        if let Some(l) = self.perception.as_mut() {
            l.send(PerceptionCmd::Undecodable)?;
        }
        Ok(())
    }

    /// Running output digest (hex), counters folded in.
    /// Waits for every lane to have applied everything issued to it.
    pub fn digest_hex(&self) -> String {
        let _ = self.sync_lanes();
        let mut d = self.st.digest;
        if let Some(m) = &self.map {
            d.u64(m.lock().digest.value());
        }
        if let Some(l) = &self.perception {
            let v = l.lock();
            let v = &v.vision;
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
    pub fn push_pose(&mut self, t: f64, pose: &Isometry3<f64>) -> Result<bool, RuntimeError> {
        let c = &mut self.st.counters;
        c.poses_in += 1;
        let ok = self
            .st
            .poses
            .as_mut()
            .is_some_and(|b| b.push(t, pose).is_ok());
        if !ok {
            c.poses_dropped += 1;
            return Ok(false);
        }
        // Each lane keeps its own copy of the buffer, fed in the same order.
        if let Some(l) = self.perception.as_mut() {
            l.send(PerceptionCmd::Pose(t, *pose))?;
        }
        if let Some(l) = self.map.as_mut() {
            l.send(MapCmd::Pose(t, *pose))?;
        }
        Ok(true)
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
        let due = self.release;
        if self.timing.record_late(0, t_cycle, due) {
            self.proprio_late += 1;
        }
        self.timing.record_late(CYCLE, t_cycle, due);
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
                self.proprio_row(meta.t, meta.valid)?;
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
        // The perception and map lanes' ticks, after the proprio outputs of this cycle.
        self.issue_ticks(now)?;
        self.timing.stop(CYCLE, t_cycle, cycle);
        self.st.cycle += 1;
        self.st.counters.cycles += 1;
        Ok(())
    }

    /// Ticks for the perception lane (vision group due) and the map lane (LiDAR or planning
    /// group due), stamped with this cycle's due time.
    fn issue_ticks(&mut self, now: f64) -> Result<(), RuntimeError> {
        let (cycle, rate) = (self.st.cycle, self.profile.window.base_rate_hz);
        let due = |g: usize| cycle.is_multiple_of(RATE_GROUPS[g].period_cycles(rate));
        // A lane's tick is due when it is issued: its lateness is the lane's own queueing,
        // not the proprioceptive lane's work (or deterministic trainer waits) before it.
        let issued = self.timing.start();
        if let (Some(l), true) = (self.perception.as_mut(), due(2)) {
            l.note_tick(cycle);
            let tick = PerceptionTick {
                cycle,
                now,
                t0: self.st.t0,
                due: issued,
            };
            l.send(PerceptionCmd::Tick(tick))?;
        }
        let (lidar, planning) = (due(3), due(4));
        if let (Some(l), true) = (self.map.as_mut(), lidar || planning) {
            l.note_tick(cycle);
            let tick = MapTick {
                cycle,
                now,
                lidar,
                planning,
                perception: self.perception.as_ref().map(Lane::issued),
                due: issued,
            };
            l.send(MapCmd::Tick(tick))?;
        }
        if let Some(l) = &self.perception {
            l.take_error()?;
        }
        Ok(())
    }

    /// Queue a decoded `sensor_msgs/PointCloud2` stamped `t` (s) for the map lane; a bad
    /// layout or a full queue is counted there ([`MapGroup::counters`]). False without a
    /// `[lidar]` or when live mode dropped it on a full lane queue.
    pub fn push_cloud(&mut self, t: f64, cloud: PointCloud2) -> Result<bool, RuntimeError> {
        match self.map.as_mut() {
            Some(l) => l.send(MapCmd::Cloud(t, cloud)),
            None => Ok(false),
        }
    }

    /// Set (or clear) the planning goal (m, `odom`). False without a `[lidar]` or for a
    /// non-finite goal (counted by the map lane).
    pub fn set_goal(&mut self, goal: Option<[f64; 2]>) -> Result<bool, RuntimeError> {
        let Some(l) = self.map.as_mut() else {
            return Ok(false);
        };
        let finite = goal.is_none_or(|g| g.iter().all(|v| v.is_finite()));
        Ok(l.send(MapCmd::Goal(goal))? && finite)
    }

    /// The map groups for an output writer: deterministic mode waits for the map lane (so
    /// what is written does not depend on thread timing); live mode takes them only if the
    /// lane is idle right now (`None` otherwise: try again later).
    pub fn map_view(&self) -> Result<Option<MappedGuard<'_, MapGroup>>, RuntimeError> {
        match self.mode {
            Mode::Deterministic => self.map(),
            Mode::Live => Ok(self.try_map()),
        }
    }

    /// The vision group for an output writer, as [`Executive::map_view`].
    pub fn vision_view(&self) -> Result<Option<MappedGuard<'_, VisionGroup>>, RuntimeError> {
        match self.mode {
            Mode::Deterministic => self.vision(),
            Mode::Live => Ok(self.try_vision()),
        }
    }

    /// Deterministic or live adoption.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the LiDAR and planning groups run (a profile with a `[lidar]`).
    pub fn has_map(&self) -> bool {
        self.map.is_some()
    }

    /// The LiDAR and planning groups (map, path, counters), once the map lane has applied
    /// everything issued to it.
    pub fn map(&self) -> Result<Option<MappedGuard<'_, MapGroup>>, RuntimeError> {
        self.map
            .as_ref()
            .map(|l| l.synced(MapLane::group_mut))
            .transpose()
    }

    /// The map groups if the map lane is idle right now (live readers never wait).
    pub fn try_map(&self) -> Option<MappedGuard<'_, MapGroup>> {
        self.map.as_ref()?.try_view(MapLane::group_mut)
    }

    fn proprio_row(&mut self, t: f64, valid: bool) -> Result<(), RuntimeError> {
        for (dst, &i) in self.vae_row.iter_mut().zip(&self.vae_idx) {
            *dst = self.row[i];
        }
        let st = &mut self.st;
        st.counters.rows += 1;
        let t0 = *st.t0.get_or_insert(t);
        if let Some(baseline) = self.baseline.as_mut() {
            let (rel, sched) = (t - t0, &self.profile.schedule);
            let reference = rel >= sched.reference_start_s && rel <= sched.reference_end_s;
            baseline.push_row(t, &self.row, valid, reference);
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
            Frame::NotDue => return Ok(()),
            Frame::Invalid => {
                st.counters.windows += 1;
                st.counters.windows_invalid += 1;
                return Ok(());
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
        // The footprint goes where the window's ground was (`[vision] label_time`).
        let footprint_t = t - self.footprint_delay_s;
        if st.scoring {
            normalize_window(&st.norm, self.vae_row.len(), &self.window, &mut self.normed);
            if self
                .encoder
                .encode(&st.weights, &self.normed, &mut self.mu)
                .is_err()
            {
                // Shapes are fixed at `new`; an error here means corrupted state: count it.
                st.counters.windows_invalid += 1;
                return Ok(());
            }
            // Scoring is on only once a reference was adopted; NaN otherwise.
            let raw = match self.baseline.as_mut() {
                Some(baseline) => baseline.score(),
                None => st
                    .reference
                    .score(&self.profile.score, &self.mu)
                    .unwrap_or(f32::NAN),
            };
            let score = st.tmin.push(t, raw);
            if let Some(v) = self.perception.as_mut() {
                v.send(PerceptionCmd::Window(footprint_t, score))?;
            }
            st.counters.windows_scored += 1;
            st.digest.f64(t);
            st.digest.f32(score);
            if self.outputs.is_full() {
                self.outputs.pop_front();
                st.counters.outputs_overrun += 1;
            }
            let _ = self.outputs.push_back((t, score));
        } else if let Some(v) = self.perception.as_mut() {
            // No score before the VAE's reference exists, but the footprint still marks
            // which keyframe patches the robot walked on: the terrain regions `F_A` is
            // sampled from (the reference interval usually ends before base training).
            v.send(PerceptionCmd::Window(footprint_t, f32::NAN))?;
        }
        Ok(())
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
        self.sync_lanes()?;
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
                .perception
                .as_ref()
                .map(|l| l.lock().vision.snapshot())
                .transpose()?,
            map: self.map.as_ref().map(|l| l.lock().map.snapshot()),
            map_digest: self
                .map
                .as_ref()
                .map_or_else(Digest::default, |l| l.lock().digest),
            handoff: self.handoff.as_ref().map_or_else(Vec::new, |h| h.pending()),
        })
    }

    /// Resume from a snapshot taken by [`Executive::snapshot`] with the same profile.
    pub fn restore(&mut self, snap: Snapshot) -> Result<(), RuntimeError> {
        self.sync_lanes()?;
        let what = |v: bool| if v { "vision state" } else { "no vision state" }.to_string();
        let map_ok = match (self.map.as_ref(), snap.map) {
            (Some(l), Some(s)) => {
                let mut m = l.lock();
                m.digest = snap.map_digest;
                m.poses.clone_from(&snap.exec.poses);
                m.map.restore(s)
            }
            (m, s) => m.is_none() && s.is_none(),
        };
        if !map_ok {
            return Err(RuntimeError::CheckpointMap);
        }
        if let Some(h) = &self.handoff {
            h.restore(&snap.handoff);
        }
        match (self.perception.as_ref(), snap.vision) {
            (Some(l), Some(s)) => {
                let mut p = l.lock();
                p.poses.clone_from(&snap.exec.poses);
                p.vision.restore(s)?;
                *self.vision_counters.lock() = p.vision.counters();
            }
            (None, None) => {}
            (l, s) => {
                return Err(RuntimeError::CheckpointVision {
                    expected: what(l.is_some()),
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

    /// Queue a cloud of `points` (x y z in the LiDAR frame) stamped `t` (s) for the map lane,
    /// as [`Executive::push_cloud`] does with a decoded one (its finite points, at most
    /// `[map] max_points_per_cloud`, the rest counted there). False without a `[lidar]` or
    /// when live mode found every cloud buffer in use.
    pub fn push_points(&mut self, t: f64, points: &[[f32; 3]]) -> Result<bool, RuntimeError> {
        let (Some(lane), Some(pool)) = (self.map.as_mut(), &self.clouds) else {
            return Ok(false);
        };
        let Some(mut buf) = pool.take(lane)? else {
            return Ok(false);
        };
        buf.fill(t, points);
        lane.send(MapCmd::Points(buf))
    }
}

/// A lane's group borrowed from the executive ([`Executive::vision`], [`Executive::map`]).
pub type MappedGuard<'a, T> = parking_lot::MappedMutexGuard<'a, T>;

/// The stepping handles of the external lanes ([`Executive::lane_steppers`]).
#[derive(Clone)]
pub struct LaneSteppers {
    pub perception: Option<LaneStepper<PerceptionLane>>,
    pub map: Option<LaneStepper<MapLane>>,
}

impl LaneSteppers {
    /// Applies what is queued for `lane` on the calling thread.
    pub fn step(&self, lane: LaneId) -> Result<usize, RuntimeError> {
        self.step_until(lane, f64::INFINITY)
    }

    /// Applies what is queued for `lane`, no tick after `until` (s).
    pub fn step_until(&self, lane: LaneId, until: f64) -> Result<usize, RuntimeError> {
        match lane {
            LaneId::Proprio => Ok(0),
            LaneId::Perception => self
                .perception
                .as_ref()
                .map_or(Ok(0), |s| s.step_until(until)),
            LaneId::Map => self.map.as_ref().map_or(Ok(0), |s| s.step_until(until)),
        }
    }

    /// Whether `lane` is an external lane this handle steps.
    pub fn has(&self, lane: LaneId) -> bool {
        match lane {
            LaneId::Proprio => false,
            LaneId::Perception => self.perception.is_some(),
            LaneId::Map => self.map.is_some(),
        }
    }
}

/// The lanes of a new executive.
struct Lanes {
    perception: Option<Lane<PerceptionLane>>,
    frames: Option<BufferPool<FrameBuf>>,
    clouds: Option<BufferPool<PointsBuf>>,
    vision_counters: Arc<Mutex<VisionCounters>>,
    map: Option<Lane<MapLane>>,
    handoff: Option<Arc<Handoff>>,
}

/// The perception lane around `vision` and the map lane around `map`, each with its own pose
/// buffer and timing, placed as the profile's `[timing]` says.
// Without `vision` the perception lane is uninhabited: its half is unreachable.
#[cfg_attr(
    not(feature = "vision"),
    allow(unreachable_code, unused_variables, unused_mut)
)]
fn build_lanes(
    profile: &Profile,
    cfg: &ExecutiveConfig,
    vision: Option<VisionGroup>,
    map: Option<MapGroup>,
) -> Result<Lanes, RuntimeError> {
    let spec = &profile.timing;
    let poses = || profile.pose.as_ref().map(|p| p.buffer());
    let vision_counters = Arc::new(Mutex::new(VisionCounters::default()));
    let handoff = match (&vision, &map) {
        (Some(v), Some(_)) => Some(Handoff::new(v.map_size()[0] * v.map_size()[1])),
        _ => None,
    };
    let (mut perception, mut frames) = (None, None);
    if let Some(v) = vision {
        // Frames up to the `[input]` maxima fit the buffers made here (larger ones are
        // refused by `push_image`).
        let (w, h) = profile.max_image_size();
        let pixels = w as usize * h as usize;
        let pool = BufferPool::new(FRAME_BUFFERS, || FrameBuf::with_capacity(pixels));
        let back = pool.returner();
        let group = PerceptionLane::new(v, poses(), handoff.clone(), back, vision_counters.clone());
        let policy = LanePolicy {
            nice: spec.perception_nice,
            cpu: spec.perception_cpu,
        };
        let timing = Timing::for_profile(profile);
        perception = Some(Lane::spawn(
            LaneId::Perception,
            group,
            cfg.lanes,
            cfg.mode,
            timing,
            PERCEPTION_QUEUE,
            policy,
        )?);
        frames = Some(pool);
    }
    let mut clouds = None;
    let map = match map {
        Some(m) => {
            let cap = profile.map.max_points_per_cloud;
            let pool = BufferPool::new(CLOUD_BUFFERS, || PointsBuf::with_capacity(cap));
            let back = pool.returner();
            clouds = Some(pool);
            let wait_on = match (&handoff, &perception) {
                (Some(h), Some(p)) => Some((h.clone(), p.shared().clone())),
                _ => None,
            };
            let policy = LanePolicy {
                nice: spec.map_nice,
                cpu: spec.map_cpu,
            };
            Some(Lane::spawn(
                LaneId::Map,
                MapLane::new(m, poses(), wait_on, back),
                cfg.lanes,
                cfg.mode,
                Timing::for_profile(profile),
                MAP_QUEUE,
                policy,
            )?)
        }
        None => None,
    };
    Ok(Lanes {
        perception,
        frames,
        clouds,
        vision_counters,
        map,
        handoff,
    })
}
