//! The live ROS 2 adapter (cargo feature `ros2`): `cotrate live` joins a DDS domain through
//! `ros2-client`, subscribes to every topic the robot profile names and publishes the
//! outputs, moving CDR payloads as bytes so that one decoder serves logs and live input.
//!
//! | module | owns |
//! |---|---|
//! | [`plan`] | the subscriptions of a profile: topic, message type, QoS, channels / bulk stage |
//! | [`node`] | [`node::LiveNode`]: the ROS 2 node, raw-CDR readers and writers, counted drops |
//! | [`raw_cdr`] | RustDDS adapters that move CDR bytes with the MCAP encapsulation header |
//!
//! ```no_run
//! use cotrate_adapters::live::{live_topics, LiveNode};
//! use cotrate_adapters::profile::load_profile;
//! let profile = load_profile("jackal")?;
//! let topics = live_topics(&profile)?;
//! let mut node = LiveNode::open(0, &topics, &[])?;
//! node.poll(&mut |m| {
//!     if let Some(dec) = &topics[m.topic].channels {
//!         let mut values = Vec::new();
//!         let _stamp_ns = dec.decode(m.payload, m.receive_ns, &mut values);
//!     }
//! });
//! # Ok::<(), cotrate_adapters::AdapterError>(())
//! ```

pub mod node;
pub mod plan;
pub mod raw_cdr;

pub use node::{LiveMessage, LiveNode, LiveStats};
pub use plan::{dds_type_name, live_topics, LiveTopic};
