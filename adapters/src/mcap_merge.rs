//! Merging MCAP logs into one file, in log-time order: `cotrate demo` puts its `/cotrate/*`
//! outputs beside the input topics they were computed from, so that one file opened in a
//! robotics viewer shows the camera, the traversability image, the map and the path together.
//!
//! Schemas and channels are copied as they are (name, encoding, schema text, metadata); a
//! topic present in several inputs with the same schema becomes one channel. A damaged input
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
    // (topic, schema name, schema data) -> (channel id, next sequence)
    let mut ids: BTreeMap<(String, String, Vec<u8>), (u16, u32)> = BTreeMap::new();
    let mut stats = MergeStats::default();
    for m in &messages {
        let ch = &m.channel;
        let (name, encoding, data) = match &ch.schema {
            Some(s) => (s.name.clone(), s.encoding.clone(), s.data.to_vec()),
            None => (String::new(), String::new(), Vec::new()),
        };
        let key = (ch.topic.clone(), name.clone(), data.clone());
        let (id, seq) = match ids.get_mut(&key) {
            Some(v) => v,
            None => {
                let schema_id = if name.is_empty() && encoding.is_empty() {
                    0
                } else {
                    w.add_schema(&name, &encoding, &data).map_err(write_err)?
                };
                let id = w
                    .add_channel(schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)
                    .map_err(write_err)?;
                ids.entry(key).or_insert((id, 0))
            }
        };
        let header = MessageHeader {
            channel_id: *id,
            sequence: *seq,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        *seq = seq.wrapping_add(1);
        w.write_to_known_channel(&header, &m.data)
            .map_err(write_err)?;
        stats.messages += 1;
        *stats.topics.entry(ch.topic.clone()).or_insert(0) += 1;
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
