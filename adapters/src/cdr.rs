//! ROS 2 CDR (de)serialisation through the `cdr` crate, hardened for untrusted payloads.
//!
//! A ROS 2 CDR payload is a 4-byte encapsulation header (`00 01 00 00` = CDR little endian,
//! `00 00` = big endian) followed by the message in classic CDR: primitives aligned to their
//! size (relative to the end of the header), strings as `u32` length (including the NUL) +
//! bytes + NUL, sequences as `u32` count + elements, fixed arrays as bare elements.
//!
//! The `cdr` crate allocates a string's wire length *before* checking it against the input,
//! and serde's derive stops at arrays of 32. So message structs route their fields through the
//! `serde(with = ...)` modules here:
//! - [`bounded_string`]: a string read element by element (each byte checked against the
//!   remaining input), at most [`MAX_STRING_BYTES`], invalid UTF-8 replaced rather than fatal;
//! - [`bounded_seq`], [`bounded_string_seq`]: sequences of at most [`MAX_SEQ_LEN`] elements,
//!   preallocating at most 64;
//! - [`fixed_array`]: `[f64; N]` for any N (covariances of 9 and 36);
//! - [`bulk_bytes`], [`bulk_seq`]: the payload arrays of images, point clouds and grids, at
//!   most [`MAX_BULK_LEN`] elements, bytes written in one call.
//!
//! [`decode`] also bounds the whole read by the payload length (`cdr::Bounded`), so no wire
//! length can make it read or allocate past the payload.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{DeserializeOwned, Deserializer, Error as _, SeqAccess, Visitor};
use serde::ser::{SerializeTuple, Serializer};
use serde::{Deserialize, Serialize};

use crate::AdapterError;

/// Longest string accepted from the wire, bytes (frame ids and joint names are short).
pub const MAX_STRING_BYTES: usize = 1 << 16;
/// Longest sequence accepted from the wire, elements (joints of a robot, not point clouds).
pub const MAX_SEQ_LEN: usize = 1 << 16;
/// Longest bulk array (image, point cloud, grid data) accepted from the wire, elements.
pub const MAX_BULK_LEN: usize = 1 << 28;
/// Elements preallocated for a sequence before its elements are actually read.
const PREALLOC: usize = 64;

/// Decode a CDR payload (with its encapsulation header) into `T`; `msg_type` names it in errors.
pub fn decode<T: DeserializeOwned>(
    payload: &[u8],
    msg_type: &'static str,
) -> Result<T, AdapterError> {
    cdr::deserialize_from::<_, T, _>(payload, cdr::Bounded(payload.len() as u64)).map_err(
        |source| AdapterError::CdrDecode {
            msg_type,
            len: payload.len(),
            source,
        },
    )
}

/// Encode `value` as a little-endian CDR payload with its encapsulation header.
pub fn encode<T: Serialize>(value: &T, msg_type: &'static str) -> Result<Vec<u8>, AdapterError> {
    cdr::serialize::<_, _, cdr::CdrLe>(value, cdr::Infinite)
        .map_err(|source| AdapterError::CdrEncode { msg_type, source })
}

/// [`encode`] into a reused buffer (cleared first): no allocation once it has grown.
pub fn encode_into<T: Serialize>(
    value: &T,
    msg_type: &'static str,
    buf: &mut Vec<u8>,
) -> Result<(), AdapterError> {
    buf.clear();
    cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut *buf, value, cdr::Infinite)
        .map_err(|source| AdapterError::CdrEncode { msg_type, source })
}

/// A CDR string, bounded and read byte by byte.
pub mod bounded_string {
    use super::*;

    pub fn serialize<S: Serializer>(s: &str, ser: S) -> Result<S::Ok, S::Error> {
        ser.serialize_str(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<String, D::Error> {
        de.deserialize_seq(StringVisitor)
    }

    pub(super) struct StringVisitor;

    impl<'de> Visitor<'de> for StringVisitor {
        type Value = String;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "a CDR string of at most {MAX_STRING_BYTES} bytes")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<String, A::Error> {
            let len = seq.size_hint().unwrap_or(0);
            if len > MAX_STRING_BYTES {
                return Err(A::Error::custom(format!(
                    "string length {len} exceeds {MAX_STRING_BYTES}"
                )));
            }
            let mut bytes = Vec::with_capacity(len.min(PREALLOC));
            while let Some(b) = seq.next_element::<u8>()? {
                bytes.push(b);
            }
            if bytes.last() == Some(&0) {
                bytes.pop();
            }
            Ok(String::from_utf8(bytes)
                .unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned()))
        }
    }
}

/// A CDR sequence of plain elements, bounded.
pub mod bounded_seq {
    use super::*;

    pub fn serialize<S: Serializer, T: Serialize>(v: &[T], ser: S) -> Result<S::Ok, S::Error> {
        ser.collect_seq(v)
    }

    pub fn deserialize<'de, D, T>(de: D) -> Result<Vec<T>, D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de>,
    {
        de.deserialize_seq(SeqVisitor(MAX_SEQ_LEN, PhantomData))
    }

    /// Reads a sequence of at most `.0` elements.
    pub(super) struct SeqVisitor<T>(pub(super) usize, pub(super) PhantomData<T>);

    impl<'de, T: Deserialize<'de>> Visitor<'de> for SeqVisitor<T> {
        type Value = Vec<T>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "a CDR sequence of at most {} elements", self.0)
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
            let len = check_len::<A::Error>(seq.size_hint(), self.0)?;
            let mut out = Vec::with_capacity(len.min(PREALLOC));
            while let Some(x) = seq.next_element::<T>()? {
                out.push(x);
            }
            Ok(out)
        }
    }
}

/// A bulk CDR sequence of plain elements (`float32[] solid` of a grid), at most
/// [`MAX_BULK_LEN`].
pub mod bulk_seq {
    use super::bounded_seq::SeqVisitor;
    use super::*;

    pub use super::bounded_seq::serialize;

    pub fn deserialize<'de, D, T>(de: D) -> Result<Vec<T>, D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de>,
    {
        de.deserialize_seq(SeqVisitor(MAX_BULK_LEN, PhantomData))
    }
}

/// A bulk `uint8[]` (image, point cloud, grid data): written in one call, read bounded by
/// [`MAX_BULK_LEN`] and by the payload.
pub mod bulk_bytes {
    use super::bounded_seq::SeqVisitor;
    use super::*;

    pub fn serialize<S: Serializer>(v: &[u8], ser: S) -> Result<S::Ok, S::Error> {
        ser.serialize_bytes(v)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Vec<u8>, D::Error> {
        de.deserialize_seq(SeqVisitor(MAX_BULK_LEN, PhantomData))
    }
}

/// A CDR sequence of strings, bounded in count and in each string's length.
pub mod bounded_string_seq {
    use super::*;

    /// One string element routed through [`bounded_string`].
    struct Elem(String);

    impl<'de> Deserialize<'de> for Elem {
        fn deserialize<D: Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
            de.deserialize_seq(bounded_string::StringVisitor).map(Elem)
        }
    }

    pub fn serialize<S: Serializer>(v: &[String], ser: S) -> Result<S::Ok, S::Error> {
        ser.collect_seq(v)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(de: D) -> Result<Vec<String>, D::Error> {
        de.deserialize_seq(StringSeqVisitor)
    }

    struct StringSeqVisitor;

    impl<'de> Visitor<'de> for StringSeqVisitor {
        type Value = Vec<String>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "a CDR sequence of at most {MAX_SEQ_LEN} strings")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<String>, A::Error> {
            let len = check_len::<A::Error>(seq.size_hint(), MAX_SEQ_LEN)?;
            let mut out = Vec::with_capacity(len.min(PREALLOC));
            while let Some(Elem(s)) = seq.next_element::<Elem>()? {
                out.push(s);
            }
            Ok(out)
        }
    }
}

/// A fixed-size `[f64; N]` array (CDR: N bare elements, no length), for any N.
pub mod fixed_array {
    use super::*;

    pub fn serialize<S: Serializer, const N: usize>(
        a: &[f64; N],
        ser: S,
    ) -> Result<S::Ok, S::Error> {
        let mut t = ser.serialize_tuple(N)?;
        for x in a {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        de: D,
    ) -> Result<[f64; N], D::Error> {
        de.deserialize_tuple(N, ArrayVisitor::<N>)
    }

    struct ArrayVisitor<const N: usize>;

    impl<'de, const N: usize> Visitor<'de> for ArrayVisitor<N> {
        type Value = [f64; N];
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            write!(f, "an array of {N} float64")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
            let mut out = [0.0; N];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(i, &self))?;
            }
            Ok(out)
        }
    }
}

fn check_len<E: serde::de::Error>(hint: Option<usize>, limit: usize) -> Result<usize, E> {
    let len = hint.unwrap_or(0);
    if len > limit {
        return Err(E::custom(format!("sequence length {len} exceeds {limit}")));
    }
    Ok(len)
}
