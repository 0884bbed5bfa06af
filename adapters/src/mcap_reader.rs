//! Read a ROS 2 MCAP log into the profile's timestamped channel samples.
//!
//! [`McapLog::open`] checks each profile topic's channel (CDR encoding; a schema whose type
//! fits the profile's field paths, see [`crate::field_path`]), decodes every message on those
//! topics, and keeps per message its log time (ns) and the `(channel index, value)` pairs of the
//! profile channels it carries, sorted by log time (stable, so equal times keep file order).
//! Messages are ordered by their MCAP `log_time`. Sample time is the message's header stamp
//! (the sensor's own time) when it has a non-zero one, else its `log_time`: converted logs often
//! carry duplicate log times (the Jackal log has 359 odometry messages sharing a log time with
//! their predecessor) while the stamps are strictly increasing.
//!
//! Bad input never panics and loses no good data: a message that fails to decode, lacks a
//! field or holds NaN/inf is dropped and counted by reason; damaged files (cut, corrupt chunk,
//! bad CRC) are read as far as they are intact ([`crate::mcap_scan`]). Errors are for what
//! makes the log unusable for the profile: not MCAP, a missing topic, a wrong schema, or
//! nothing readable. Memory: the decoded values (8 bytes each) plus 16 bytes per message;
//! other topics (images, clouds) are skipped without being read.
//!
//! ```no_run
//! use cotrate_adapters::{mcap_reader::McapLog, profile::load_profile};
//! let profile = load_profile("jackal")?;
//! let mut log = McapLog::open("jackal_imu_odom.mcap", &profile)?;
//! let mut values = Vec::with_capacity(profile.s());
//! while let Some(t_ns) = log.next_message(&mut values) {
//!     for &(channel, value) in &values { /* feed the sync stage */ }
//! }
//! println!("{:?}", log.stats());
//! # Ok::<(), cotrate_adapters::AdapterError>(())
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Cursor};
use std::path::{Path, PathBuf};

use cotrate_core::profile::Profile;

use crate::channel_decode::{channel_topics, TopicDecoder};
use crate::mcap_records::{ChannelRec, SchemaRec};
use crate::mcap_scan::{walk, Damage, DropReason, RecordSink};
use crate::ros2_msgs::MsgType;
use crate::AdapterError;

/// Per-topic counts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    pub topic: String,
    /// Schema name found in the log.
    pub schema: String,
    pub read: u64,
    pub dropped: u64,
}

/// What a read found. `messages_read + messages_dropped` = messages seen on profile topics.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Messages on the profile's topics decoded and kept.
    pub messages_read: u64,
    /// Messages on the profile's topics lost (bad payload, NaN, damaged chunk, cut file).
    pub messages_dropped: u64,
    pub drops_by_reason: BTreeMap<DropReason, u64>,
    /// Damage notes, in file order.
    pub damage: Vec<Damage>,
    /// Per profile topic, in profile order.
    pub per_topic: Vec<TopicStats>,
}

/// A decoded log, iterated in log-time order.
#[derive(Debug)]
pub struct McapLog {
    path: PathBuf,
    entries: Vec<Entry>,
    values: Vec<(u16, f32)>,
    cursor: usize,
    stats: ReadStats,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    t_ns: u64,
    stamp_ns: u64,
    start: u32,
    len: u32,
}

impl McapLog {
    /// Read and decode the log at `path` for `profile`.
    pub fn open(path: impl AsRef<Path>, profile: &Profile) -> Result<Self, AdapterError> {
        let path = path.as_ref();
        let io = |source| AdapterError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        Self::read(BufReader::with_capacity(1 << 16, file), len, path, profile)
    }

    /// Decode an in-memory log (tests, fuzzing); errors name it `<memory>`.
    pub fn from_bytes(bytes: &[u8], profile: &Profile) -> Result<Self, AdapterError> {
        Self::read(
            Cursor::new(bytes),
            bytes.len() as u64,
            Path::new("<memory>"),
            profile,
        )
    }

    fn read<R: std::io::Read + std::io::Seek>(
        src: R,
        len: u64,
        path: &Path,
        profile: &Profile,
    ) -> Result<Self, AdapterError> {
        let mut sink = Sink::new(path, profile)?;
        let damage = walk(src, len, path, &mut sink)?;
        sink.finish(damage)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn stats(&self) -> &ReadStats {
        &self.stats
    }

    /// Messages kept.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Log time of the first and last kept message, ns.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        Some((self.entries.first()?.t_ns, self.entries.last()?.t_ns))
    }

    /// The next message in log-time order: fills `out` (cleared first) with its
    /// `(channel index, value)` pairs and returns its log time in ns. Allocates nothing once
    /// `out` has capacity for the profile's S channels.
    pub fn next_message(&mut self, out: &mut Vec<(u16, f32)>) -> Option<u64> {
        let e = *self.entries.get(self.cursor)?;
        self.cursor += 1;
        out.clear();
        out.extend_from_slice(self.slice(e));
        Some(e.t_ns)
    }

    /// Like [`Self::next_message`], returning `(log_time_ns, sample_time_ns)`: the sample time
    /// is the header stamp where the message has one (see the module docs).
    pub fn next_stamped(&mut self, out: &mut Vec<(u16, f32)>) -> Option<(u64, u64)> {
        let e = *self.entries.get(self.cursor)?;
        self.cursor += 1;
        out.clear();
        out.extend_from_slice(self.slice(e));
        Some((e.t_ns, e.stamp_ns))
    }

    /// Start [`Self::next_message`] from the first message again.
    pub fn rewind(&mut self) {
        self.cursor = 0;
    }

    /// All messages in log-time order, borrowing.
    pub fn messages(&self) -> impl Iterator<Item = (u64, &[(u16, f32)])> + '_ {
        self.entries.iter().map(|&e| (e.t_ns, self.slice(e)))
    }

    fn slice(&self, e: Entry) -> &[(u16, f32)] {
        let start = e.start as usize;
        &self.values[start..start + e.len as usize]
    }
}

/// One profile topic: its channels and what the log says about it.
struct TopicPlan {
    topic: String,
    /// The type the field paths fit first (for error messages).
    expected: MsgType,
    /// (profile channel index, field path).
    fields: Vec<(u16, String)>,
    schema: Option<String>,
    read: u64,
    dropped: u64,
}

/// A log channel on a profile topic.
struct ChannelPlan {
    topic: usize,
    schema_id: u16,
    /// Decoding plan, once the schema is known.
    resolved: Option<TopicDecoder>,
}

struct Sink {
    path: PathBuf,
    topics: Vec<TopicPlan>,
    schemas: BTreeMap<u16, SchemaRec>,
    channels: BTreeMap<u16, ChannelPlan>,
    /// Channel ids seen on other topics (their lost messages do not count).
    other_channels: std::collections::BTreeSet<u16>,
    lost: Vec<(Option<u16>, u64, DropReason)>,
    drops: BTreeMap<DropReason, u64>,
    entries: Vec<Entry>,
    values: Vec<(u16, f32)>,
    scratch: Vec<(u16, f32)>,
}

impl Sink {
    fn new(path: &Path, profile: &Profile) -> Result<Self, AdapterError> {
        let topics = channel_topics(profile)?
            .into_iter()
            .map(|t| TopicPlan {
                topic: t.topic,
                expected: t.expected,
                fields: t.fields,
                schema: None,
                read: 0,
                dropped: 0,
            })
            .collect();
        Ok(Sink {
            path: path.to_path_buf(),
            topics,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            other_channels: Default::default(),
            lost: Vec::new(),
            drops: BTreeMap::new(),
            entries: Vec::new(),
            values: Vec::new(),
            scratch: Vec::new(),
        })
    }

    /// Resolve a channel's decoding plan against its schema, if the schema is known.
    fn resolve(&mut self, channel_id: u16) -> Result<(), AdapterError> {
        let Some(ch) = self.channels.get(&channel_id) else {
            return Ok(());
        };
        if ch.resolved.is_some() {
            return Ok(());
        }
        let Some(schema) = self.schemas.get(&ch.schema_id) else {
            return Ok(());
        };
        let topic = &mut self.topics[ch.topic];
        topic.schema = Some(schema.name.clone());
        let wrong = || AdapterError::WrongSchema {
            path: self.path.clone(),
            topic: topic.topic.clone(),
            expected: topic.expected.schema_name().to_string(),
            got: schema.name.clone(),
        };
        let ty = MsgType::from_schema_name(&schema.name).ok_or_else(wrong)?;
        let decoder = TopicDecoder::resolve(ty, &topic.fields).ok_or_else(wrong)?;
        if let Some(ch) = self.channels.get_mut(&channel_id) {
            ch.resolved = Some(decoder);
        }
        Ok(())
    }

    fn drop_msg(&mut self, topic: usize, reason: DropReason) {
        self.topics[topic].dropped += 1;
        *self.drops.entry(reason).or_default() += 1;
    }

    fn finish(mut self, damage: Vec<Damage>) -> Result<McapLog, AdapterError> {
        for (channel, count, reason) in std::mem::take(&mut self.lost) {
            match channel {
                Some(id) if self.other_channels.contains(&id) => {}
                Some(id) if self.channels.contains_key(&id) => {
                    let topic = self.channels[&id].topic;
                    self.topics[topic].dropped += count;
                    *self.drops.entry(reason).or_default() += count;
                }
                _ => *self.drops.entry(reason).or_default() += count,
            }
        }
        let messages_read = self.entries.len() as u64;
        if messages_read == 0 && !damage.is_empty() {
            return Err(AdapterError::Unreadable {
                path: self.path,
                damage: damage[0].clone(),
            });
        }
        let known: Vec<bool> = (0..self.topics.len())
            .map(|i| self.channels.values().any(|c| c.topic == i))
            .collect();
        if let Some(i) = known.iter().position(|k| !k) {
            return Err(AdapterError::MissingTopic {
                path: self.path,
                topic: self.topics[i].topic.clone(),
                damage: damage.first().cloned(),
            });
        }
        self.entries.sort_by_key(|e| e.t_ns);
        let stats = ReadStats {
            messages_read,
            messages_dropped: self.drops.values().sum(),
            drops_by_reason: self.drops,
            damage,
            per_topic: self
                .topics
                .iter()
                .map(|t| TopicStats {
                    topic: t.topic.clone(),
                    schema: t.schema.clone().unwrap_or_default(),
                    read: t.read,
                    dropped: t.dropped,
                })
                .collect(),
        };
        Ok(McapLog {
            path: self.path,
            entries: self.entries,
            values: self.values,
            cursor: 0,
            stats,
        })
    }
}

impl RecordSink for Sink {
    fn wants(&self, channel_id: u16) -> bool {
        self.channels.contains_key(&channel_id)
    }

    fn schema(&mut self, s: SchemaRec) {
        self.schemas.entry(s.id).or_insert(s);
    }

    fn channel(&mut self, c: ChannelRec) -> Result<(), AdapterError> {
        if self.channels.contains_key(&c.id) || self.other_channels.contains(&c.id) {
            return Ok(());
        }
        let Some(topic) = self.topics.iter().position(|t| t.topic == c.topic) else {
            self.other_channels.insert(c.id);
            return Ok(());
        };
        if c.message_encoding != "cdr" {
            return Err(AdapterError::WrongEncoding {
                path: self.path.clone(),
                topic: c.topic,
                got: c.message_encoding,
            });
        }
        self.channels.insert(
            c.id,
            ChannelPlan {
                topic,
                schema_id: c.schema_id,
                resolved: None,
            },
        );
        self.resolve(c.id)
    }

    fn message(
        &mut self,
        channel_id: u16,
        log_time: u64,
        payload: &[u8],
    ) -> Result<(), AdapterError> {
        self.resolve(channel_id)?;
        let Some(ch) = self.channels.get(&channel_id) else {
            return Ok(());
        };
        let topic = ch.topic;
        let Some(decoder) = &ch.resolved else {
            self.drop_msg(topic, DropReason::BadRecord);
            return Ok(());
        };
        let stamp_ns = match decoder.decode(payload, log_time, &mut self.scratch) {
            Ok(t) => t,
            Err(r) => {
                self.drop_msg(topic, r);
                return Ok(());
            }
        };
        let start = u32::try_from(self.values.len()).ok();
        let len = u32::try_from(self.scratch.len()).ok();
        let (Some(start), Some(len)) = (start, len) else {
            self.drop_msg(topic, DropReason::BadRecord);
            return Ok(());
        };
        self.values.extend_from_slice(&self.scratch);
        self.entries.push(Entry {
            t_ns: log_time,
            stamp_ns,
            start,
            len,
        });
        self.topics[topic].read += 1;
        Ok(())
    }

    fn lost(&mut self, channel_id: Option<u16>, count: u64, reason: DropReason) {
        self.lost.push((channel_id, count, reason));
    }
}
