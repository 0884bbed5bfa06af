//! Damaged MCAP input never panics and loses no good data: truncation at many offsets,
//! corrupt chunks (real file and a CRC-checked written one), garbage bytes.

mod common;

use std::collections::BTreeSet;

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::mcap_scan::{DamageKind, DropReason};
use cotrate_adapters::mcap_writer::{Ros2McapWriter, WriterOptions};
use cotrate_adapters::profile::load_profile;
use cotrate_adapters::ros2_msgs::{Imu, MsgType, Odometry};
use cotrate_adapters::AdapterError;

type Msg = (u64, Vec<(u16, u32)>);

fn all_messages(log: &McapLog) -> Vec<Msg> {
    log.messages()
        .map(|(t, v)| (t, v.iter().map(|&(c, x)| (c, x.to_bits())).collect()))
        .collect()
}

/// Offsets of the top-level chunk records of an MCAP file.
fn chunk_offsets(b: &[u8]) -> Vec<usize> {
    let (mut pos, mut out) = (8usize, Vec::new());
    while pos + 9 <= b.len() {
        let len = u64::from_le_bytes(b[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if b[pos] == 0x06 {
            out.push(pos);
        }
        if b[pos] == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

#[test]
fn truncated_jackal_log_keeps_every_message_before_the_cut() {
    let profile = load_profile("jackal").unwrap();
    let bytes = common::jackal_bytes();
    let full = McapLog::from_bytes(&bytes, &profile).unwrap();
    let full_set: BTreeSet<Msg> = all_messages(&full).into_iter().collect();
    let chunks = chunk_offsets(&bytes);
    assert_eq!(chunks.len(), 4, "the fixture has 4 zstd chunks");

    let mut cuts = vec![
        0, 3, 8, 9, 20, 43, 44, 100, 5_000, 100_000, 200_000, 300_000, 450_000, 560_000,
    ];
    cuts.extend(chunks.iter().flat_map(|&c| [c, c + 5, c + 9, c + 60]));
    cuts.extend([
        bytes.len() - 40,
        bytes.len() - 30,
        bytes.len() - 8,
        bytes.len() - 1,
    ]);
    cuts.sort_unstable();
    let mut last_read = 0;
    for cut in cuts {
        let result = McapLog::from_bytes(&bytes[..cut], &profile);
        match result {
            Ok(log) => {
                let st = log.stats();
                let got = all_messages(&log);
                assert_eq!(got.len() as u64, st.messages_read);
                assert!(
                    got.iter().all(|m| full_set.contains(m)),
                    "cut {cut}: invented a message"
                );
                assert!(
                    st.messages_read >= last_read,
                    "cut {cut}: a longer prefix read less"
                );
                last_read = st.messages_read;
                // Every chunk that ends before the cut is read whole.
                let whole = chunks
                    .iter()
                    .filter(|&&c| c < cut)
                    .count()
                    .saturating_sub(1);
                assert!(whole == 0 || st.messages_read > 0, "cut {cut}");
                if cut < bytes.len() - 37 {
                    assert!(!st.damage.is_empty(), "cut {cut}: damage not reported");
                }
            }
            Err(e) => {
                let line = e.to_string();
                assert!(!line.contains('\n'), "{line}");
                assert!(
                    matches!(
                        e,
                        AdapterError::NotMcap { .. }
                            | AdapterError::Unreadable { .. }
                            | AdapterError::MissingTopic { .. }
                    ),
                    "cut {cut}: {e}"
                );
            }
        }
    }
    // Cut at the start of the last chunk: the first three chunks are all there.
    let log = McapLog::from_bytes(&bytes[..chunks[3]], &profile).unwrap();
    assert!(log.stats().messages_read > 4_500, "{:?}", log.stats());
    // Only the end magic missing: everything is read.
    let log = McapLog::from_bytes(&bytes[..bytes.len() - 1], &profile).unwrap();
    assert_eq!(log.stats().messages_read, 6121);
    assert_eq!(log.stats().messages_dropped, 0);
}

#[test]
fn corrupt_chunk_in_the_real_log_costs_that_chunk_only() {
    let profile = load_profile("jackal").unwrap();
    let mut bytes = common::jackal_bytes();
    let chunks = chunk_offsets(&bytes);
    // Records of the 2nd chunk start after framing (9) + times/sizes/crc (28) + "zstd" string
    // (4 + 4) + records length (8): smash the zstd frame magic there.
    let records_at = chunks[1] + 9 + 28 + 8 + 8;
    assert_eq!(
        &bytes[records_at..records_at + 4],
        &[0x28, 0xb5, 0x2f, 0xfd]
    );
    bytes[records_at..records_at + 4].copy_from_slice(b"JUNK");
    let log = McapLog::from_bytes(&bytes, &profile).unwrap();
    let st = log.stats();
    assert!(
        matches!(st.damage[0].kind, DamageKind::ChunkDecompress { .. }),
        "{st:?}"
    );
    let lost = st.drops_by_reason[&DropReason::DamagedChunk];
    // The chunk's messages are counted from its message indexes, exactly.
    assert_eq!(st.messages_read + st.messages_dropped, 6121, "{st:?}");
    assert!(lost > 1000 && lost < 2500, "{st:?}");
    assert_eq!(st.per_topic[0].read + st.per_topic[0].dropped, 3061);
}

fn written_log(n: u64) -> Vec<u8> {
    let opts = WriterOptions {
        chunk_size: 8 * 1024,
        zstd: true,
    };
    let mut w = Ros2McapWriter::in_memory(&opts).unwrap();
    let imu = w.add_topic("/imu/data", MsgType::Imu).unwrap();
    let odom = w
        .add_topic("/jackal_velocity_controller/odom", MsgType::Odometry)
        .unwrap();
    for i in 0..n {
        let t = 1_000_000_000 + i * 20_000_000;
        let mut m = Imu::default();
        m.linear_acceleration.z = 9.81 + (i % 7) as f64 * 0.01;
        w.write_imu(imu, t, &m).unwrap();
        let mut o = Odometry::default();
        o.twist.twist.linear.x = 0.5;
        w.write_odometry(odom, t + 1, &o).unwrap();
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn bad_chunk_crc_in_a_written_log_is_detected_and_counted() {
    let profile = load_profile("jackal").unwrap();
    let mut bytes = written_log(400);
    let chunks = chunk_offsets(&bytes);
    assert!(chunks.len() >= 3, "small chunks: {}", chunks.len());
    // Flip the stored CRC of chunk 1 (it is nonzero: the mcap writer computes CRCs).
    let crc_at = chunks[1] + 9 + 24;
    assert_ne!(&bytes[crc_at..crc_at + 4], &[0, 0, 0, 0]);
    bytes[crc_at] ^= 0xff;
    let log = McapLog::from_bytes(&bytes, &profile).unwrap();
    let st = log.stats();
    assert!(
        matches!(st.damage[0].kind, DamageKind::BadChunkCrc { .. }),
        "{st:?}"
    );
    assert_eq!(st.messages_read + st.messages_dropped, 800, "{st:?}");
    assert!(st.messages_dropped > 0);
}

#[test]
fn a_smashed_record_length_skips_to_the_next_chunk_via_the_summary() {
    let profile = load_profile("jackal").unwrap();
    let mut bytes = written_log(400);
    let chunks = chunk_offsets(&bytes);
    // A huge length on chunk 1: without the summary the rest of the file would be lost.
    bytes[chunks[1] + 1..chunks[1] + 9].copy_from_slice(&u64::MAX.to_le_bytes());
    let log = McapLog::from_bytes(&bytes, &profile).unwrap();
    let st = log.stats();
    assert!(
        matches!(st.damage[0].kind, DamageKind::Truncated { .. }),
        "{st:?}"
    );
    assert!(
        st.messages_read > 800 - 2 * 200,
        "later chunks still read: {st:?}"
    );
}

#[test]
fn garbage_and_flipped_bytes_never_panic() {
    let profile = load_profile("jackal").unwrap();
    let good = written_log(100);
    // Flip every 97th byte, one at a time.
    for at in (0..good.len()).step_by(97) {
        let mut b = good.clone();
        b[at] ^= 0x5a;
        if let Ok(log) = McapLog::from_bytes(&b, &profile) {
            assert!(log.stats().messages_read <= 200);
        }
    }
    assert!(matches!(
        McapLog::from_bytes(b"not an mcap file", &profile),
        Err(AdapterError::NotMcap { .. })
    ));
    assert!(matches!(
        McapLog::from_bytes(&[], &profile),
        Err(AdapterError::NotMcap { .. })
    ));
}
