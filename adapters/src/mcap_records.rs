//! Bounds-checked parsers for the MCAP record bodies the reader needs (MCAP spec, "Records").
//!
//! Why not `mcap::read::parse_record`: its string fields reserve their wire-declared length
//! before reading (up to 4 GiB from a 4-byte field) and its attachment parser can slice out of
//! range, which a fuzzed or damaged file reaches. These parsers only borrow from the record
//! body and fail with a [`RecordError`] when a length points past it. Opcodes and the magic
//! come from the `mcap` crate; the writer side uses `mcap::Writer`.

/// Why a record body did not parse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordError {
    /// Byte offset within the body where the read ran out.
    pub at: usize,
    /// What was being read.
    pub what: &'static str,
}

/// A little-endian cursor over a record body.
struct Body<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Body<'a> {
    fn new(b: &'a [u8]) -> Self {
        Body { b, at: 0 }
    }
    fn bytes(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], RecordError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or(RecordError { at: self.at, what })?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], RecordError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N, what)?);
        Ok(a)
    }
    fn u16(&mut self, what: &'static str) -> Result<u16, RecordError> {
        self.array(what).map(u16::from_le_bytes)
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, RecordError> {
        self.array(what).map(u32::from_le_bytes)
    }
    fn u64(&mut self, what: &'static str) -> Result<u64, RecordError> {
        self.array(what).map(u64::from_le_bytes)
    }
    /// A `u32`-prefixed byte string.
    fn prefixed(&mut self, what: &'static str) -> Result<&'a [u8], RecordError> {
        let n = self.u32(what)? as usize;
        self.bytes(n, what)
    }
    /// A `u32`-prefixed UTF-8 string (lossy: names are compared, never trusted).
    fn string(&mut self, what: &'static str) -> Result<String, RecordError> {
        Ok(String::from_utf8_lossy(self.prefixed(what)?).into_owned())
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.at..];
        self.at = self.b.len();
        s
    }
}

/// Schema record (op 0x03), without its data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaRec {
    pub id: u16,
    pub name: String,
    pub encoding: String,
}

pub fn schema(body: &[u8]) -> Result<SchemaRec, RecordError> {
    let mut c = Body::new(body);
    let id = c.u16("schema id")?;
    let name = c.string("schema name")?;
    let encoding = c.string("schema encoding")?;
    c.prefixed("schema data")?;
    Ok(SchemaRec { id, name, encoding })
}

/// Channel record (op 0x04), without its metadata.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelRec {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
}

pub fn channel(body: &[u8]) -> Result<ChannelRec, RecordError> {
    let mut c = Body::new(body);
    let id = c.u16("channel id")?;
    let schema_id = c.u16("channel schema id")?;
    let topic = c.string("channel topic")?;
    let message_encoding = c.string("channel message encoding")?;
    Ok(ChannelRec {
        id,
        schema_id,
        topic,
        message_encoding,
    })
}

/// Bytes of a message record before its payload.
pub const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// Message record header (op 0x05): `(channel_id, log_time)`; the payload follows it.
pub fn message_header(body: &[u8]) -> Result<(u16, u64), RecordError> {
    let mut c = Body::new(body);
    let channel_id = c.u16("message channel id")?;
    c.u32("message sequence")?;
    let log_time = c.u64("message log time")?;
    c.u64("message publish time")?;
    Ok((channel_id, log_time))
}

/// Chunk record (op 0x06).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkRec<'a> {
    pub uncompressed_size: u64,
    pub uncompressed_crc: u32,
    pub compression: String,
    pub records: &'a [u8],
}

pub fn chunk(body: &[u8]) -> Result<ChunkRec<'_>, RecordError> {
    let mut c = Body::new(body);
    c.u64("chunk message start time")?;
    c.u64("chunk message end time")?;
    let uncompressed_size = c.u64("chunk uncompressed size")?;
    let uncompressed_crc = c.u32("chunk uncompressed crc")?;
    let compression = c.string("chunk compression")?;
    let n = c.u64("chunk records length")?;
    let n = usize::try_from(n).map_err(|_| RecordError {
        at: c.at,
        what: "chunk records",
    })?;
    let records = c.bytes(n, "chunk records")?;
    Ok(ChunkRec {
        uncompressed_size,
        uncompressed_crc,
        compression,
        records,
    })
}

/// Message index record (op 0x07): `(channel_id, number of entries)`.
pub fn message_index(body: &[u8]) -> Result<(u16, u64), RecordError> {
    let mut c = Body::new(body);
    let channel_id = c.u16("message index channel id")?;
    let entries = c.prefixed("message index entries")?;
    Ok((channel_id, (entries.len() / 16) as u64))
}

/// Chunk index record (op 0x08): the chunk's start offset in the file.
pub fn chunk_index_start(body: &[u8]) -> Result<u64, RecordError> {
    let mut c = Body::new(body);
    c.u64("chunk index message start time")?;
    c.u64("chunk index message end time")?;
    c.u64("chunk index chunk start offset")
}

/// Footer record (op 0x02): `(summary_start, summary_crc)`.
pub fn footer(body: &[u8]) -> Result<(u64, u32), RecordError> {
    let mut c = Body::new(body);
    let summary_start = c.u64("footer summary start")?;
    c.u64("footer summary offset start")?;
    let crc = c.u32("footer summary crc")?;
    c.rest();
    Ok((summary_start, crc))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_past_the_body_fail_without_allocating() {
        // channel id, schema id, then a topic claiming 4 GiB.
        let body = [1, 0, 1, 0, 0xff, 0xff, 0xff, 0xff, b'x'];
        let e = channel(&body).unwrap_err();
        assert_eq!(e.what, "channel topic");
        assert!(chunk(&[0; 10]).is_err());
        assert!(message_header(&[0; 21]).is_err());
        assert_eq!(
            message_header(&[7, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
                .unwrap(),
            (7, 5)
        );
    }
}
