//! # cotrate-adapters — the thin edges of COTRATE
//!
//! Everything that touches files or wire formats: MCAP logs with ROS 2 CDR messages, BorealTC
//! style CSV runs, and robot profiles in TOML. Adapters turn outside data into timestamped
//! scalar samples for the core and never panic on bad input: damage is a typed
//! [`AdapterError`] or a counted drop. The simulated world that writes logs through these
//! edges is its own crate, `cotrate-sim` (`adapters/sim/`); nothing here depends on it.
//!
//! | module | what it owns |
//! |---|---|
//! | [`profile`] | bundled and file profiles: parse (`deny_unknown_fields`) + validate |
//! | [`mcap_reader`] | [`mcap_reader::McapLog`]: profile channels from a ROS 2 MCAP log, in log-time order |
//! | [`bulk_reader`] | [`bulk_reader::BulkReader`]: images, clouds, poses and goals streamed in file order, bounded memory |
//! | [`mcap_scan`] | damage-tolerant MCAP record walk, [`mcap_scan::Damage`], [`mcap_scan::DropReason`] |
//! | [`mcap_records`] | bounds-checked MCAP record body parsers |
//! | [`mcap_writer`] | [`mcap_writer::Ros2McapWriter`]: ROS 2 CDR messages into zstd-chunked MCAP, rosbag2 style |
//! | [`rosbag2_metadata`] | the `rosbag2` metadata record (`metadata.yaml` content) `ros2 bag info` reads |
//! | [`ros2_msgs`] | the ROS 2 message types (one file per package) as CDR serde structs, with schema texts |
//! | [`point_cloud`] | [`point_cloud::PointCloudView`]: PointCloud2 points by their `fields`, checked, into caller buffers |
//! | [`channel_decode`] | the one decoder of profile channel topics (MCAP reader and live input) |
//! | [`live`] | (feature `ros2`) the live ROS 2 adapter: subscriptions, raw-CDR readers and writers through `ros2-client` |
//! | [`cdr`] | bounded CDR (de)serialisation helpers |
//! | [`image_decode`] | camera images (raw rgb8/bgr8/rgba8/mono8, JPEG, PNG) into reused rgb8 buffers |
//! | [`field_path`] | profile field paths (`twist.twist.linear.x`, `effort[3]`) to message scalars |
//! | [`csv_runs`] | labelled BorealTC-style CSV runs |
//! | [`labelled_log`] | labelled terrain blocks, visit order and effort from a log's ground truth (`/gt/*`) |

pub mod bulk_reader;
pub mod cdr;
pub mod channel_decode;
pub mod csv_runs;
pub mod error;
pub mod field_path;
pub mod image_decode;
pub mod labelled_log;
#[cfg(feature = "ros2")]
pub mod live;
pub mod mcap_merge;
pub mod mcap_reader;
pub mod mcap_records;
pub mod mcap_scan;
pub mod mcap_writer;
pub mod point_cloud;
pub mod profile;
pub mod ros2_msgs;
pub mod rosbag2_metadata;

pub use error::AdapterError;
