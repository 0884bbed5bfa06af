//! The vision outputs of `cotrate run --out-mcap` and `cotrate live` (paper, "Visual
//! Traversability Estimation Model": the traversability image; "Problem definition": the
//! score `T_S`):
//!
//! * `/cotrate/traversability`: `sensor_msgs/msg/Image`, `32FC1` little endian, the head's
//!   map on its label grid, values in [0, 1], NaN where not predicted, stamped with the
//!   source image's stamp and frame id;
//! * `/cotrate/score`: `cotrate_msgs/msg/Score` (`std_msgs/Header header`, `float32 score`;
//!   the interface package `cotrate_msgs/`) per published window, frame `base_link`.
//!
//! [`VisionMessages`] builds both messages in reused buffers; the MCAP writer
//! ([`VisionOutputs`]) and the live publisher (`cotrate::live_out` in the CLI) send what it built.

use cotrate_adapters::mcap_writer::Ros2McapWriter;
use cotrate_adapters::ros2_msgs::cotrate_msgs::Score;
use cotrate_adapters::ros2_msgs::sensor_msgs::Image;
use cotrate_adapters::ros2_msgs::{Header, Ros2Message};

use crate::vision_state::TraversabilityMap;
use crate::RuntimeError;

/// Topic of the traversability images.
pub const TRAVERSABILITY_TOPIC: &str = "/cotrate/traversability";
/// Topic of the scores.
pub const SCORE_TOPIC: &str = "/cotrate/score";

/// The two vision messages, rebuilt in place for each output.
pub struct VisionMessages {
    image: Image,
    score: Score,
}

impl Default for VisionMessages {
    fn default() -> Self {
        VisionMessages {
            image: Image {
                encoding: "32FC1".into(),
                ..Image::default()
            },
            score: Score {
                header: Header::new(0, "base_link"),
                score: 0.0,
            },
        }
    }
}

impl VisionMessages {
    /// The `/cotrate/traversability` image of `map`.
    pub fn traversability(&mut self, map: &TraversabilityMap) -> &Image {
        let [h, wd] = map.size;
        let img = &mut self.image;
        img.header = Header::new(map.stamp_ns, &map.frame_id);
        (img.height, img.width, img.step) = (h as u32, wd as u32, 4 * wd as u32);
        img.data.clear();
        for v in &map.values {
            img.data.extend_from_slice(&v.to_le_bytes());
        }
        img
    }

    /// The `/cotrate/score` message of a score published at `t` (s), with its stamp in ns.
    pub fn score(&mut self, t: f64, score: f32) -> (u64, &Score) {
        let ns = (t.max(0.0) * 1e9).round() as u64;
        self.score.header = Header::new(ns, "base_link");
        self.score.score = score;
        (ns, &self.score)
    }
}

/// The two topics on one MCAP writer.
pub struct VisionOutputs {
    traversability: u16,
    score: u16,
    msgs: VisionMessages,
}

impl VisionOutputs {
    /// Registers both topics on `w`.
    pub fn register<W: std::io::Write + std::io::Seek>(
        w: &mut Ros2McapWriter<W>,
    ) -> Result<VisionOutputs, RuntimeError> {
        Ok(VisionOutputs {
            traversability: w.add_topic(TRAVERSABILITY_TOPIC, Image::DEF)?,
            score: w.add_topic(SCORE_TOPIC, Score::DEF)?,
            msgs: VisionMessages::default(),
        })
    }

    /// Writes one traversability map.
    pub fn write_map<W: std::io::Write + std::io::Seek>(
        &mut self,
        w: &mut Ros2McapWriter<W>,
        map: &TraversabilityMap,
    ) -> Result<(), RuntimeError> {
        let img = self.msgs.traversability(map);
        w.write_message(self.traversability, map.stamp_ns, img)?;
        Ok(())
    }

    /// Writes one published score at `t` (s).
    pub fn write_score<W: std::io::Write + std::io::Seek>(
        &mut self,
        w: &mut Ros2McapWriter<W>,
        t: f64,
        score: f32,
    ) -> Result<(), RuntimeError> {
        let (ns, msg) = self.msgs.score(t, score);
        w.write_message(self.score, ns, msg)?;
        Ok(())
    }
}
