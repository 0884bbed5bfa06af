//! The damage-tolerant MCAP record walk under [`crate::mcap_reader::McapLog`].
//!
//! The walk is linear (MCAP spec, "Data section"): magic, then records framed as
//! `opcode u8, length u64, body`. Chunks are decompressed (zstd, lz4, none) and their CRC is
//! checked before any message in them is delivered. If the footer and summary are intact
//! (summary CRC checked), their schemas and channels are delivered first and their chunk
//! indexes give resume points, so one broken record in the middle costs one chunk, not the
//! rest of the file. Without a footer (a truncated file) the walk reads every intact record up
//! to the cut.
//!
//! Nothing here panics or trusts a length: every read is bounded by the file, every
//! allocation by the file and by [`MAX_CHUNK_BYTES`]. What is lost is reported to the sink as
//! counted drops and returned as [`Damage`] notes.

use std::borrow::Cow;
use std::fmt;
use std::io::{Read, Seek, SeekFrom};

use mcap::records::op;

use crate::mcap_records as rec;
use crate::AdapterError;

/// Largest chunk (compressed or not) the reader will hold in memory, bytes.
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;
/// Largest single non-chunk record the reader will hold in memory, bytes.
pub const MAX_RECORD_BYTES: u64 = 256 << 20;
/// Record framing: opcode (1) + length (8).
const FRAME: u64 = 9;
/// Footer record (framing + 20-byte body) + end magic.
const FOOTER_TAIL: u64 = FRAME + 20 + 8;

/// Where and how a file is damaged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset of the damaged record in the file.
    pub offset: u64,
    pub kind: DamageKind,
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at byte {}", self.kind, self.offset)
    }
}

/// The kinds of damage the walk recognises.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DamageKind {
    /// A record (or its framing) runs past the end of the file: the file was cut.
    Truncated {
        opcode: u8,
        needed: u64,
        available: u64,
    },
    /// A record body does not parse.
    BadRecord { opcode: u8, what: &'static str },
    /// A chunk's records do not match its CRC.
    BadChunkCrc { saved: u32, calculated: u32 },
    /// A chunk does not decompress.
    ChunkDecompress { compression: String, reason: String },
    /// A chunk decompressed to another size than its header says.
    ChunkSize { declared: u64, got: u64 },
    /// A chunk or record is larger than the reader holds in memory.
    TooLarge { opcode: u8, len: u64, limit: u64 },
    /// A chunk uses a compression this reader does not know.
    UnsupportedCompression { compression: String },
    /// The summary section does not match its CRC (it is ignored, the data is read linearly).
    BadSummaryCrc { saved: u32, calculated: u32 },
    /// The file ends cleanly between records but without a footer: it was cut there.
    MissingFooter,
    /// The operating system failed a read.
    Io { reason: String },
}

impl fmt::Display for DamageKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DamageKind::Truncated { opcode, needed, available } => write!(
                f,
                "truncated record (opcode {opcode:#04x}): needs {needed} bytes, {available} left"
            ),
            DamageKind::BadRecord { opcode, what } => {
                write!(f, "corrupt record (opcode {opcode:#04x}): bad {what}")
            }
            DamageKind::BadChunkCrc { saved, calculated } => {
                write!(f, "chunk CRC mismatch (saved {saved:08x}, calculated {calculated:08x})")
            }
            DamageKind::ChunkDecompress { compression, reason } => {
                write!(f, "{compression} chunk does not decompress: {reason}")
            }
            DamageKind::ChunkSize { declared, got } => {
                write!(f, "chunk decompressed to {got} bytes, header says {declared}")
            }
            DamageKind::TooLarge { opcode, len, limit } => {
                write!(f, "record (opcode {opcode:#04x}) of {len} bytes exceeds limit {limit}")
            }
            DamageKind::UnsupportedCompression { compression } => {
                write!(f, "unsupported chunk compression `{compression}`")
            }
            DamageKind::BadSummaryCrc { saved, calculated } => write!(
                f,
                "summary CRC mismatch (saved {saved:08x}, calculated {calculated:08x}), summary ignored"
            ),
            DamageKind::MissingFooter => write!(f, "file ends without a footer (cut between records)"),
            DamageKind::Io { reason } => write!(f, "read failed: {reason}"),
        }
    }
}

/// Why a message on a profile topic was not delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum DropReason {
    /// The CDR payload is not a valid message of the channel's type.
    Decode,
    /// A profile field is NaN or infinite (after conversion to f32).
    NonFinite,
    /// The message lacks a profile field (short JointState array, unknown joint name).
    FieldMissing,
    /// The message was in a chunk that failed its CRC or did not decompress.
    DamagedChunk,
    /// The message (or the chunk holding it) was cut off by the end of the file.
    Truncated,
    /// The message record itself is corrupt, or its channel's schema is unknown.
    BadRecord,
}

impl DropReason {
    /// Short snake_case name for JSON and logs.
    pub fn as_str(self) -> &'static str {
        match self {
            DropReason::Decode => "decode",
            DropReason::NonFinite => "non_finite",
            DropReason::FieldMissing => "field_missing",
            DropReason::DamagedChunk => "damaged_chunk",
            DropReason::Truncated => "truncated",
            DropReason::BadRecord => "bad_record",
        }
    }
}

/// Receives what the walk finds. Errors returned by the sink end the walk (e.g. wrong schema).
pub(crate) trait RecordSink {
    /// Whether messages of this channel are worth reading.
    fn wants(&self, channel_id: u16) -> bool;
    fn schema(&mut self, s: rec::SchemaRec);
    fn channel(&mut self, c: rec::ChannelRec) -> Result<(), AdapterError>;
    fn message(
        &mut self,
        channel_id: u16,
        log_time: u64,
        payload: &[u8],
    ) -> Result<(), AdapterError>;
    /// `count` messages lost; `channel_id` if known (then only profile topics count).
    fn lost(&mut self, channel_id: Option<u16>, count: u64, reason: DropReason);
}

/// Walk the MCAP bytes of `src` (`len` bytes long). `Err` only for "not MCAP" and sink errors.
pub(crate) fn walk<R: Read + Seek>(
    src: R,
    len: u64,
    path: &std::path::Path,
    sink: &mut dyn RecordSink,
) -> Result<Vec<Damage>, AdapterError> {
    let mut w = Walker {
        src,
        pos: 0,
        len,
        damage: Vec::new(),
    };
    match w.read_at(0, 8) {
        Ok(m) if m.as_slice() == mcap::MAGIC => {}
        _ => {
            return Err(AdapterError::NotMcap {
                path: path.to_path_buf(),
            })
        }
    }
    let summary = w.summary(sink)?;
    let (data_end, resume) = match &summary {
        Some((start, chunks)) => (*start, chunks.clone()),
        None => (len, Vec::new()),
    };
    w.data(8, data_end, &resume, sink)?;
    Ok(w.damage)
}

struct Walker<R> {
    src: R,
    pos: u64,
    len: u64,
    damage: Vec<Damage>,
}

/// A chunk that was dropped whole, waiting for its message indexes to count its messages.
struct BadChunk {
    counted: bool,
}

impl<R: Read + Seek> Walker<R> {
    fn read_at(&mut self, offset: u64, n: u64) -> std::io::Result<Vec<u8>> {
        if offset != self.pos {
            self.src.seek(SeekFrom::Start(offset))?;
        }
        let n = usize::try_from(n).map_err(|_| std::io::ErrorKind::OutOfMemory)?;
        let mut buf = vec![0u8; n];
        self.src.read_exact(&mut buf)?;
        self.pos = offset + n as u64;
        Ok(buf)
    }

    fn note(&mut self, offset: u64, kind: DamageKind) {
        self.damage.push(Damage { offset, kind });
    }

    /// Footer + summary: delivers summary schemas/channels, returns the summary start and the
    /// chunk start offsets. `None` if there is no usable footer or summary.
    fn summary(
        &mut self,
        sink: &mut dyn RecordSink,
    ) -> Result<Option<(u64, Vec<u64>)>, AdapterError> {
        if self.len < 8 + FOOTER_TAIL {
            return Ok(None);
        }
        let footer_at = self.len - FOOTER_TAIL;
        let Ok(tail) = self.read_at(footer_at, FOOTER_TAIL) else {
            return Ok(None);
        };
        if tail[0] != op::FOOTER || tail[1..9] != 20u64.to_le_bytes() || &tail[29..] != mcap::MAGIC
        {
            return Ok(None);
        }
        let Ok((start, crc)) = rec::footer(&tail[9..29]) else {
            return Ok(None);
        };
        if start < 8 || start > footer_at || footer_at - start > MAX_RECORD_BYTES {
            return Ok(None);
        }
        let crc_end = footer_at + FRAME + 16;
        let Ok(section) = self.read_at(start, crc_end - start) else {
            return Ok(None);
        };
        if crc != 0 {
            let calculated = crc32fast::hash(&section);
            if calculated != crc {
                self.note(
                    start,
                    DamageKind::BadSummaryCrc {
                        saved: crc,
                        calculated,
                    },
                );
                return Ok(None);
            }
        }
        let records = &section[..(footer_at - start) as usize];
        let mut chunks = Vec::new();
        let mut at = 0usize;
        while let Some((opcode, body, next)) = frame(records, at) {
            match opcode {
                op::SCHEMA => {
                    if let Ok(s) = rec::schema(body) {
                        sink.schema(s);
                    }
                }
                op::CHANNEL => {
                    if let Ok(c) = rec::channel(body) {
                        sink.channel(c)?;
                    }
                }
                op::CHUNK_INDEX => {
                    if let Ok(o) = rec::chunk_index_start(body) {
                        chunks.push(o);
                    }
                }
                _ => {}
            }
            at = next;
        }
        chunks.sort_unstable();
        Ok(Some((start, chunks)))
    }

    /// The data section from `from` to `end`.
    fn data(
        &mut self,
        from: u64,
        end: u64,
        resume: &[u64],
        sink: &mut dyn RecordSink,
    ) -> Result<(), AdapterError> {
        let mut pos = from;
        let mut bad_chunk: Option<BadChunk> = None;
        let mut ended = false;
        while pos < end {
            let left = end - pos;
            ended = true;
            let head = if left >= FRAME {
                self.read_at(pos, FRAME)
            } else {
                self.read_at(pos, left)
            };
            let head = match head {
                Ok(h) => h,
                Err(e) => {
                    self.note(
                        pos,
                        DamageKind::Io {
                            reason: e.to_string(),
                        },
                    );
                    break;
                }
            };
            let opcode = head[0];
            if left < FRAME {
                self.note(
                    pos,
                    DamageKind::Truncated {
                        opcode,
                        needed: FRAME,
                        available: left,
                    },
                );
                break;
            }
            let mut len_bytes = [0u8; 8];
            len_bytes.copy_from_slice(&head[1..9]);
            let rlen = u64::from_le_bytes(len_bytes);
            if opcode != op::MESSAGE_INDEX {
                flush_bad_chunk(&mut bad_chunk, sink);
            }
            if rlen > left - FRAME {
                self.note(
                    pos,
                    DamageKind::Truncated {
                        opcode,
                        needed: rlen,
                        available: left - FRAME,
                    },
                );
                if opcode == op::CHUNK || opcode == op::MESSAGE {
                    sink.lost(None, 1, DropReason::Truncated);
                }
                match resume.iter().find(|&&o| o > pos && o < end) {
                    Some(&next) => {
                        pos = next;
                        continue;
                    }
                    None => break,
                }
            }
            let body_at = pos + FRAME;
            let next = body_at + rlen;
            ended = false;
            match opcode {
                op::FOOTER => {
                    ended = true;
                    break;
                }
                op::SCHEMA | op::CHANNEL | op::MESSAGE | op::CHUNK | op::MESSAGE_INDEX => {
                    let wanted = opcode != op::MESSAGE_INDEX || bad_chunk.is_some();
                    if wanted {
                        self.record(pos, opcode, body_at, rlen, &mut bad_chunk, sink)?;
                    }
                }
                _ => {}
            }
            pos = next;
        }
        flush_bad_chunk(&mut bad_chunk, sink);
        if !ended && end == self.len {
            self.note(pos, DamageKind::MissingFooter);
        }
        Ok(())
    }

    /// One record the reader cares about.
    fn record(
        &mut self,
        pos: u64,
        opcode: u8,
        body_at: u64,
        rlen: u64,
        bad_chunk: &mut Option<BadChunk>,
        sink: &mut dyn RecordSink,
    ) -> Result<(), AdapterError> {
        let limit = if opcode == op::CHUNK {
            MAX_CHUNK_BYTES
        } else {
            MAX_RECORD_BYTES
        };
        if opcode == op::MESSAGE {
            // Read the header first: most messages of a big log are on other topics.
            let Ok(head) = self.read_at(body_at, rlen.min(rec::MESSAGE_HEADER_LEN as u64)) else {
                self.note(
                    pos,
                    DamageKind::Io {
                        reason: "message header".into(),
                    },
                );
                return Ok(());
            };
            let Ok((channel_id, _)) = rec::message_header(&head) else {
                self.note(
                    pos,
                    DamageKind::BadRecord {
                        opcode,
                        what: "message header",
                    },
                );
                sink.lost(None, 1, DropReason::BadRecord);
                return Ok(());
            };
            if !sink.wants(channel_id) {
                return Ok(());
            }
        }
        if rlen > limit {
            self.note(
                pos,
                DamageKind::TooLarge {
                    opcode,
                    len: rlen,
                    limit,
                },
            );
            if opcode == op::CHUNK {
                *bad_chunk = Some(BadChunk { counted: false });
            } else if opcode == op::MESSAGE {
                sink.lost(None, 1, DropReason::BadRecord);
            }
            return Ok(());
        }
        let body = match self.read_at(body_at, rlen) {
            Ok(b) => b,
            Err(e) => {
                self.note(
                    pos,
                    DamageKind::Io {
                        reason: e.to_string(),
                    },
                );
                return Ok(());
            }
        };
        match opcode {
            op::CHUNK => match chunk_records(&body) {
                Ok(records) => {
                    if let Some(what) = deliver_chunk(&records, sink)? {
                        self.note(pos, DamageKind::BadRecord { opcode, what });
                        sink.lost(None, 1, DropReason::DamagedChunk);
                    }
                }
                Err(kind) => {
                    self.note(pos, kind);
                    *bad_chunk = Some(BadChunk { counted: false });
                }
            },
            op::MESSAGE_INDEX => {
                if let (Ok((ch, n)), Some(b)) = (rec::message_index(&body), bad_chunk.as_mut()) {
                    sink.lost(Some(ch), n, DropReason::DamagedChunk);
                    b.counted = true;
                }
            }
            _ => {
                if let Err(e) = deliver(opcode, &body, sink)? {
                    self.note(
                        pos,
                        DamageKind::BadRecord {
                            opcode,
                            what: e.what,
                        },
                    );
                }
            }
        }
        Ok(())
    }
}

/// A dropped chunk without message indexes counts as one lost message.
fn flush_bad_chunk(bad: &mut Option<BadChunk>, sink: &mut dyn RecordSink) {
    if let Some(b) = bad.take() {
        if !b.counted {
            sink.lost(None, 1, DropReason::DamagedChunk);
        }
    }
}

/// The record framed at `at` in `buf`: `(opcode, body, next offset)`, if it fits.
fn frame(buf: &[u8], at: usize) -> Option<(u8, &[u8], usize)> {
    let head = buf.get(at..at.checked_add(FRAME as usize)?)?;
    let mut len_bytes = [0u8; 8];
    len_bytes.copy_from_slice(&head[1..9]);
    let len = usize::try_from(u64::from_le_bytes(len_bytes)).ok()?;
    let body_at = at + FRAME as usize;
    let end = body_at.checked_add(len)?;
    Some((head[0], buf.get(body_at..end)?, end))
}

/// Deliver one schema, channel or message record. `Ok(Err(_))`: the record is corrupt.
fn deliver(
    opcode: u8,
    body: &[u8],
    sink: &mut dyn RecordSink,
) -> Result<Result<(), rec::RecordError>, AdapterError> {
    match opcode {
        op::SCHEMA => match rec::schema(body) {
            Ok(s) => sink.schema(s),
            Err(e) => return Ok(Err(e)),
        },
        op::CHANNEL => match rec::channel(body) {
            Ok(c) => sink.channel(c)?,
            Err(e) => return Ok(Err(e)),
        },
        op::MESSAGE => match rec::message_header(body) {
            Ok((ch, t)) => {
                if sink.wants(ch) {
                    sink.message(ch, t, &body[rec::MESSAGE_HEADER_LEN..])?;
                }
            }
            Err(e) => {
                sink.lost(None, 1, DropReason::BadRecord);
                return Ok(Err(e));
            }
        },
        _ => {}
    }
    Ok(Ok(()))
}

/// The records inside a chunk, decompressed and CRC-checked.
fn chunk_records(body: &[u8]) -> Result<Cow<'_, [u8]>, DamageKind> {
    let c = rec::chunk(body).map_err(|e| DamageKind::BadRecord {
        opcode: op::CHUNK,
        what: e.what,
    })?;
    if c.uncompressed_size > MAX_CHUNK_BYTES {
        return Err(DamageKind::TooLarge {
            opcode: op::CHUNK,
            len: c.uncompressed_size,
            limit: MAX_CHUNK_BYTES,
        });
    }
    let declared = c.uncompressed_size;
    let decompressed: Cow<'_, [u8]> = match c.compression.as_str() {
        "" => Cow::Borrowed(c.records),
        "zstd" => {
            let d = zstd::stream::read::Decoder::with_buffer(c.records)
                .map_err(|e| undecodable("zstd", e))?;
            Cow::Owned(inflate(d, declared, "zstd")?)
        }
        "lz4" => {
            let d = lz4::Decoder::new(c.records).map_err(|e| undecodable("lz4", e))?;
            Cow::Owned(inflate(d, declared, "lz4")?)
        }
        other => {
            return Err(DamageKind::UnsupportedCompression {
                compression: other.to_string(),
            })
        }
    };
    if decompressed.len() as u64 != declared {
        return Err(DamageKind::ChunkSize {
            declared,
            got: decompressed.len() as u64,
        });
    }
    if c.uncompressed_crc != 0 {
        let calculated = crc32fast::hash(&decompressed);
        if calculated != c.uncompressed_crc {
            return Err(DamageKind::BadChunkCrc {
                saved: c.uncompressed_crc,
                calculated,
            });
        }
    }
    Ok(decompressed)
}

fn undecodable(compression: &str, e: std::io::Error) -> DamageKind {
    DamageKind::ChunkDecompress {
        compression: compression.into(),
        reason: e.to_string(),
    }
}

/// Read a decompressor to its end, at most `declared + 1` bytes (one more detects overruns).
fn inflate(mut d: impl Read, declared: u64, compression: &str) -> Result<Vec<u8>, DamageKind> {
    let mut out = Vec::with_capacity(declared.min(1 << 20) as usize);
    (&mut d)
        .take(declared + 1)
        .read_to_end(&mut out)
        .map_err(|e| undecodable(compression, e))?;
    Ok(out)
}

/// Deliver a chunk's records; `Some(what)` if a record inside is corrupt (the rest is skipped).
fn deliver_chunk(
    records: &[u8],
    sink: &mut dyn RecordSink,
) -> Result<Option<&'static str>, AdapterError> {
    let mut at = 0;
    while at < records.len() {
        let Some((opcode, body, next)) = frame(records, at) else {
            return Ok(Some("record framing inside chunk"));
        };
        if let Err(e) = deliver(opcode, body, sink)? {
            return Ok(Some(e.what));
        }
        at = next;
    }
    Ok(None)
}
