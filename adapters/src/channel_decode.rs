//! The one decoder of profile channels, shared by the MCAP reader ([`crate::mcap_reader`]) and
//! the live ROS 2 adapter ([`crate::live`]): a CDR payload of a channel topic becomes the
//! `(channel index, value)` pairs of the profile channels it carries and its sample time.
//!
//! [`channel_topics`] groups the profile's channels by topic and settles the message type
//! each topic's field paths fit ([`FieldGetter::infer_type`]); [`TopicDecoder`] is one
//! topic's decoding plan for the type its messages actually have. A payload that does not
//! decode, lacks a field or holds NaN/inf is a [`DropReason`], never a panic.
//!
//! ```
//! use cotrate_adapters::channel_decode::channel_topics;
//! use cotrate_adapters::profile::load_profile;
//! use cotrate_adapters::ros2_msgs::{Imu, Ros2Message};
//! let profile = load_profile("jackal").unwrap();
//! let imu = &channel_topics(&profile).unwrap()[0];
//! let mut out = Vec::new();
//! let stamp = imu.decoder.decode(&Imu::default().encode().unwrap(), 7, &mut out).unwrap();
//! assert_eq!((stamp, out.len()), (7, 6)); // a zero header stamp falls back to the given time
//! ```

use cotrate_core::profile::Profile;
use cotrate_core::CoreError;

use crate::field_path::FieldGetter;
use crate::mcap_scan::DropReason;
use crate::ros2_msgs::{MsgType, Ros2Msg};
use crate::AdapterError;

/// A topic the profile reads channels from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelTopic {
    pub topic: String,
    /// The first supported type every field path of the topic fits.
    pub expected: MsgType,
    /// `(profile channel index, field path)`, in profile order.
    pub fields: Vec<(u16, String)>,
    /// The decoding plan for messages of the `expected` type.
    pub decoder: TopicDecoder,
}

/// The profile's channel topics in order of first use. Errors: more than 65535 channels, or
/// a topic whose field paths fit no supported message type.
pub fn channel_topics(profile: &Profile) -> Result<Vec<ChannelTopic>, AdapterError> {
    if profile.s() > usize::from(u16::MAX) {
        return Err(AdapterError::ProfileInvalid {
            origin: profile.name.clone(),
            source: CoreError::Shape {
                what: "channels of an MCAP profile",
                expected: 65535,
                got: profile.s(),
            },
        });
    }
    let mut topics: Vec<(String, Vec<(u16, String)>)> = Vec::new();
    for (i, c) in profile.channels.iter().enumerate() {
        let field = (i as u16, c.field.clone());
        match topics.iter_mut().find(|(t, _)| *t == c.topic) {
            Some((_, fields)) => fields.push(field),
            None => topics.push((c.topic.clone(), vec![field])),
        }
    }
    topics
        .into_iter()
        .map(|(topic, fields)| {
            let plan = FieldGetter::infer_type(fields.iter().map(|(_, f)| f.as_str()))
                .and_then(|ty| Some((ty, TopicDecoder::resolve(ty, &fields)?)));
            let Some((expected, decoder)) = plan else {
                return Err(bad_field_path(profile, &topic, &fields));
            };
            Ok(ChannelTopic {
                topic,
                expected,
                fields,
                decoder,
            })
        })
        .collect()
}

/// The error naming the first field of `topic` that fits no supported type.
fn bad_field_path(profile: &Profile, topic: &str, fields: &[(u16, String)]) -> AdapterError {
    let bad = fields
        .iter()
        .find(|(_, f)| {
            MsgType::ALL
                .iter()
                .all(|&ty| FieldGetter::resolve(ty, f).is_none())
        })
        .or(fields.first());
    let (i, field) = bad.cloned().unwrap_or_default();
    AdapterError::BadFieldPath {
        channel: profile
            .channels
            .get(usize::from(i))
            .map(|c| c.name.clone())
            .unwrap_or_default(),
        topic: topic.to_string(),
        field,
    }
}

/// How to decode one channel topic's messages of one type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicDecoder {
    ty: MsgType,
    getters: Vec<(u16, FieldGetter)>,
}

impl TopicDecoder {
    /// The plan for messages of type `ty`; `None` if a field path does not fit `ty`.
    pub fn resolve(ty: MsgType, fields: &[(u16, String)]) -> Option<TopicDecoder> {
        let getters = fields
            .iter()
            .map(|(i, f)| FieldGetter::resolve(ty, f).map(|g| (*i, g)))
            .collect::<Option<Vec<_>>>()?;
        Some(TopicDecoder { ty, getters })
    }

    pub fn msg_type(&self) -> MsgType {
        self.ty
    }

    /// Decode `payload` into `out` (cleared first) and return the sample time in ns: the
    /// header stamp when the message has a non-zero one, else `fallback_ns` (the log or
    /// receive time). On a drop `out` holds nothing meaningful.
    pub fn decode(
        &self,
        payload: &[u8],
        fallback_ns: u64,
        out: &mut Vec<(u16, f32)>,
    ) -> Result<u64, DropReason> {
        out.clear();
        let msg = Ros2Msg::decode(self.ty, payload).map_err(|_| DropReason::Decode)?;
        let mut reason = None;
        for (i, g) in &self.getters {
            match g.get(&msg) {
                None => reason = reason.or(Some(DropReason::FieldMissing)),
                Some(v) => {
                    let v = v as f32;
                    if !v.is_finite() {
                        reason = reason.or(Some(DropReason::NonFinite));
                    }
                    out.push((*i, v));
                }
            }
        }
        match reason {
            Some(r) => Err(r),
            None => Ok(msg
                .header_stamp_ns()
                .filter(|&s| s > 0)
                .unwrap_or(fallback_ns)),
        }
    }
}
