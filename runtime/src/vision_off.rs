//! The vision rate group of an engine built without the `vision` feature: there is none.
//!
//! [`VisionGroup`] has no values, so the executive's `Option<VisionGroup>` is always `None`
//! and every call on it is unreachable; [`load`] refuses a backbone model. The executive,
//! replay and checkpoints compile unchanged, and a checkpoint with vision state is refused
//! as it is by a run without a model.

use std::path::Path;

use nalgebra::Isometry3;

use cotrate_core::profile::Profile;
use cotrate_core::vision::LabelledFrame;

use crate::digest::Digest;
use crate::rate_group::Mode;
use crate::trainer::TrainerOptions;
use crate::vision_state::{TraversabilityMap, VisionCounters, VisionSnapshot};
use crate::RuntimeError;

/// No vision group: this engine was built without the `vision` feature.
pub enum VisionGroup {}

/// `Ok(None)` without a model; a model is refused (the backbone is not built in).
pub fn load(
    _profile: &Profile,
    model: Option<&Path>,
    _seed: u64,
    _trainer: &TrainerOptions,
) -> Result<Option<VisionGroup>, RuntimeError> {
    match model {
        None => Ok(None),
        Some(m) => Err(RuntimeError::VisionUnavailable {
            model: m.to_path_buf(),
        }),
    }
}

impl VisionGroup {
    pub fn record_finished(&mut self) {
        match *self {}
    }

    pub fn take_recorded(&mut self) -> Vec<(LabelledFrame, bool)> {
        match *self {}
    }

    pub fn finish_recording(&mut self, _t0: Option<f64>) -> Result<(), RuntimeError> {
        match *self {}
    }

    pub fn counters(&self) -> VisionCounters {
        match *self {}
    }

    pub fn digest(&self) -> Digest {
        match *self {}
    }

    pub fn map_size(&self) -> [usize; 2] {
        match *self {}
    }

    pub fn last_map(&self) -> Option<&TraversabilityMap> {
        match *self {}
    }

    pub fn take_map(&mut self) -> Option<&TraversabilityMap> {
        match *self {}
    }

    pub fn push_frame(&mut self, _: u64, _: &str, _: usize, _: usize, _: &[u8]) {
        match *self {}
    }

    pub fn count_undecodable(&mut self) {
        match *self {}
    }

    pub fn push_window(&mut self, _t: f64, _score: f32) {
        match *self {}
    }

    pub fn run(
        &mut self,
        _cycle: u64,
        _now: f64,
        _t0: Option<f64>,
        _mode: Mode,
        _pose_at: &dyn Fn(f64) -> Option<Isometry3<f64>>,
    ) -> Result<(), RuntimeError> {
        match *self {}
    }

    pub fn snapshot(&mut self) -> Result<VisionSnapshot, RuntimeError> {
        match *self {}
    }

    pub fn restore(&mut self, _s: VisionSnapshot) -> Result<(), RuntimeError> {
        match *self {}
    }

    pub fn take_trainer_wait_ns(&self) -> u64 {
        match *self {}
    }
}
