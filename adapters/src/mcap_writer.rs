//! Write ROS 2 MCAP logs: CDR messages with `ros2msg` schemas, zstd-compressed chunks.
//!
//! Used by the simulator and by tests to build logs that go through the real reading path.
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

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};

use crate::ros2_msgs::{Imu, JointState, MsgType, Odometry, Ros2Message, Twist, TwistStamped};
use crate::AdapterError;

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

/// A ROS 2 MCAP writer.
pub struct Ros2McapWriter<W: Write + Seek> {
    inner: Writer<W>,
    path: PathBuf,
    schemas: BTreeMap<MsgType, u16>,
    /// channel id -> (type, next sequence number).
    topics: BTreeMap<u16, (MsgType, u32)>,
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
            .library("cotrate-adapters")
            .compression(opts.zstd.then_some(Compression::Zstd))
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
            topics: BTreeMap::new(),
        })
    }

    fn err(&self) -> impl Fn(mcap::McapError) -> AdapterError + '_ {
        |source| AdapterError::McapWrite {
            path: self.path.clone(),
            source,
        }
    }

    /// Register a topic of type `ty`; returns its id for the `write_*` calls.
    pub fn add_topic(&mut self, topic: &str, ty: MsgType) -> Result<u16, AdapterError> {
        let schema_id = match self.schemas.get(&ty) {
            Some(&id) => id,
            None => {
                let text = ty.schema_text();
                let id = self
                    .inner
                    .add_schema(ty.schema_name(), "ros2msg", text.as_bytes())
                    .map_err(|source| AdapterError::McapWrite {
                        path: self.path.clone(),
                        source,
                    })?;
                self.schemas.insert(ty, id);
                id
            }
        };
        let id = self
            .inner
            .add_channel(schema_id, topic, "cdr", &BTreeMap::new())
            .map_err(self.err())?;
        self.topics.insert(id, (ty, 0));
        Ok(id)
    }

    /// Write an already-encoded payload (tests use this for damaged payloads).
    pub fn write_raw(&mut self, id: u16, t_ns: u64, payload: &[u8]) -> Result<(), AdapterError> {
        let Some((_, seq)) = self.topics.get_mut(&id) else {
            return Err(AdapterError::WriterTopic {
                path: self.path.clone(),
                id,
                registered: None,
                wanted: "message",
            });
        };
        let sequence = *seq;
        *seq = seq.wrapping_add(1);
        let header = MessageHeader {
            channel_id: id,
            sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.inner
            .write_to_known_channel(&header, payload)
            .map_err(self.err())
    }

    /// Write any supported message; the topic must have been added with its type.
    pub fn write_message<M: Ros2Message>(
        &mut self,
        id: u16,
        t_ns: u64,
        msg: &M,
    ) -> Result<(), AdapterError> {
        match self.topics.get(&id) {
            Some((ty, _)) if *ty == M::TYPE => {}
            other => {
                return Err(AdapterError::WriterTopic {
                    path: self.path.clone(),
                    id,
                    registered: other.map(|(ty, _)| ty.schema_name()),
                    wanted: M::TYPE.schema_name(),
                })
            }
        }
        let payload = msg.encode()?;
        self.write_raw(id, t_ns, &payload)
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

    /// Write the summary and footer, flush, and hand back the underlying writer.
    pub fn finish(mut self) -> Result<W, AdapterError> {
        self.inner.finish().map_err(self.err())?;
        let path = self.path.clone();
        let mut w = self.inner.into_inner();
        w.flush()
            .map_err(|source| AdapterError::Io { path, source })?;
        Ok(w)
    }
}
