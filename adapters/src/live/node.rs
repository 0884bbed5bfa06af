//! [`LiveNode`]: one ROS 2 node on a DDS domain through `ros2-client` (Atostek, on RustDDS),
//! with a raw-CDR reader per input topic and a raw-CDR writer per output topic.
//!
//! Topics and type names are ROS 2's (`ros2_client::Node::create_topic`: `rt/` prefix,
//! `pkg::msg::dds_::Type_`); the readers and writers move CDR bytes ([`super::raw_cdr`]) so
//! the caller decodes with the MCAP reader's code. Readers live for the whole run, so a
//! writer that goes away and comes back is matched again by DDS discovery, no code here.
//!
//! Counted, never fatal: samples whose writer announced another type name for the topic
//! (`wrong_type`; RustDDS matches by topic name, so such samples can arrive), samples in a
//! representation other than classic CDR (`read_errors`), writers with a wrong type seen by
//! discovery (`wrong_type_writers`; a peer that checks type names, like Cyclone DDS, sends
//! them nothing), and failed publishes.

use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

use ros2_client::dds::rustdds::no_key::{DataWriter, SimpleDataReader};
use ros2_client::dds::rustdds::{
    DomainParticipantStatusEvent, DomainParticipantStatusListener, QosPolicies, StatusEvented, GUID,
};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
};

use cotrate_core::live::{Reliability, TopicQos};

use super::plan::{dds_type_name, split_type, LiveTopic};
use super::raw_cdr::{RawCdr, RawCdrAdapter};
use crate::ros2_msgs::{MsgDef, Ros2Message};
use crate::AdapterError;

/// Per-topic counts of one run (index = the topic's position in the list given to `open`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Samples taken from DDS, before any check.
    pub received: Vec<u64>,
    /// Samples dropped because their writer has another type name.
    pub wrong_type: Vec<u64>,
    /// Samples DDS could not hand over (not classic CDR); also counted in `received`.
    pub read_errors: Vec<u64>,
    /// Writers discovered on the topic with another type name.
    pub wrong_type_writers: Vec<u64>,
    /// Writers discovered with the right type (a restarted publisher counts again).
    pub writers_seen: Vec<u64>,
    /// Writers lost (disconnected or gone).
    pub writers_lost: u64,
    /// Messages written per output topic.
    pub published: Vec<u64>,
    pub publish_failed: u64,
}

/// One received sample: input topic index, CDR payload with its encapsulation header, and
/// the receive time (ns since the Unix epoch; the fallback stamp of header-less messages).
#[derive(Debug)]
pub struct LiveMessage<'a> {
    pub topic: usize,
    pub payload: &'a [u8],
    pub receive_ns: u64,
}

/// The node, its readers and writers.
pub struct LiveNode {
    // Dropping the context leaves the domain; the readers and writers hold it too.
    _context: Context,
    _node: Node,
    readers: Vec<SimpleDataReader<RawCdr, RawCdrAdapter>>,
    writers: Vec<DataWriter<RawCdr, RawCdrAdapter>>,
    status: DomainParticipantStatusListener,
    /// DDS topic name and type name of each input.
    inputs: Vec<(String, String)>,
    /// Remote writers on input topics: writer -> (input, type name matches).
    remote_writers: BTreeMap<GUID, (usize, bool)>,
    stats: LiveStats,
    buf: Vec<u8>,
}

fn create_err(what: &'static str, topic: &str, e: impl std::fmt::Display) -> AdapterError {
    AdapterError::LiveCreate {
        what,
        topic: topic.to_string(),
        reason: e.to_string(),
    }
}

fn qos_profile(q: TopicQos) -> QosProfile {
    let p = QosProfile::subscription_default().history(ros2_client::qos::History::KeepLast {
        depth: q.depth.max(1),
    });
    match q.reliability {
        Reliability::BestEffort => p.reliability_best_effort(),
        Reliability::Reliable => p.reliability_reliable(ros2_client::qos::WhenFull::DEFAULT),
    }
}

fn topic_of(
    node: &Node,
    topic: &str,
    def: &MsgDef,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, AdapterError> {
    let name = Name::parse(topic).map_err(|e| create_err("topic name", topic, format!("{e:?}")))?;
    let (pkg, ty) = split_type(def);
    node.create_topic(&name, MessageTypeName::new(pkg, ty), qos)
        .map_err(|e| create_err("topic", topic, e))
}

impl LiveNode {
    /// Join `domain_id` as node `/cotrate`, subscribe to `inputs` with their QoS, and
    /// create a writer (reliable, keep-last 10: ROS 2's publisher default) per output.
    pub fn open(
        domain_id: u16,
        inputs: &[LiveTopic],
        outputs: &[(&str, &'static MsgDef)],
    ) -> Result<LiveNode, AdapterError> {
        let context =
            Context::with_options(ContextOptions::new().domain_id(domain_id)).map_err(|e| {
                AdapterError::LiveDomain {
                    domain_id,
                    reason: e.to_string(),
                }
            })?;
        let node_name = NodeName::new("/", "cotrate")
            .map_err(|e| create_err("node", "/cotrate", format!("{e:?}")))?;
        let node = context
            .new_node(
                node_name,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| create_err("node", "/cotrate", format!("{e:?}")))?;
        let dp = context.domain_participant();
        let status = dp.status_listener();
        let subscriber = dp
            .create_subscriber(&QosPolicies::qos_none())
            .map_err(|e| create_err("subscriber", "", e))?;
        let publisher = dp
            .create_publisher(&QosPolicies::qos_none())
            .map_err(|e| create_err("publisher", "", e))?;
        let mut readers = Vec::with_capacity(inputs.len());
        for t in inputs {
            let qos = qos_profile(t.qos);
            let topic = topic_of(&node, &t.topic, t.def, &qos)?;
            let r = subscriber
                .create_simple_datareader_no_key::<RawCdr, RawCdrAdapter>(
                    &topic,
                    Some(QosPolicies::from(&qos)),
                )
                .map_err(|e| create_err("reader", &t.topic, e))?;
            readers.push(r);
        }
        let mut writers = Vec::with_capacity(outputs.len());
        for (name, def) in outputs {
            let qos = QosProfile::publisher_default()
                .history(ros2_client::qos::History::KeepLast { depth: 10 });
            let topic = topic_of(&node, name, def, &qos)?;
            let w = publisher
                .create_datawriter_no_key::<RawCdr, RawCdrAdapter>(
                    &topic,
                    Some(QosPolicies::from(&qos)),
                )
                .map_err(|e| create_err("writer", name, e))?;
            writers.push(w);
        }
        let n = inputs.len();
        Ok(LiveNode {
            inputs: inputs
                .iter()
                .map(|t| (format!("rt{}", t.topic), dds_type_name(t.def)))
                .collect(),
            _context: context,
            _node: node,
            readers,
            writers,
            status,
            remote_writers: BTreeMap::new(),
            stats: LiveStats {
                received: vec![0; n],
                wrong_type: vec![0; n],
                read_errors: vec![0; n],
                wrong_type_writers: vec![0; n],
                writers_seen: vec![0; n],
                published: vec![0; outputs.len()],
                ..LiveStats::default()
            },
            buf: Vec::new(),
        })
    }

    pub fn stats(&self) -> &LiveStats {
        &self.stats
    }

    /// Discovery news: writers appearing on input topics (with which type), writers lost.
    fn discovery(&mut self) {
        while let Some(ev) = self.status.try_recv_status() {
            match ev {
                DomainParticipantStatusEvent::WriterDetected { writer } => {
                    let Some(i) = self
                        .inputs
                        .iter()
                        .position(|(t, _)| *t == writer.topic_name)
                    else {
                        continue;
                    };
                    if self.remote_writers.contains_key(&writer.guid) {
                        continue;
                    }
                    let ok = writer.type_name == self.inputs[i].1;
                    if ok {
                        self.stats.writers_seen[i] += 1;
                    } else {
                        self.stats.wrong_type_writers[i] += 1;
                    }
                    self.remote_writers.insert(writer.guid, (i, ok));
                }
                DomainParticipantStatusEvent::WriterLost { guid, .. } => {
                    let known = self.remote_writers.remove(&guid).is_some();
                    self.stats.writers_lost += u64::from(known);
                }
                _ => {}
            }
        }
    }

    /// Hand every sample received so far to `f`, topic by topic, each topic's in arrival
    /// order. Returns how many were handed over.
    pub fn poll(&mut self, f: &mut dyn FnMut(LiveMessage<'_>)) -> usize {
        self.discovery();
        let mut n = 0;
        for i in 0..self.readers.len() {
            let r = &self.readers[i];
            r.drain_read_notifications();
            loop {
                let sample = match r.try_take_one() {
                    Ok(Some(s)) => s,
                    Ok(None) => break,
                    // Counted as received and lost; the reader is tried again next poll
                    // (a failing reader must not spin this loop).
                    Err(_) => {
                        self.stats.received[i] += 1;
                        self.stats.read_errors[i] += 1;
                        break;
                    }
                };
                self.stats.received[i] += 1;
                if self.remote_writers.get(&sample.writer_guid) == Some(&(i, false)) {
                    self.stats.wrong_type[i] += 1;
                    continue;
                }
                let receive_ns = SystemTime::now()
                    .duration_since(UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos() as u64);
                n += 1;
                f(LiveMessage {
                    topic: i,
                    payload: &sample.sample.0,
                    receive_ns,
                });
            }
        }
        n
    }

    /// Publish `msg` on output `output` (CDR through the MCAP writer's encoder). A failed
    /// write is counted and returns `false`.
    pub fn publish<M: Ros2Message>(&mut self, output: usize, msg: &M) -> bool {
        let Some(w) = self.writers.get(output) else {
            self.stats.publish_failed += 1;
            return false;
        };
        if msg.encode_into(&mut self.buf).is_err() {
            self.stats.publish_failed += 1;
            return false;
        }
        match w.write(RawCdr(self.buf.clone()), None) {
            Ok(()) => {
                self.stats.published[output] += 1;
                true
            }
            Err(_) => {
                self.stats.publish_failed += 1;
                false
            }
        }
    }
}
