//! The outputs of `cotrate live` on ROS 2 topics: `/cotrate/score` always, and where the
//! vision and map stages run `/cotrate/traversability`, `/cotrate/map`, `/cotrate/costmap`
//! and `/cotrate/path`, with the same message types and encoders as `run --out-mcap`
//! ([`cotrate_runtime::out_mcap`], [`cotrate_runtime::out_vision`]). With `--out-mcap` the same outputs also
//! go to the MCAP log (the replay's output functions take a list of sinks). `/diagnostics`
//! ([`crate::live_diag`]) is live only.

use cotrate_adapters::live::LiveNode;
use cotrate_adapters::ros2_msgs::{
    DiagnosticArray, GridMap, Image, MsgDef, OccupancyGrid, Path, Ros2Message, Score,
};
use cotrate_core::map::ElevationMap;
use cotrate_core::plan::{Cell, PlanConfig};

use crate::live_diag::DIAGNOSTICS_TOPIC;
use cotrate_runtime::out_mcap::{
    costmap, grid_map, path, OutputSink, COSTMAP_TOPIC, MAP_TOPIC, PATH_TOPIC,
};
use cotrate_runtime::out_vision::{VisionMessages, SCORE_TOPIC, TRAVERSABILITY_TOPIC};
use cotrate_runtime::vision_state::TraversabilityMap;
use cotrate_runtime::RuntimeError;

/// Output writer indices of the [`LiveNode`] (`None`: that stage does not run).
#[derive(Debug, Clone, Copy)]
struct Writers {
    score: usize,
    diagnostics: usize,
    traversability: Option<usize>,
    map: Option<usize>,
    costmap: Option<usize>,
    path: Option<usize>,
}

/// The live output topics and their message buffers.
pub struct LiveOutputs {
    writers: Writers,
    msgs: VisionMessages,
}

impl LiveOutputs {
    /// The output topics for a run with (or without) the vision and map stages, in the
    /// order [`LiveNode::open`] creates their writers.
    pub fn topics(vision: bool, map: bool) -> (Vec<(&'static str, &'static MsgDef)>, Self) {
        let mut topics = vec![
            (SCORE_TOPIC, Score::DEF),
            (DIAGNOSTICS_TOPIC, DiagnosticArray::DEF),
        ];
        let mut add = |on: bool, topic: &'static str, def: &'static MsgDef| {
            on.then(|| {
                topics.push((topic, def));
                topics.len() - 1
            })
        };
        let writers = Writers {
            score: 0,
            diagnostics: 1,
            traversability: add(vision, TRAVERSABILITY_TOPIC, Image::DEF),
            map: add(map, MAP_TOPIC, GridMap::DEF),
            costmap: add(map, COSTMAP_TOPIC, OccupancyGrid::DEF),
            path: add(map, PATH_TOPIC, Path::DEF),
        };
        let out = LiveOutputs {
            writers,
            msgs: VisionMessages::default(),
        };
        (topics, out)
    }

    /// Publish one `/diagnostics` array.
    pub fn diagnostics(&self, node: &mut LiveNode, msg: &DiagnosticArray) {
        node.publish(self.writers.diagnostics, msg);
    }

    /// This sink on `node` for one round of outputs.
    pub fn on<'a>(&'a mut self, node: &'a mut LiveNode) -> LiveSink<'a> {
        LiveSink { out: self, node }
    }
}

/// [`LiveOutputs`] bound to the node that publishes them.
pub struct LiveSink<'a> {
    out: &'a mut LiveOutputs,
    node: &'a mut LiveNode,
}

impl LiveSink<'_> {
    /// Publish on writer `w` if its stage runs (failures are counted by the node).
    fn publish<M: Ros2Message>(node: &mut LiveNode, w: Option<usize>, msg: &M) {
        if let Some(w) = w {
            node.publish(w, msg);
        }
    }
}

impl OutputSink for LiveSink<'_> {
    fn write_map(
        &mut self,
        t_ns: u64,
        map: &ElevationMap,
        plan: &PlanConfig,
    ) -> Result<(), RuntimeError> {
        let w = self.out.writers;
        Self::publish(self.node, w.map, &grid_map(t_ns, map));
        Self::publish(self.node, w.costmap, &costmap(t_ns, map, plan)?);
        Ok(())
    }

    fn write_path(
        &mut self,
        t_ns: u64,
        map: &ElevationMap,
        cells: &[Cell],
    ) -> Result<(), RuntimeError> {
        Self::publish(self.node, self.out.writers.path, &path(t_ns, map, cells));
        Ok(())
    }

    fn write_score(&mut self, t: f64, score: f32) -> Result<(), RuntimeError> {
        let (_, msg) = self.out.msgs.score(t, score);
        self.node.publish(self.out.writers.score, msg);
        Ok(())
    }

    fn write_traversability(&mut self, map: &TraversabilityMap) -> Result<(), RuntimeError> {
        let img = self.out.msgs.traversability(map);
        Self::publish(self.node, self.out.writers.traversability, img);
        Ok(())
    }
}
