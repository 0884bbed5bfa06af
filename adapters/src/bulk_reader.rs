//! Streaming reader for the bulk topics of a log: camera images, camera info, LiDAR clouds,
//! odometry poses and goals (paper, "Visual Traversability Estimation Model" and
//! "Traversability-Aware Navigation" take their inputs from these).
//!
//! [`McapLog`](crate::mcap_reader::McapLog) decodes the scalar channels of a whole log into
//! memory; images and clouds are far too large for that (a 10-minute simulated Spot log is
//! 300 MB, mostly pixels and points). [`TopicStream`] walks the file once with the `mcap`
//! crate's streaming [`LinearReader`] instead, so memory stays bounded by one chunk plus one
//! message, and hands out the CDR payload of each message on the wanted topics in file order
//! (a well-formed log's chunks are in log-time order), in a buffer it reuses.
//!
//! Each wanted topic names the message types it accepts; a channel whose schema is none of
//! them, or whose encoding is not `cdr`, is a typed error ([`AdapterError::WrongSchema`],
//! [`AdapterError::WrongEncoding`]). A wanted topic the file does not have is simply never
//! delivered. A damaged or cut file ends the stream with [`AdapterError::McapRead`] after
//! every message before the damage was delivered.
//!
//! [`BulkReader`] is the [`TopicStream`] of a robot profile's bulk topics ([`bulk_topics`]):
//! its camera (`sensor_msgs/msg/Image` or `CompressedImage`) and `CameraInfo`, its LiDAR
//! (`PointCloud2`), its odometry pose (`nav_msgs/msg/Odometry`, [`decode_odometry_pose`]) and
//! `/goal_pose` (`geometry_msgs/msg/PoseStamped`, [`decode_goal_pose`], the RViz/Nav2 goal).
//!
//! ```no_run
//! use cotrate_adapters::bulk_reader::{bulk_topics, BulkKind, BulkReader};
//! use cotrate_adapters::profile::load_profile;
//! let profile = load_profile("spot-sim")?;
//! let mut bulk = BulkReader::open("spot.mcap".as_ref(), &bulk_topics(&profile))?;
//! while let Some(m) = bulk.next()? {
//!     if m.kind == BulkKind::PointCloud { /* decode m.payload */ }
//! }
//! # Ok::<(), cotrate_adapters::AdapterError>(())
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use mcap::records::op;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use cotrate_core::profile::Profile;

use crate::mcap_records::{self, MESSAGE_HEADER_LEN};
use crate::ros2_msgs::{
    CameraInfo, CompressedImage, Header, Image, MsgDef, Odometry, PointCloud2, Pose, PoseStamped,
    Ros2Message,
};
use crate::AdapterError;

/// Largest record the stream holds in memory (a chunk), bytes.
const RECORD_LIMIT: usize = 1 << 30;

/// The RViz / Nav2 goal topic.
pub const GOAL_TOPIC: &str = "/goal_pose";

/// One message of a wanted topic: its index in the wanted list, the index of the accepted
/// type its channel has, its log time and its CDR payload (valid until the next call).
#[derive(Debug)]
pub struct StreamMessage<'a> {
    pub topic: usize,
    pub def: usize,
    pub log_time_ns: u64,
    pub payload: &'a [u8],
}

/// Messages seen per wanted topic.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StreamStats {
    pub delivered: Vec<u64>,
}

/// A single pass over an MCAP file delivering the messages of some topics.
pub struct TopicStream<'s> {
    path: PathBuf,
    src: Box<dyn Read + Send + 's>,
    reader: LinearReader,
    wanted: Vec<(String, Vec<&'static MsgDef>)>,
    schemas: BTreeMap<u16, String>,
    /// channel id -> (wanted index, def index)
    channels: BTreeMap<u16, (usize, usize)>,
    payload: Vec<u8>,
    stats: StreamStats,
    done: bool,
}

impl<'s> TopicStream<'s> {
    /// Open `path` for the `wanted` topics, each with the message types it accepts.
    pub fn open(
        path: &Path,
        wanted: Vec<(String, Vec<&'static MsgDef>)>,
    ) -> Result<TopicStream<'static>, AdapterError> {
        let file = File::open(path).map_err(|source| AdapterError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(TopicStream::from_reader(
            path,
            Box::new(BufReader::with_capacity(1 << 20, file)),
            wanted,
        ))
    }

    /// The same over any byte source (`path` only names it in errors).
    pub fn from_reader(
        path: &Path,
        src: Box<dyn Read + Send + 's>,
        wanted: Vec<(String, Vec<&'static MsgDef>)>,
    ) -> TopicStream<'s> {
        let n = wanted.len();
        TopicStream {
            path: path.to_path_buf(),
            src,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT),
            ),
            wanted,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            payload: Vec::new(),
            stats: StreamStats {
                delivered: vec![0; n],
            },
            done: false,
        }
    }

    pub fn stats(&self) -> &StreamStats {
        &self.stats
    }

    /// The next message on a wanted topic; `Ok(None)` at the end of the file.
    pub fn next_message(&mut self) -> Result<Option<StreamMessage<'_>>, AdapterError> {
        let path = &self.path;
        let bad = |record: &'static str, e: mcap_records::RecordError| AdapterError::BadRecord {
            path: path.clone(),
            record,
            reason: format!("{} at byte {}", e.what, e.at),
        };
        if self.done {
            return Ok(None);
        }
        while let Some(event) = self.reader.next_event() {
            let event = event.map_err(|source| {
                self.done = true;
                AdapterError::McapRead {
                    path: path.clone(),
                    source,
                }
            })?;
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = self.src.read(self.reader.insert(need)).map_err(|source| {
                        AdapterError::Io {
                            path: path.clone(),
                            source,
                        }
                    })?;
                    self.reader.notify_read(n);
                }
                LinearReadEvent::Record { opcode, data } => match opcode {
                    op::SCHEMA => {
                        let rec = mcap_records::schema(data).map_err(|e| bad("schema", e))?;
                        self.schemas.insert(rec.id, rec.name);
                    }
                    op::CHANNEL => {
                        let rec = mcap_records::channel(data).map_err(|e| bad("channel", e))?;
                        let Some(w) = self.wanted.iter().position(|(t, _)| *t == rec.topic) else {
                            continue;
                        };
                        let defs = &self.wanted[w].1;
                        // Canonical `pkg/msg/Type`; the ROS 1 style `pkg/Type` is accepted too.
                        let got = self
                            .schemas
                            .get(&rec.schema_id)
                            .cloned()
                            .unwrap_or_default();
                        let Some(d) = defs
                            .iter()
                            .position(|def| got == def.name || got == def.short_name())
                        else {
                            self.done = true;
                            return Err(AdapterError::WrongSchema {
                                path: path.clone(),
                                topic: rec.topic,
                                expected: defs
                                    .iter()
                                    .map(|d| d.name)
                                    .collect::<Vec<_>>()
                                    .join(" or "),
                                got,
                            });
                        };
                        if rec.message_encoding != "cdr" {
                            self.done = true;
                            return Err(AdapterError::WrongEncoding {
                                path: path.clone(),
                                topic: rec.topic,
                                got: rec.message_encoding,
                            });
                        }
                        self.channels.insert(rec.id, (w, d));
                    }
                    op::MESSAGE => {
                        let (channel, log_time_ns) =
                            mcap_records::message_header(data).map_err(|e| bad("message", e))?;
                        let Some(&(topic, def)) = self.channels.get(&channel) else {
                            continue;
                        };
                        self.payload.clear();
                        self.payload
                            .extend_from_slice(&data[MESSAGE_HEADER_LEN.min(data.len())..]);
                        self.stats.delivered[topic] += 1;
                        return Ok(Some(StreamMessage {
                            topic,
                            def,
                            log_time_ns,
                            payload: &self.payload,
                        }));
                    }
                    _ => {}
                },
            }
        }
        self.done = true;
        Ok(None)
    }
}

/// What a bulk topic carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BulkKind {
    Image,
    CompressedImage,
    CameraInfo,
    PointCloud,
    Odometry,
    GoalPose,
}

impl BulkKind {
    /// The message types a topic of this kind may have (the camera topic: either image type).
    fn defs(self) -> Vec<&'static MsgDef> {
        match self {
            BulkKind::Image | BulkKind::CompressedImage => {
                vec![Image::DEF, CompressedImage::DEF]
            }
            BulkKind::CameraInfo => vec![CameraInfo::DEF],
            BulkKind::PointCloud => vec![PointCloud2::DEF],
            BulkKind::Odometry => vec![Odometry::DEF],
            BulkKind::GoalPose => vec![PoseStamped::DEF],
        }
    }
}

/// The bulk topics `profile` names: camera image and info, LiDAR, odometry pose, and
/// [`GOAL_TOPIC`]. The camera's kind is settled by the file's schema ([`BulkMessage::kind`]).
pub fn bulk_topics(profile: &Profile) -> Vec<(String, BulkKind)> {
    let mut out = Vec::new();
    if let Some(cam) = &profile.camera {
        out.push((cam.image_topic.clone(), BulkKind::Image));
        out.push((cam.info_topic.clone(), BulkKind::CameraInfo));
    }
    if let Some(lidar) = &profile.lidar {
        out.push((lidar.topic.clone(), BulkKind::PointCloud));
    }
    if let Some(pose) = &profile.pose {
        out.push((pose.topic.clone(), BulkKind::Odometry));
    }
    out.push((GOAL_TOPIC.to_string(), BulkKind::GoalPose));
    out
}

/// One bulk message: its topic (index into the list given to [`BulkReader::open`]), kind,
/// log time and CDR payload (valid until the next call).
#[derive(Debug)]
pub struct BulkMessage<'a> {
    pub topic: usize,
    pub kind: BulkKind,
    pub log_time_ns: u64,
    pub payload: &'a [u8],
}

/// The [`TopicStream`] of a profile's bulk topics.
pub struct BulkReader {
    kinds: Vec<BulkKind>,
    stream: TopicStream<'static>,
}

impl BulkReader {
    pub fn open(path: &Path, topics: &[(String, BulkKind)]) -> Result<BulkReader, AdapterError> {
        let wanted = topics.iter().map(|(t, k)| (t.clone(), k.defs())).collect();
        Ok(BulkReader {
            kinds: topics.iter().map(|(_, k)| *k).collect(),
            stream: TopicStream::open(path, wanted)?,
        })
    }

    /// Messages delivered per topic (same order as the list given to `open`).
    pub fn delivered(&self) -> &[u64] {
        &self.stream.stats().delivered
    }

    /// The next bulk message in file order; `Ok(None)` at the end.
    #[allow(clippy::should_implement_trait)] // lending: the payload borrows the reader
    pub fn next(&mut self) -> Result<Option<BulkMessage<'_>>, AdapterError> {
        let kinds = &self.kinds;
        Ok(self.stream.next_message()?.map(|m| {
            let kind = match (kinds[m.topic], m.def) {
                (BulkKind::Image, 1) => BulkKind::CompressedImage,
                (k, _) => k,
            };
            BulkMessage {
                topic: m.topic,
                kind,
                log_time_ns: m.log_time_ns,
                payload: m.payload,
            }
        }))
    }
}

/// Header stamp in seconds; a zero stamp falls back to the log time (as the scalar reader).
pub fn stamp_s(header: &Header, log_time_ns: u64) -> f64 {
    let (s, ns) = (header.stamp.sec, header.stamp.nanosec);
    if s == 0 && ns == 0 {
        log_time_ns as f64 * 1e-9
    } else {
        s as f64 + ns as f64 * 1e-9
    }
}

fn pose_iso(p: &Pose) -> Isometry3<f64> {
    let q = &p.orientation;
    Isometry3::from_parts(
        Translation3::new(p.position.x, p.position.y, p.position.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

/// `(stamp s, odom <- base_link)` of a `nav_msgs/msg/Odometry` payload. A non-finite pose
/// decodes (the pose buffer refuses it, counted).
pub fn decode_odometry_pose(
    payload: &[u8],
    log_time_ns: u64,
) -> Result<(f64, Isometry3<f64>), AdapterError> {
    let m = Odometry::decode(payload)?;
    Ok((stamp_s(&m.header, log_time_ns), pose_iso(&m.pose.pose)))
}

/// `(stamp s, [x, y] in the goal's frame)` of a `geometry_msgs/msg/PoseStamped` goal.
pub fn decode_goal_pose(payload: &[u8], log_time_ns: u64) -> Result<(f64, [f64; 2]), AdapterError> {
    let m = PoseStamped::decode(payload)?;
    let p = m.pose.position;
    Ok((stamp_s(&m.header, log_time_ns), [p.x, p.y]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap_writer::Ros2McapWriter;
    use crate::ros2_msgs::{Odometry, UInt8};

    fn odom(t_ns: u64, x: f64) -> Odometry {
        let mut m = Odometry {
            header: Header::new(t_ns, "odom"),
            ..Default::default()
        };
        m.pose.pose.position.x = x;
        m.pose.pose.orientation.w = 1.0;
        m
    }

    fn write_log(path: &Path, wrong_goal_type: bool) {
        let mut w = Ros2McapWriter::create(path).unwrap();
        let o = w
            .add_topic("/odom", &crate::ros2_msgs::nav_msgs::ODOMETRY)
            .unwrap();
        let other = w
            .add_topic("/other", &crate::ros2_msgs::std_msgs::UINT8)
            .unwrap();
        let goal_def = if wrong_goal_type {
            &crate::ros2_msgs::std_msgs::UINT8
        } else {
            &crate::ros2_msgs::geometry_msgs::POSE_STAMPED
        };
        let g = w.add_topic(GOAL_TOPIC, goal_def).unwrap();
        for k in 0..5u64 {
            let t = 1_000_000_000 + k * 100_000_000;
            w.write_message(o, t, &odom(t, k as f64)).unwrap();
            w.write_message(other, t, &UInt8 { data: 1 }).unwrap();
        }
        if wrong_goal_type {
            w.write_message(g, 2_000_000_000, &UInt8 { data: 3 })
                .unwrap();
        } else {
            let mut goal = PoseStamped {
                header: Header::new(2_000_000_000, "odom"),
                ..Default::default()
            };
            goal.pose.position.x = 4.0;
            goal.pose.position.y = -2.0;
            w.write_message(g, 2_000_000_000, &goal).unwrap();
        }
        w.finish().unwrap();
    }

    fn topics() -> Vec<(String, BulkKind)> {
        vec![
            ("/odom".into(), BulkKind::Odometry),
            ("/camera/image_raw".into(), BulkKind::Image),
            (GOAL_TOPIC.into(), BulkKind::GoalPose),
        ]
    }

    #[test]
    fn streams_wanted_topics_in_order_and_skips_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.mcap");
        write_log(&path, false);
        let mut r = BulkReader::open(&path, &topics()).unwrap();
        let mut xs = Vec::new();
        let mut goal = None;
        while let Some(m) = r.next().unwrap() {
            match m.kind {
                BulkKind::Odometry => {
                    let (t, iso) = decode_odometry_pose(m.payload, m.log_time_ns).unwrap();
                    xs.push((t, iso.translation.vector.x));
                }
                BulkKind::GoalPose => goal = Some(decode_goal_pose(m.payload, 0).unwrap()),
                k => panic!("unexpected {k:?}"),
            }
        }
        assert_eq!(xs.len(), 5);
        assert!((xs[3].0 - 1.3).abs() < 1e-9 && xs[3].1 == 3.0);
        assert_eq!(goal, Some((2.0, [4.0, -2.0])));
        assert_eq!(r.delivered(), &[5, 0, 1]);
        assert!(r.next().unwrap().is_none());
    }

    #[test]
    fn a_wrong_type_is_a_typed_error_after_the_good_messages() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.mcap");
        write_log(&path, true);
        let mut r = BulkReader::open(&path, &topics()).unwrap();
        let err = loop {
            match r.next() {
                Ok(Some(_)) => continue,
                Ok(None) => panic!("no error"),
                Err(e) => break e,
            }
        };
        assert!(matches!(err, AdapterError::WrongSchema { ref topic, .. } if topic == GOAL_TOPIC));
        assert!(r.next().unwrap().is_none());
    }

    #[test]
    fn a_cut_file_delivers_its_intact_prefix_then_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.mcap");
        write_log(&path, false);
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let mut r = BulkReader::open(&cut, &topics()).unwrap();
        let mut n = 0;
        let end = loop {
            match r.next() {
                Ok(Some(_)) => n += 1,
                other => break other.map(|_| ()),
            }
        };
        // Nothing invented, and the cut is reported, not a panic nor a clean end.
        assert!(n <= 6, "{n} messages from half a file");
        assert!(end.is_err(), "a cut file ended cleanly");
    }
}
