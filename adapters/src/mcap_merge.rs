//! Merging MCAP logs into one file, in log-time order: `cotrate demo` puts its `/cotrate/*`
//! outputs beside the input topics they were computed from, so that one file opened in a
//! robotics viewer shows the camera, the traversability image, the map and the path together.
//!
//! Schemas and channels are copied as they are (name, encoding, schema text, metadata); a
//! topic present in several inputs with the same schema and metadata becomes one channel. A damaged input
//! is an error naming the file: the merge is an offline tool, never part of a cycle.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::MessageHeader;
use mcap::WriteOptions;

use crate::AdapterError;

/// What [`merge`] wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MergeStats {
    pub messages: u64,
    /// Messages per topic.
    pub topics: BTreeMap<String, u64>,
}

/// Writes every message of `inputs` into `out` (zstd chunks), sorted by log time (ties keep
/// the inputs' order).
pub fn merge(inputs: &[&Path], out: &Path) -> Result<MergeStats, AdapterError> {
    let files: Vec<Vec<u8>> = inputs
        .iter()
        .map(|p| {
            std::fs::read(p).map_err(|source| AdapterError::Io {
                path: p.to_path_buf(),
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    let mut messages = Vec::new();
    for (path, bytes) in inputs.iter().zip(&files) {
        let stream = mcap::MessageStream::new(bytes).map_err(|source| AdapterError::McapRead {
            path: path.to_path_buf(),
            source,
        })?;
        for m in stream {
            messages.push(m.map_err(|source| AdapterError::McapRead {
                path: path.to_path_buf(),
                source,
            })?);
        }
    }
    messages.sort_by_key(|m| m.log_time);

    let write_err = |source| AdapterError::McapWrite {
        path: out.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(out).map_err(|source| AdapterError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let mut w = WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(std::io::BufWriter::new(file))
        .map_err(write_err)?;
    // Input channel (its `Arc`, shared by all its messages) -> output channel id. The writer
    // returns the existing id for a schema or channel of the same content, so a topic in
    // several inputs becomes one channel.
    let mut ids: BTreeMap<*const mcap::Channel, u16> = BTreeMap::new();
    // Output channel id -> (topic, messages written: the next sequence number).
    let mut written: BTreeMap<u16, (&str, u64)> = BTreeMap::new();
    for m in &messages {
        let ch = &m.channel;
        let id = match ids.get(&std::sync::Arc::as_ptr(ch)) {
            Some(&id) => id,
            None => {
                let schema_id = match &ch.schema {
                    Some(s) => w
                        .add_schema(&s.name, &s.encoding, &s.data)
                        .map_err(write_err)?,
                    None => 0,
                };
                let id = w
                    .add_channel(schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)
                    .map_err(write_err)?;
                ids.insert(std::sync::Arc::as_ptr(ch), id);
                id
            }
        };
        let count = &mut written.entry(id).or_insert((&ch.topic, 0)).1;
        let header = MessageHeader {
            channel_id: id,
            sequence: *count as u32,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        *count += 1;
        w.write_to_known_channel(&header, &m.data)
            .map_err(write_err)?;
    }
    let mut stats = MergeStats {
        messages: messages.len() as u64,
        ..MergeStats::default()
    };
    for (topic, n) in written.into_values() {
        *stats.topics.entry(topic.to_string()).or_insert(0) += n;
    }
    w.finish().map_err(write_err)?;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap_writer::Ros2McapWriter;
    use crate::ros2_msgs::{MsgType, Twist};

    fn log(path: &Path, topic: &str, stamps: &[u64]) {
        let mut w = Ros2McapWriter::create(path).unwrap();
        let id = w.add_topic(topic, MsgType::Twist).unwrap();
        for &t in stamps {
            w.write_twist(id, t, &Twist::default()).unwrap();
        }
        w.finish().unwrap();
    }

    #[test]
    fn merges_in_log_time_order_and_keeps_schemas() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, out) = (
            dir.path().join("a.mcap"),
            dir.path().join("b.mcap"),
            dir.path().join("out.mcap"),
        );
        log(&a, "/in", &[10, 30, 50]);
        log(&b, "/cotrate/out", &[20, 40]);
        let stats = merge(&[&a, &b], &out).unwrap();
        assert_eq!(stats.messages, 5);
        assert_eq!(stats.topics["/in"], 3);
        let bytes = std::fs::read(&out).unwrap();
        let got: Vec<(String, u64, String)> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let schema = m.channel.schema.as_ref().unwrap().name.clone();
                (m.channel.topic.clone(), m.log_time, schema)
            })
            .collect();
        let times: Vec<u64> = got.iter().map(|g| g.1).collect();
        assert_eq!(times, [10, 20, 30, 40, 50]);
        assert!(got.iter().all(|g| g.2 == "geometry_msgs/msg/Twist"));
    }

    #[test]
    fn a_damaged_input_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let (a, out) = (dir.path().join("a.mcap"), dir.path().join("out.mcap"));
        std::fs::write(&a, b"not an mcap file at all").unwrap();
        let e = merge(&[&a], &out).unwrap_err();
        assert!(e.to_string().contains("a.mcap"), "{e}");
    }
}
