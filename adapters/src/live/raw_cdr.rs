//! RustDDS (de)serializer adapters that move CDR payloads as bytes, untouched, so the live
//! adapter decodes and encodes with the same code as the MCAP reader and writer
//! ([`crate::cdr`], [`crate::ros2_msgs`]).
//!
//! RTPS carries the 2-byte representation identifier of the 4-byte encapsulation header
//! beside the serialized data; MCAP stores the 4 bytes in front of it. [`RawCdr`] is the MCAP
//! form: on receive the header is put back in front (`00 01 00 00` little endian, `00 00 00
//! 00` big endian), on send it is split off again. Only classic CDR (what ROS 2 sends) is
//! accepted; any other representation is a read error the caller counts.

use std::convert::Infallible;

use ros2_client::dds::rustdds::bytes::Bytes;
use ros2_client::dds::rustdds::no_key::{
    Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter,
};
use ros2_client::dds::rustdds::RepresentationIdentifier;

/// One CDR payload with its 4-byte encapsulation header, as an MCAP message holds it.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

/// The adapter type RustDDS readers and writers are parameterised with.
pub struct RawCdrAdapter;

/// The representations a ROS 2 peer sends (classic CDR, either endianness).
const ACCEPTED: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
];

/// Stateless decoder: copies the bytes behind a rebuilt encapsulation header.
#[derive(Debug, Clone, Copy)]
pub struct RawCdrDecoder;

impl<'de> Decode<'de, RawCdr> for RawCdrDecoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawCdr, Infallible> {
        let mut v = Vec::with_capacity(4 + input_bytes.len());
        let little = encoding == RepresentationIdentifier::CDR_LE;
        v.extend_from_slice(&[0, u8::from(little), 0, 0]);
        v.extend_from_slice(input_bytes);
        Ok(RawCdr(v))
    }
}

impl DeserializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = Infallible;
    type Decoded = RawCdr;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ACCEPTED
    }

    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl DefaultDecoder<RawCdr> for RawCdrAdapter {
    type Decoder = RawCdrDecoder;
    const DECODER: RawCdrDecoder = RawCdrDecoder;
}

impl SerializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = Infallible;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    /// The payload behind its header (our encoder writes little endian, see [`crate::cdr`]).
    fn to_bytes(value: &RawCdr) -> Result<Bytes, Infallible> {
        Ok(Bytes::copy_from_slice(value.0.get(4..).unwrap_or(&[])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2_msgs::{Imu, Ros2Message};

    #[test]
    fn a_payload_survives_the_round_trip_through_the_rtps_form() {
        let mut imu = Imu::default();
        imu.angular_velocity.z = 0.25;
        let cdr = RawCdr(imu.encode().unwrap());
        let wire = RawCdrAdapter::to_bytes(&cdr).unwrap();
        let back = RawCdrDecoder
            .decode_bytes(&wire, RawCdrAdapter::output_encoding())
            .unwrap();
        assert_eq!(Imu::decode(&back.0).unwrap(), imu);
    }
}
