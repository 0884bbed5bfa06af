//! Camera messages of a log or a live topic into the executive's vision rate group.

use std::collections::BTreeMap;

use cotrate_adapters::bulk_reader::{BulkKind, BulkMessage};
use cotrate_adapters::cdr;
use cotrate_adapters::image_decode::{decode_compressed, decode_image, drop_reason, Rgb8Frame};
use cotrate_adapters::ros2_msgs::sensor_msgs::{CompressedImage, Image};

use crate::executive::Executive;
use crate::RuntimeError;

/// Camera messages of a log into the vision group: raw and compressed images decoded into
/// one reused rgb8 buffer; an undecodable frame is counted (`frames_dropped`) under its
/// reason, an unknown encoding under its name (the run report's drops).
#[derive(Debug, Default)]
pub struct ImageInput {
    frame: Rgb8Frame,
    drops: BTreeMap<String, u64>,
}

impl ImageInput {
    /// Decodes `m` (an Image or CompressedImage) and queues it; nothing without vision.
    pub fn feed(&mut self, exec: &mut Executive, m: &BulkMessage<'_>) -> Result<(), RuntimeError> {
        if !exec.has_vision() {
            return Ok(());
        }
        let decoded = if m.kind == BulkKind::CompressedImage {
            cdr::decode::<CompressedImage>(m.payload, "sensor_msgs/msg/CompressedImage")
                .and_then(|msg| decode_compressed(&msg, &mut self.frame).map(|_| msg.header))
        } else {
            cdr::decode::<Image>(m.payload, "sensor_msgs/msg/Image")
                .and_then(|msg| decode_image(&msg, &mut self.frame).map(|_| msg.header))
        };
        match decoded {
            Ok(header) => {
                let stamp = &header.stamp;
                let ns = u64::try_from(stamp.sec).unwrap_or(0) * 1_000_000_000
                    + u64::from(stamp.nanosec);
                let ns = if ns == 0 { m.log_time_ns } else { ns };
                let f = &self.frame;
                exec.push_image(ns, &header.frame_id, f.width, f.height, &f.rgb)?;
            }
            Err(e) => {
                exec.count_undecodable_frame()?;
                *self.drops.entry(drop_reason(&e)).or_insert(0) += 1;
            }
        }
        Ok(())
    }

    /// `(reason, count)` of the frames that did not decode.
    pub fn drops(&self) -> impl Iterator<Item = (String, u64)> + '_ {
        self.drops.iter().map(|(k, v)| (k.clone(), *v))
    }
}
