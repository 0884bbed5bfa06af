//! Write ROS 2 MCAP logs the way rosbag2 does: profile `ros2`, schemas named `pkg/msg/Type`
//! with encoding `ros2msg` and the full dependency text, channels with message encoding `cdr`
//! and `offered_qos_profiles` metadata, zstd-compressed chunks, and at the end the `rosbag2`
//! metadata record ([`crate::rosbag2_metadata`]).
//!
//! Output is deterministic: a fixed library string, single-threaded zstd, metadata from the
//! messages only, so the same messages into a file of the same name give identical bytes.
//! One payload buffer is reused for every message. Used by the simulator (`cotrate-sim`) and
//! by tests to build logs that go through the real reading path.
//!
//! ```
//! use cotrate_adapters::mcap_writer::Ros2McapWriter;
//! use cotrate_adapters::ros2_msgs::{Imu, MsgType};
//! let dir = tempfile::tempdir().unwrap();
//! let mut w = Ros2McapWriter::create(dir.path().join("log.mcap")).unwrap();
//! let imu = w.add_topic("/imu/data", MsgType::Imu).unwrap();
//! w.write_imu(imu, 1_000_000_000, &Imu::default()).unwrap();
//! w.finish().unwrap();
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Cursor, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use crate::ros2_msgs::{Imu, JointState, MsgDef, Odometry, Ros2Message, Twist, TwistStamped};
use crate::rosbag2_metadata::{self, BagInfo, TopicInfo, OFFERED_QOS_PROFILES};
use crate::AdapterError;

/// The MCAP header's library string (fixed, so output does not depend on versions).
pub const LIBRARY: &str = "cotrate";

/// Options for [`Ros2McapWriter`]; the defaults suit logs and tests.
#[derive(Debug, Clone)]
pub struct WriterOptions {
    /// Uncompressed bytes per chunk (smaller = more chunks; tests use this to get many).
    pub chunk_size: u64,
    /// zstd-compress chunks (else uncompressed chunks).
    pub zstd: bool,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            chunk_size: 256 * 1024,
            zstd: true,
        }
    }
}

/// One registered channel.
struct Channel {
    topic: String,
    def: &'static MsgDef,
    /// Messages written so far (also the next sequence number, wrapping).
    count: u64,
}

/// A ROS 2 MCAP writer.
pub struct Ros2McapWriter<W: Write + Seek> {
    inner: Writer<W>,
    path: PathBuf,
    /// schema name -> schema id.
    schemas: BTreeMap<&'static str, u16>,
    channels: BTreeMap<u16, Channel>,
    /// First and last log time written.
    span_ns: Option<(u64, u64)>,
    /// Reused CDR payload buffer.
    buf: Vec<u8>,
}

impl Ros2McapWriter<BufWriter<File>> {
    /// Create (truncate) the file at `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, AdapterError> {
        Self::create_with(path, &WriterOptions::default())
    }

    pub fn create_with(path: impl AsRef<Path>, opts: &WriterOptions) -> Result<Self, AdapterError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| AdapterError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::new(file), path, opts)
    }
}

impl Ros2McapWriter<Cursor<Vec<u8>>> {
    /// A writer into memory; [`Self::finish`] returns the cursor holding the bytes.
    pub fn in_memory(opts: &WriterOptions) -> Result<Self, AdapterError> {
        Self::new(Cursor::new(Vec::new()), Path::new("<memory>"), opts)
    }
}

impl<W: Write + Seek> Ros2McapWriter<W> {
    /// Wrap any seekable writer; `path` names it in errors.
    pub fn new(w: W, path: &Path, opts: &WriterOptions) -> Result<Self, AdapterError> {
        let options = WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(opts.zstd.then_some(Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(opts.chunk_size));
        let inner = options
            .create(w)
            .map_err(|source| AdapterError::McapWrite {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Ros2McapWriter {
            inner,
            path: path.to_path_buf(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            span_ns: None,
            buf: Vec::new(),
        })
    }

    fn err(&self) -> impl Fn(mcap::McapError) -> AdapterError + '_ {
        |source| AdapterError::McapWrite {
            path: self.path.clone(),
            source,
        }
    }

    /// Register a topic of type `def` (a [`crate::ros2_msgs::MsgType`] or any `MsgDef`);
    /// returns its id for the `write_*` calls.
    pub fn add_topic(
        &mut self,
        topic: &str,
        def: impl Into<&'static MsgDef>,
    ) -> Result<u16, AdapterError> {
        let def = def.into();
        let schema_id = match self.schemas.get(def.name) {
            Some(&id) => id,
            None => {
                let text = def.schema_text();
                let id = self
                    .inner
                    .add_schema(def.name, "ros2msg", text.as_bytes())
                    .map_err(|source| AdapterError::McapWrite {
                        path: self.path.clone(),
                        source,
                    })?;
                self.schemas.insert(def.name, id);
                id
            }
        };
        let metadata = BTreeMap::from([(
            "offered_qos_profiles".to_string(),
            OFFERED_QOS_PROFILES.to_string(),
        )]);
        let id = self
            .inner
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(self.err())?;
        self.channels.insert(
            id,
            Channel {
                topic: topic.to_string(),
                def,
                count: 0,
            },
        );
        Ok(id)
    }

    /// Write an already-encoded payload (tests use this for damaged payloads).
    pub fn write_raw(&mut self, id: u16, t_ns: u64, payload: &[u8]) -> Result<(), AdapterError> {
        let Some(ch) = self.channels.get_mut(&id) else {
            return Err(AdapterError::WriterTopic {
                path: self.path.clone(),
                id,
                registered: None,
                wanted: "message",
            });
        };
        let sequence = ch.count as u32;
        ch.count += 1;
        self.span_ns = Some(match self.span_ns {
            Some((a, b)) => (a.min(t_ns), b.max(t_ns)),
            None => (t_ns, t_ns),
        });
        let header = MessageHeader {
            channel_id: id,
            sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.inner
            .write_to_known_channel(&header, payload)
            .map_err(|source| AdapterError::McapWrite {
                path: self.path.clone(),
                source,
            })
    }

    /// Write any message; the topic must have been added with its type.
    pub fn write_message<M: Ros2Message>(
        &mut self,
        id: u16,
        t_ns: u64,
        msg: &M,
    ) -> Result<(), AdapterError> {
        match self.channels.get(&id) {
            Some(ch) if ch.def.name == M::DEF.name => {}
            other => {
                return Err(AdapterError::WriterTopic {
                    path: self.path.clone(),
                    id,
                    registered: other.map(|ch| ch.def.name),
                    wanted: M::DEF.name,
                })
            }
        }
        let mut buf = std::mem::take(&mut self.buf);
        let written = msg
            .encode_into(&mut buf)
            .and_then(|()| self.write_raw(id, t_ns, &buf));
        self.buf = buf;
        written
    }

    /// Messages written to channel `id` so far.
    pub fn message_count(&self, id: u16) -> Option<u64> {
        self.channels.get(&id).map(|ch| ch.count)
    }

    pub fn write_imu(&mut self, id: u16, t_ns: u64, msg: &Imu) -> Result<(), AdapterError> {
        self.write_message(id, t_ns, msg)
    }

    pub fn write_odometry(
        &mut self,
        id: u16,
        t_ns: u64,
        msg: &Odometry,
    ) -> Result<(), AdapterError> {
        self.write_message(id, t_ns, msg)
    }

    pub fn write_joint_state(
        &mut self,
        id: u16,
        t_ns: u64,
        msg: &JointState,
    ) -> Result<(), AdapterError> {
        self.write_message(id, t_ns, msg)
    }

    pub fn write_twist(&mut self, id: u16, t_ns: u64, msg: &Twist) -> Result<(), AdapterError> {
        self.write_message(id, t_ns, msg)
    }

    pub fn write_twist_stamped(
        &mut self,
        id: u16,
        t_ns: u64,
        msg: &TwistStamped,
    ) -> Result<(), AdapterError> {
        self.write_message(id, t_ns, msg)
    }

    /// Write the `rosbag2` metadata record, the summary and footer, flush, and hand back the
    /// underlying writer.
    pub fn finish(mut self) -> Result<W, AdapterError> {
        let topics: Vec<TopicInfo> = self
            .channels
            .values()
            .map(|ch| TopicInfo {
                name: ch.topic.clone(),
                type_name: ch.def.name,
                message_count: ch.count,
            })
            .collect();
        let file_name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let metadata = Metadata {
            name: rosbag2_metadata::RECORD_NAME.to_string(),
            metadata: rosbag2_metadata::record(&BagInfo {
                file_name: &file_name,
                span_ns: self.span_ns,
                topics: &topics,
            }),
        };
        self.inner.write_metadata(&metadata).map_err(self.err())?;
        self.inner.finish().map_err(self.err())?;
        let path = self.path.clone();
        let mut w = self.inner.into_inner();
        w.flush()
            .map_err(|source| AdapterError::Io { path, source })?;
        Ok(w)
    }
}
