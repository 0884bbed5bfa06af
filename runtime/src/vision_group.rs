//! The vision rate group (paper, "Visual Traversability Estimation Model" and "Continual
//! Terrain Learning"; DESIGN "The realtime shape": vision at 10 Hz, off the proprio path).
//!
//! Run by the perception lane ([`crate::perception_lane`]) when a model and a profile camera
//! are given.
//! Per run of the group ([`VisionGroup::run`]), in this order:
//!
//! 1. **adoption**: the head job due at this cycle is swapped in (deterministic mode waits
//!    for a late head trainer; live mode takes what has arrived);
//! 2. **frame**: the newest camera frame queued by [`VisionGroup::push_frame`] (older
//!    unprocessed ones are counted in `frames_dropped`) goes through the backbone (tract),
//!    becomes a keyframe with its camera pose `odom <- base(t) * base <- optical` (the pose
//!    buffer interpolated at the image stamp), and through head inference into the
//!    traversability map on the label grid, which is folded into the digest; a backbone
//!    error drops the frame, is counted (`backbone_errors`) and pauses vision for
//!    [`BACKBONE_PAUSE_S`] of frame time (those frames counted in `frames_dropped`), never
//!    ending the run;
//! 3. **footprints**: every scored window queued by [`VisionGroup::push_window`] is projected
//!    into the keyframes that see it (base pose at the window's stamp);
//! 4. **masks and jobs**: keyframes older than the label horizon get their terrain masks and
//!    `T_V` and are collected; `job_frames` of them make a head job for the trainer thread
//!    ([`crate::head_trainer`]), submitted when none is in flight.
//!
//! Everything is allocated in `new`. The backbone's tract run allocates inside tract per
//! inference (BENCHMARKS.md "Visual backbone": ~1 allocation per plan node), marked by
//! [`crate::lane::backbone_call`]; everything else of this group allocates nothing per run
//! (`tests/tests/lanes_alloc.rs`).

use heapless::Deque;
use nalgebra::Isometry3;

use cotrate_backbone::colour::ColourStats;
use cotrate_backbone::photometric::Photometric;
use cotrate_backbone::{Backbone, BackboneError, BackboneOptions, PATCH_SIZE};
use cotrate_core::camera::CameraSpec;
use cotrate_core::profile::Profile;
use cotrate_core::vision::{
    ColourStatistics, FrameLabeller, HeadLearner, HeadPredictor, HeadShape, LabelledFrame,
    PhotometricNorm, PushOutcome, ReplayMode,
};

use crate::digest::Digest;
use crate::head_trainer::{FrameBatch, HeadJob, HeadResult, HeadTrainerThread};
use crate::rate_group::Mode;
use crate::trainer::TrainerOptions;
use crate::vision_state::{ReadyHead, TraversabilityMap, VisionCounters, VisionSnapshot};
use crate::RuntimeError;

/// Scored windows queued between two runs of the group (10 Hz group, 10 windows/s).
pub const WINDOW_QUEUE: usize = 256;
/// Finished keyframes per head job.
pub const JOB_FRAMES: usize = 8;

/// Backbone input `(height, width)` for a camera: its size rounded down to whole patches.
pub fn backbone_input(camera: &CameraSpec) -> (usize, usize) {
    let round = |v: u32| ((v as usize / PATCH_SIZE) * PATCH_SIZE).max(PATCH_SIZE);
    (round(camera.height), round(camera.width))
}

/// Loads the backbone and builds the group when a `model` is given and `profile` has a
/// camera. A model with a symbolic input size runs at [`backbone_input`]; one with a fixed
/// size at its own.
pub fn load(
    profile: &Profile,
    model: Option<&std::path::Path>,
    seed: u64,
    trainer: &TrainerOptions,
) -> Result<Option<VisionGroup>, RuntimeError> {
    let (Some(model), Some(_)) = (model, &profile.camera) else {
        return Ok(None);
    };
    let backbone = load_backbone(profile, model)?;
    VisionGroup::new(profile, backbone, seed, trainer.clone())
}

/// The backbone at [`backbone_input`] of the profile camera (a symbolic-size model), or at
/// its own fixed size, with the profile's colour statistics (`vision.colour_stats_weight`) and photometric
/// normalisation (`vision.photometric`).
pub fn load_backbone(profile: &Profile, model: &std::path::Path) -> Result<Backbone, RuntimeError> {
    let input_size = profile.camera.as_ref().map(backbone_input);
    let unsized_ = BackboneOptions {
        colour_weight: profile.vision.colour_stats_weight,
        colour_stats: match profile.vision.colour_stats {
            ColourStatistics::Rgb => ColourStats::Rgb,
            ColourStatistics::Chromaticity => ColourStats::Chromaticity,
        },
        photometric: match profile.vision.photometric {
            PhotometricNorm::Off => Photometric::Off,
            PhotometricNorm::Brightness => Photometric::Brightness,
            PhotometricNorm::GreyWorld => Photometric::GreyWorld,
        },
        ..BackboneOptions::default()
    };
    let sized = BackboneOptions {
        input_size,
        ..unsized_.clone()
    };
    match Backbone::load(model, &sized) {
        Ok(b) => Ok(b),
        Err(first) => Backbone::load(model, &unsized_).map_err(|_| first.into()),
    }
}

/// The vision rate group's state.
pub struct VisionGroup {
    backbone: Backbone,
    labeller: FrameLabeller,
    predictor: HeadPredictor,
    base_from_camera: Isometry3<f64>,
    trainer: HeadTrainerThread,
    adopt_delay: u64,
    reference_s: (f64, f64),
    rgb: Vec<u8>,
    rgb_size: [usize; 2],
    frame_stamp_ns: u64,
    frame_id: String,
    has_frame: bool,
    features: Vec<f32>,
    windows: Box<Deque<(f64, f32), WINDOW_QUEUE>>,
    collecting: Box<FrameBatch>,
    spare_batch: Option<Box<FrameBatch>>,
    spare_out: Option<Box<HeadPredictor>>,
    finished: LabelledFrame,
    in_flight: Option<(u64, u64)>,
    ready: Option<HeadResult>,
    next_job: u64,
    map: TraversabilityMap,
    counters: VisionCounters,
    digest: Digest,
    /// Every finished keyframe with its reference flag and time after `t0` (evaluation).
    recorded: Option<Vec<(LabelledFrame, bool)>>,
    /// Frames handed to the backbone so far, and the calls that fail by injection.
    backbone_calls: u64,
    backbone_fault: Option<std::ops::Range<u64>>,
    /// After a backbone error, frames stamped before this (s) are dropped unprocessed.
    paused_until: f64,
}

/// How long vision pauses after a backbone error (s of frame time): a failing backbone is
/// not called again on every frame, and the proprioceptive lane never waits for it.
pub const BACKBONE_PAUSE_S: f64 = 1.0;

impl VisionGroup {
    /// A group for `profile`'s camera with `backbone`; `None` without a camera.
    pub fn new(
        profile: &Profile,
        backbone: Backbone,
        seed: u64,
        trainer: TrainerOptions,
    ) -> Result<Option<VisionGroup>, RuntimeError> {
        let Some(camera) = profile.camera.as_ref() else {
            return Ok(None);
        };
        let cfg = &profile.vision;
        let (h, w) = backbone.input_size();
        let (gh, gw) = backbone.grid();
        let dim = backbone.dim();
        let shape = HeadShape::new(cfg, [gh, gw], dim)?;
        let labeller = FrameLabeller::new(cfg, camera, [w as u32, h as u32], [gh, gw], dim)?;
        let learner = HeadLearner::new(cfg, shape, ReplayMode::Features, seed)?;
        let predictor = learner.predictor.clone();
        let patches = gh * gw;
        let [lh, lw] = shape.label_grid();
        let sched = &profile.schedule;
        Ok(Some(VisionGroup {
            features: vec![0.0; backbone.features_len()],
            backbone,
            labeller,
            spare_out: Some(Box::new(predictor.clone())),
            predictor,
            base_from_camera: camera.base_from_camera(),
            trainer: HeadTrainerThread::spawn(learner, trainer.clone())?,
            adopt_delay: sched.adopt_delay_cycles,
            reference_s: (sched.reference_start_s, sched.reference_end_s),
            rgb: {
                let (w, h) = profile.max_image_size();
                Vec::with_capacity(3 * w as usize * h as usize)
            },
            rgb_size: [0, 0],
            frame_stamp_ns: 0,
            frame_id: String::with_capacity(256),
            has_frame: false,
            windows: Box::new(Deque::new()),
            collecting: Box::new(FrameBatch::new(JOB_FRAMES, patches, dim)),
            spare_batch: Some(Box::new(FrameBatch::new(JOB_FRAMES, patches, dim))),
            finished: LabelledFrame::new(patches, dim),
            in_flight: None,
            ready: None,
            next_job: 0,
            map: TraversabilityMap {
                stamp_ns: 0,
                frame_id: String::with_capacity(256),
                size: [lh, lw],
                values: vec![f32::NAN; lh * lw],
                fresh: false,
            },
            counters: VisionCounters::default(),
            digest: Digest::default(),
            recorded: None,
            backbone_calls: 0,
            backbone_fault: trainer.backbone_fault_calls.clone(),
            paused_until: f64::NEG_INFINITY,
        }))
    }

    /// Keep a copy of every finished keyframe from now on (allocates: evaluation only).
    pub fn record_finished(&mut self) {
        self.recorded.get_or_insert_with(Vec::new);
    }

    /// The finished keyframes recorded so far: `(frame, reference)`.
    pub fn take_recorded(&mut self) -> Vec<(LabelledFrame, bool)> {
        self.recorded
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// End of input (evaluation): every keyframe left is finished and recorded; no job is
    /// submitted.
    pub fn finish_recording(&mut self, t0: Option<f64>) -> Result<(), RuntimeError> {
        while self
            .labeller
            .next_finished(f64::INFINITY, &mut self.finished)?
        {
            self.counters.finished_frames += 1;
            let rel = self.finished.stamp - t0.unwrap_or(self.finished.stamp);
            let reference = rel >= self.reference_s.0 && rel <= self.reference_s.1;
            if let Some(rec) = self.recorded.as_mut() {
                rec.push((self.finished.clone(), reference));
            }
        }
        Ok(())
    }

    pub fn counters(&self) -> VisionCounters {
        self.counters
    }

    /// Digest of every traversability map (stamp and value bits) so far.
    pub fn digest(&self) -> Digest {
        self.digest
    }

    /// `[H, W]` of the traversability map (the label grid).
    pub fn map_size(&self) -> [usize; 2] {
        self.map.size
    }

    /// The last map, fresh or not (`None` before the first).
    pub fn last_map(&self) -> Option<&TraversabilityMap> {
        (self.counters().maps > 0).then_some(&self.map)
    }

    /// The last map (`fresh` until [`VisionGroup::take_map`]).
    pub fn take_map(&mut self) -> Option<&TraversabilityMap> {
        if !self.map.fresh {
            return None;
        }
        self.map.fresh = false;
        Some(&self.map)
    }

    /// Queues a decoded rgb8 frame (`3 * width * height` bytes) stamped `stamp_ns`; a frame
    /// still queued is replaced (counted as dropped). Wrong sizes are dropped and counted.
    pub fn push_frame(
        &mut self,
        stamp_ns: u64,
        frame_id: &str,
        width: usize,
        height: usize,
        rgb: &[u8],
    ) {
        self.counters.frames_read += 1;
        if rgb.len() != 3 * width * height || width == 0 || height == 0 {
            self.counters.frames_dropped += 1;
            return;
        }
        if self.has_frame {
            self.counters.frames_dropped += 1;
        }
        self.rgb.clear();
        self.rgb.extend_from_slice(rgb);
        self.rgb_size = [width, height];
        self.frame_stamp_ns = stamp_ns;
        self.frame_id.clear();
        self.frame_id.push_str(frame_id);
        self.has_frame = true;
    }

    /// Counts a camera frame that did not decode.
    pub fn count_undecodable(&mut self) {
        self.counters.frames_read += 1;
        self.counters.frames_dropped += 1;
    }

    /// Queues a window `(t, T_S)` for footprint projection (`T_S` NaN: not scored yet; its
    /// footprint marks coverage only, for `F_A`).
    pub fn push_window(&mut self, t: f64, score: f32) {
        if self.windows.push_back((t, score)).is_err() {
            self.counters.windows_dropped += 1;
        }
    }

    /// One run of the group at `cycle` / time `now` (see the module docs); `pose_at(t)` is
    /// `odom <- base_link` at `t`, `t0` the time of the first proprio row.
    pub fn run(
        &mut self,
        cycle: u64,
        now: f64,
        t0: Option<f64>,
        mode: Mode,
        pose_at: &dyn Fn(f64) -> Option<Isometry3<f64>>,
    ) -> Result<(), RuntimeError> {
        self.adopt_due(cycle, mode)?;
        if self.has_frame {
            self.has_frame = false;
            self.frame(pose_at)?;
        }
        while let Some((t, score)) = self.windows.pop_front() {
            match pose_at(t) {
                Some(pose) => {
                    // NaN: no score yet (before the reference): coverage only.
                    let score = score.is_finite().then_some(score);
                    let stats = self.labeller.label(t, &pose, score)?;
                    if score.is_some() {
                        self.counters.footprint_labels += u64::from(stats.keyframes_labelled);
                    }
                }
                None => self.counters.windows_dropped += 1,
            }
        }
        while !self.collecting.is_full() {
            let Some(slot) = self.collecting.slot() else {
                break;
            };
            if !self.labeller.next_finished(now, slot)? {
                break;
            }
            let rel = slot.stamp - t0.unwrap_or(slot.stamp);
            let reference = rel >= self.reference_s.0 && rel <= self.reference_s.1;
            if let Some(rec) = self.recorded.as_mut() {
                rec.push((slot.clone(), reference));
            }
            self.collecting.commit(reference);
            self.counters.finished_frames += 1;
        }
        if self.collecting.is_full() && self.in_flight.is_none() && self.ready.is_none() {
            self.submit(cycle)?;
        }
        Ok(())
    }

    fn frame(
        &mut self,
        pose_at: &dyn Fn(f64) -> Option<Isometry3<f64>>,
    ) -> Result<(), RuntimeError> {
        let stamp = self.frame_stamp_ns as f64 * 1e-9;
        let Some(base) = pose_at(stamp) else {
            self.counters.frames_dropped += 1;
            return Ok(());
        };
        if stamp < self.paused_until {
            self.counters.frames_dropped += 1;
            return Ok(());
        }
        let [w, h] = self.rgb_size;
        let call = self.backbone_calls;
        self.backbone_calls += 1;
        let inferred = if self
            .backbone_fault
            .as_ref()
            .is_some_and(|r| r.contains(&call))
        {
            Err(BackboneError::ShapeMismatch {
                what: "fault injected into the backbone",
                expected: Vec::new(),
                found: Vec::new(),
            })
        } else {
            let (backbone, rgb, features) = (&mut self.backbone, &self.rgb, &mut self.features);
            crate::lane::backbone_call(|| backbone.features_rgb8(w, h, rgb, features))
        };
        if inferred.is_err() {
            // Counted, the frame dropped, vision paused; the run and proprio go on.
            self.counters.backbone_errors += 1;
            self.counters.frames_dropped += 1;
            self.paused_until = stamp + BACKBONE_PAUSE_S;
            return Ok(());
        }
        let pose = base * self.base_from_camera;
        if self
            .labeller
            .push_frame(stamp, &pose, &self.features, Some((w, h, &self.rgb)))?
            == PushOutcome::Stored
        {
            self.counters.keyframes += 1;
        }
        if self
            .predictor
            .predict(&self.features, &mut self.map.values)?
        {
            self.counters.maps += 1;
            self.digest.u64(self.frame_stamp_ns);
            for v in &self.map.values {
                self.digest.f32(*v);
            }
            self.map.stamp_ns = self.frame_stamp_ns;
            self.map.frame_id.clear();
            self.map.frame_id.push_str(&self.frame_id);
            self.map.fresh = true;
        }
        Ok(())
    }

    fn submit(&mut self, cycle: u64) -> Result<(), RuntimeError> {
        let (Some(mut fresh), Some(out)) = (self.spare_batch.take(), self.spare_out.take()) else {
            return Ok(());
        };
        fresh.clear();
        std::mem::swap(&mut self.collecting, &mut fresh);
        let id = self.next_job;
        self.next_job += 1;
        self.trainer.submit(HeadJob {
            id,
            frames: fresh,
            out,
        })?;
        self.in_flight = Some((id, cycle + self.adopt_delay));
        self.counters.head_jobs += 1;
        Ok(())
    }

    /// Waits for the job in flight (its result is adopted at its due cycle as usual) and
    /// captures all state. The run may go on afterwards as if no snapshot had been taken.
    pub fn snapshot(&mut self) -> Result<VisionSnapshot, RuntimeError> {
        if self.in_flight.is_some() && self.ready.is_none() {
            self.ready = Some(self.trainer.wait_result()?);
        }
        let queued = self.has_frame.then(|| {
            let id = self.frame_id.clone();
            (self.frame_stamp_ns, id, self.rgb_size, self.rgb.clone())
        });
        Ok(VisionSnapshot {
            labeller: self.labeller.clone(),
            predictor: self.predictor.clone(),
            learner: *self.trainer.snapshot()?,
            windows: self.windows.iter().copied().collect(),
            collecting: (*self.collecting).clone(),
            queued,
            in_flight: self.in_flight,
            ready: self.ready.as_ref().map(|r| ReadyHead {
                id: r.id,
                out: (*r.out).clone(),
                steps: r.steps,
                failed_frames: r.failed_frames,
            }),
            next_job: self.next_job,
            map: self.map.clone(),
            counters: self.counters,
            digest: self.digest,
        })
    }

    /// Resume from [`VisionGroup::snapshot`] of a run with the same profile and a backbone of
    /// the same shape (refused otherwise).
    pub fn restore(&mut self, s: VisionSnapshot) -> Result<(), RuntimeError> {
        let shape = |p: &HeadPredictor| format!("a head on {:?}", p.shape());
        if s.predictor.shape() != self.predictor.shape()
            || s.learner.shape() != self.predictor.shape()
        {
            return Err(RuntimeError::CheckpointVision {
                expected: shape(&self.predictor),
                found: shape(&s.predictor),
            });
        }
        self.labeller = s.labeller;
        self.predictor = s.predictor;
        self.trainer.restore(Box::new(s.learner))?;
        *self.collecting = s.collecting;
        self.has_frame = false;
        if let Some((stamp_ns, frame_id, size, rgb)) = s.queued {
            self.push_frame(stamp_ns, &frame_id, size[0], size[1], &rgb);
        }
        // The counters after `push_frame` (which counts the frame again), before the
        // windows (a drop there would be a new one).
        self.counters = s.counters;
        self.windows.clear();
        for w in s.windows {
            if self.windows.push_back(w).is_err() {
                self.counters.windows_dropped += 1;
            }
        }
        self.in_flight = s.in_flight;
        self.ready = match s.ready {
            Some(r) => {
                let (Some(frames), Some(mut out)) =
                    (self.spare_batch.take(), self.spare_out.take())
                else {
                    return Err(RuntimeError::TrainerGone {
                        what: "head restore",
                    });
                };
                out.copy_from(&r.out);
                Some(HeadResult {
                    id: r.id,
                    frames,
                    out,
                    steps: r.steps,
                    failed_frames: r.failed_frames,
                })
            }
            None => None,
        };
        self.next_job = s.next_job;
        self.map = s.map;
        self.digest = s.digest;
        Ok(())
    }

    /// Time the group blocked waiting for the head trainer since the last call (ns;
    /// deterministic mode only), for [`crate::timing`].
    pub fn take_trainer_wait_ns(&self) -> u64 {
        self.trainer.take_waited_ns()
    }

    fn adopt_due(&mut self, cycle: u64, mode: Mode) -> Result<(), RuntimeError> {
        let Some((_, due)) = self.in_flight else {
            return Ok(());
        };
        if self.ready.is_none() {
            self.ready = match mode {
                Mode::Deterministic if cycle >= due => Some(self.trainer.wait_result()?),
                Mode::Deterministic => None,
                Mode::Live => self.trainer.try_result()?,
            };
        }
        if mode == Mode::Live || cycle >= due {
            if let Some(r) = self.ready.take() {
                self.predictor.copy_from(&r.out);
                self.counters.head_train_steps += r.steps;
                self.counters.head_adoptions += 1;
                self.spare_out = Some(r.out);
                self.spare_batch = Some(r.frames);
                self.in_flight = None;
            }
        }
        Ok(())
    }
}
