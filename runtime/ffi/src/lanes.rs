//! Lanes through the C ABI: how a host opens a core with its lanes on threads, stepped inside
//! `cotrate_advance`, or stepped by the host's own tasks ([`cotrate_step_lane`]), and where
//! their threads go.

use cotrate_core::timing::TimingSpec;
use cotrate_runtime::lane::{LaneId, LaneMode};

use crate::status::CallError;
use crate::{CotrateCore, COTRATE_E_NULL, COTRATE_E_PANIC};

/// The perception and map lanes on threads of their own (the default).
pub const COTRATE_LANES_THREADS: u32 = 0;
/// Every lane stepped in turn on the thread that calls `cotrate_advance`.
pub const COTRATE_LANES_SINGLE: u32 = 1;
/// The host's own tasks step the perception and map lanes with `cotrate_step_lane`.
pub const COTRATE_LANES_EXTERNAL: u32 = 2;

/// Lanes of `cotrate_step_lane`: the proprioceptive lane is the caller of `cotrate_advance`.
pub const COTRATE_LANE_PROPRIO: u32 = 0;
pub const COTRATE_LANE_PERCEPTION: u32 = 1;
pub const COTRATE_LANE_MAP: u32 = 2;

/// `CotrateOptions::lanes` as a lane mode.
pub(crate) fn lane_mode(v: u32) -> Result<LaneMode, CallError> {
    match v {
        COTRATE_LANES_THREADS => Ok(LaneMode::Threads),
        COTRATE_LANES_SINGLE => Ok(LaneMode::Single),
        COTRATE_LANES_EXTERNAL => Ok(LaneMode::External),
        other => Err(CallError::Lane { lane: other }),
    }
}

/// Per-lane thread placement given in `CotrateOptions`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Placement {
    pub perception_nice: i32,
    pub perception_cpu: i32,
    pub map_nice: i32,
    pub map_cpu: i32,
}

impl Placement {
    /// Into the profile's `[timing]` (validated with the profile afterwards).
    pub fn apply(&self, t: &mut TimingSpec) {
        let cpu = |c: i32| usize::try_from(c).ok();
        t.perception_nice = self.perception_nice;
        t.perception_cpu = cpu(self.perception_cpu);
        t.map_nice = self.map_nice;
        t.map_cpu = cpu(self.map_cpu);
    }
}

/// Apply what is queued for `lane` (`COTRATE_LANE_PERCEPTION` or `COTRATE_LANE_MAP`) of a
/// core opened with `COTRATE_LANES_EXTERNAL`, on the calling thread, up to the host's clock
/// `now_ns` (no tick of a later cycle runs). May be called from the host's own task while
/// another thread is inside `cotrate_advance` or another `cotrate_step_lane` on the same core;
/// the perception lane should be stepped before the map lane, which waits for it in
/// deterministic mode (a map tick whose perception work is not done yet stays queued).
/// Returns the number of commands applied (>= 0), or a negative error code:
/// `COTRATE_E_NULL`, `COTRATE_E_LANE` (no such lane, or not an external lane of this core),
/// `COTRATE_E_STAMP` (negative `now_ns`). An error met by a command stays with the lane and
/// is returned by the next `cotrate_advance`. Allocation-free.
///
/// # Safety
/// `core` is NULL or a live pointer from `cotrate_open*`, not closed during the call.
#[no_mangle]
pub unsafe extern "C" fn cotrate_step_lane(
    core: *const CotrateCore,
    lane: u32,
    now_ns: i64,
) -> i64 {
    // SAFETY: the caller's contract; only the immutable, thread-safe `steppers` is read.
    let Some(core) = (unsafe { core.as_ref() }) else {
        return i64::from(COTRATE_E_NULL);
    };
    let id = match lane {
        COTRATE_LANE_PERCEPTION => LaneId::Perception,
        COTRATE_LANE_MAP => LaneId::Map,
        other => return i64::from(CallError::Lane { lane: other }.code()),
    };
    if !core.steppers.has(id) {
        return i64::from(CallError::Lane { lane }.code());
    }
    if now_ns < 0 {
        let e = CallError::Stamp {
            what: "step_lane now",
            stamp_ns: now_ns,
        };
        return i64::from(e.code());
    }
    let until = now_ns as f64 * 1e-9;
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        core.steppers.step_until(id, until)
    })) {
        Ok(Ok(n)) => n as i64,
        Ok(Err(e)) => i64::from(CallError::Runtime(e).code()),
        Err(_) => i64::from(COTRATE_E_PANIC),
    }
}
