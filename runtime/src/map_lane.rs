//! The map lane (paper, "Traversability-Aware Navigation"; DESIGN "The realtime shape"): the
//! LiDAR rate group (clouds into the voxel map) and the planning rate group (2.5-D cut and
//! A*) of [`crate::map_group::MapGroup`] on a lane of their own ([`crate::lane`]).
//!
//! Commands arrive in the order the executive issued them: clouds, goals, odometry poses (the
//! lane keeps its own pose buffer) and ticks. Before each tick's LiDAR run the lane takes the
//! perception lane's traversability maps from the [`Handoff`]: in deterministic mode it first
//! waits until the perception lane has applied everything issued up to the same cycle and
//! takes the maps made at or before it, so it fuses exactly what a single-thread run fuses;
//! live mode never waits and takes what has arrived. Map and path go into the lane's own
//! digest.

use std::sync::Arc;
use std::time::Instant;

use crossbeam_channel::Sender;
use nalgebra::Isometry3;

use cotrate_adapters::ros2_msgs::PointCloud2;
use cotrate_core::map::TravImage;
use cotrate_core::pose::PoseBuffer;

use crate::digest::Digest;
use crate::lane::{LaneGroup, LaneShared, TickTimer};
use crate::map_group::MapGroup;
use crate::perception_lane::Handoff;
use crate::rate_group::Mode;
use crate::RuntimeError;

/// Commands queued for the map lane (clouds, poses, goals, ticks).
pub const MAP_QUEUE: usize = 2048;
/// Clouds of x y z triples in flight between the driver and the map lane.
pub const CLOUD_BUFFERS: usize = 4;

/// A cloud of x y z triples on its way to the map lane: its finite points (at most the
/// profile's `max_points_per_cloud`), and how many were not finite or over that budget.
pub struct PointsBuf {
    pub t: f64,
    pub points: Vec<[f32; 3]>,
    pub over_budget: usize,
    pub non_finite: u64,
}

impl PointsBuf {
    pub fn with_capacity(points: usize) -> Box<PointsBuf> {
        Box::new(PointsBuf {
            t: f64::NAN,
            points: Vec::with_capacity(points),
            over_budget: 0,
            non_finite: 0,
        })
    }

    /// Copies the finite points of `points` in order, within capacity; counts the rest.
    pub fn fill(&mut self, t: f64, points: &[[f32; 3]]) {
        self.t = t;
        self.points.clear();
        self.over_budget = 0;
        self.non_finite = 0;
        for p in points {
            if !p.iter().all(|v| v.is_finite()) {
                self.non_finite += 1;
            } else if self.points.len() == self.points.capacity() {
                self.over_budget += 1;
            } else {
                self.points.push(*p);
            }
        }
    }
}

/// A map tick: the groups due at `cycle` / time `now`.
#[derive(Debug, Clone, Copy)]
pub struct MapTick {
    pub cycle: u64,
    pub now: f64,
    pub lidar: bool,
    pub planning: bool,
    /// Commands the perception lane must have applied first (deterministic mode).
    pub perception: Option<u64>,
    pub due: Option<Instant>,
}

/// What the map lane is told, in order.
pub enum MapCmd {
    Cloud(f64, PointCloud2),
    /// A cloud of x y z triples (the C ABI's `cotrate_push_cloud`).
    Points(Box<PointsBuf>),
    Goal(Option<[f64; 2]>),
    Pose(f64, Isometry3<f64>),
    Tick(MapTick),
}

/// The map lane's work.
pub struct MapLane {
    pub(crate) map: MapGroup,
    pub(crate) poses: Option<PoseBuffer>,
    /// The perception lane's maps and the perception lane itself (to wait on).
    handoff: Option<(Arc<Handoff>, Arc<LaneShared>)>,
    pub(crate) digest: Digest,
    points_back: Sender<Box<PointsBuf>>,
}

impl MapLane {
    pub fn new(
        map: MapGroup,
        poses: Option<PoseBuffer>,
        handoff: Option<(Arc<Handoff>, Arc<LaneShared>)>,
        points_back: Sender<Box<PointsBuf>>,
    ) -> Self {
        MapLane {
            map,
            poses,
            handoff,
            digest: Digest::default(),
            points_back,
        }
    }

    pub fn group_mut(&mut self) -> &mut MapGroup {
        &mut self.map
    }

    fn tick(&mut self, t: MapTick, shared: &LaneShared) {
        let live = shared.mode() == Mode::Live;
        if live && shared.behind(t.cycle) {
            shared.count_tick(false, false);
            return;
        }
        if let Some((handoff, perception)) = &self.handoff {
            if !live {
                if let Some(n) = t.perception {
                    perception.wait_done(n);
                }
            }
            let map = &mut self.map;
            handoff.take((!live).then_some(t.cycle), &mut |s| {
                if let Ok(img) = TravImage::new(&s.values, s.size[1], s.size[0]) {
                    map.push_prediction(s.stamp_ns as f64 * 1e-9, &img);
                }
            });
        }
        let poses = &self.poses;
        let pose_at = |s: f64| poses.as_ref()?.at(s);
        let mut late = false;
        if t.lidar {
            let timer = TickTimer::begin(shared, t.due);
            self.map.lidar_cycle(&pose_at);
            late |= timer.end(shared, 3, t.cycle, 0);
        }
        if t.planning {
            let robot = pose_at(t.now).or_else(|| poses.as_ref()?.latest().map(|(_, p)| p));
            let timer = TickTimer::begin(shared, t.due);
            self.map.planning_cycle(t.now, robot);
            self.map.fold_digest(&mut self.digest);
            late |= timer.end(shared, 4, t.cycle, 0);
        }
        shared.count_tick(true, late);
    }
}

impl LaneGroup for MapLane {
    type Cmd = MapCmd;

    /// A deterministic tick waits for the perception lane's work up to the same cycle.
    fn ready(&self, cmd: &MapCmd, shared: &LaneShared) -> bool {
        match (cmd, &self.handoff) {
            (MapCmd::Tick(t), Some((_, perception))) if shared.mode() == Mode::Deterministic => {
                t.perception.is_none_or(|n| perception.done() >= n)
            }
            _ => true,
        }
    }

    fn tick_time(cmd: &MapCmd) -> Option<f64> {
        match cmd {
            MapCmd::Tick(t) => Some(t.now),
            _ => None,
        }
    }

    fn handle(&mut self, cmd: MapCmd, shared: &LaneShared) -> Result<(), RuntimeError> {
        match cmd {
            MapCmd::Cloud(t, cloud) => {
                self.map.push_cloud(t, &cloud);
            }
            MapCmd::Points(buf) => {
                let b = &*buf;
                self.map
                    .push_filtered_points(b.t, &b.points, b.over_budget, b.non_finite);
                // The driver holds the other end for as long as the lane exists.
                let _ = self.points_back.try_send(buf);
            }
            MapCmd::Goal(goal) => {
                self.map.set_goal(goal);
            }
            MapCmd::Pose(t, pose) => {
                if let Some(p) = self.poses.as_mut() {
                    let _ = p.push(t, &pose);
                }
            }
            MapCmd::Tick(t) => self.tick(t, shared),
        }
        Ok(())
    }
}
