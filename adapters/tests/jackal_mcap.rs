//! The real Jackal ROS 2 log reads completely: exact message counts, sane values, log-time order.

mod common;

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;

#[test]
fn jackal_log_reads_every_message() {
    let profile = load_profile("jackal").unwrap();
    let mut log = McapLog::open(common::JACKAL_MCAP, &profile).unwrap();
    let st = log.stats().clone();
    assert_eq!(st.messages_read, 3061 + 3060, "{st:?}");
    assert_eq!(st.messages_dropped, 0, "{st:?}");
    assert!(st.damage.is_empty(), "{st:?}");
    assert_eq!(st.per_topic[0].topic, "/imu/data");
    assert_eq!(
        (st.per_topic[0].read, st.per_topic[0].schema.as_str()),
        (3061, "sensor_msgs/msg/Imu")
    );
    assert_eq!(
        (st.per_topic[1].read, st.per_topic[1].schema.as_str()),
        (3060, "nav_msgs/msg/Odometry")
    );
    assert_eq!(log.len(), 6121);

    let (t0, t1) = log.time_range_ns().unwrap();
    let span_s = (t1 - t0) as f64 * 1e-9;
    assert!((60.0..62.0).contains(&span_s), "span {span_s}");

    let az = profile.channel_index("az").unwrap() as u16;
    let vx = profile.channel_index("vx").unwrap() as u16;
    let (mut last, mut az_sum, mut n_az, mut max_vx) = (0u64, 0f64, 0usize, 0f32);
    let mut buf = Vec::with_capacity(profile.s());
    let mut per_msg = [0usize; 2];
    while let Some(t) = log.next_message(&mut buf) {
        assert!(t >= last, "log-time order");
        last = t;
        // A message carries exactly one topic's channels: 6 IMU or 3 odometry.
        match buf.len() {
            6 => per_msg[0] += 1,
            3 => per_msg[1] += 1,
            n => panic!("message with {n} values"),
        }
        for &(c, v) in &buf {
            assert!(v.is_finite());
            if c == az {
                az_sum += f64::from(v);
                n_az += 1;
            }
            if c == vx {
                max_vx = max_vx.max(v.abs());
            }
        }
    }
    assert_eq!(per_msg, [3061, 3060]);
    let mean_az = az_sum / n_az as f64;
    assert!((9.0..10.6).contains(&mean_az), "IMU z accel mean {mean_az}");
    assert!(
        max_vx > 0.05 && max_vx < 3.0,
        "odometry forward speed {max_vx}"
    );

    log.rewind();
    assert_eq!(log.next_message(&mut buf), Some(t0));
    assert_eq!(log.messages().count(), 6121);
}

#[test]
fn from_bytes_equals_open() {
    let profile = load_profile("jackal").unwrap();
    let a = McapLog::open(common::JACKAL_MCAP, &profile).unwrap();
    let b = McapLog::from_bytes(&common::jackal_bytes(), &profile).unwrap();
    assert!(a.messages().eq(b.messages()));
    assert_eq!(a.stats().messages_read, b.stats().messages_read);
}

#[test]
fn same_count_as_the_mcap_crate() {
    // Cross-check against the mcap crate's own reader on the intact file.
    let bytes = common::jackal_bytes();
    let n = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter(|m| m.is_ok())
        .count();
    assert_eq!(n, 6121);
}
