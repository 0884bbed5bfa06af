//! The rate groups of the cyclic executive and how it treats a late trainer: the schedule
//! the executive runs, the groups follow and the timing reports name. Shared by
//! [`crate::executive`], [`crate::vision_group`] and [`crate::timing`], and depending on
//! none of them.

use serde::{Deserialize, Serialize};

/// How the executive treats a late trainer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Replay and tests: adopt at a fixed later cycle, waiting if needed.
    Deterministic,
    /// On the robot: never wait; adopt when ready.
    Live,
}

/// A rate group of the cyclic executive: what runs, and how often.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateGroup {
    pub name: &'static str,
    /// Nominal rate in Hz; `None`: every cycle (the base rate).
    pub rate_hz: Option<f64>,
}

impl RateGroup {
    /// Period in cycles at the given base rate (at least 1).
    pub fn period_cycles(&self, base_rate_hz: f64) -> u64 {
        self.rate_hz
            .map_or(1, |r| ((base_rate_hz / r).round() as u64).max(1))
    }
}

/// The rate groups, in the order a cycle runs them. `vision` runs with a backbone model and
/// a profile camera (`crate::vision_group::VisionGroup`); `lidar` and `planning` only for
/// profiles with a `[lidar]` ([`crate::map_group::MapGroup`]).
pub const RATE_GROUPS: [RateGroup; 5] = [
    RateGroup {
        name: "proprio",
        rate_hz: None,
    },
    RateGroup {
        name: "learning",
        rate_hz: Some(10.0),
    },
    RateGroup {
        name: "vision",
        rate_hz: Some(10.0),
    },
    RateGroup {
        name: "lidar",
        rate_hz: Some(10.0),
    },
    RateGroup {
        name: "planning",
        rate_hz: Some(1.0),
    },
];
