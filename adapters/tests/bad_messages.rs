//! Wrong schema, missing topic, NaN values, undecodable payloads, unordered logs, JointState
//! fields by name: written with the writer, read back through the real path.

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::mcap_scan::DropReason;
use cotrate_adapters::mcap_writer::{Ros2McapWriter, WriterOptions};
use cotrate_adapters::profile::{load_profile, parse_profile_str};
use cotrate_adapters::ros2_msgs::{
    Imu, JointState, MsgType, Odometry, Ros2Message, Twist, TwistStamped,
};
use cotrate_adapters::AdapterError;

const IMU: &str = "/imu/data";
const ODOM: &str = "/jackal_velocity_controller/odom";

fn writer() -> Ros2McapWriter<std::io::Cursor<Vec<u8>>> {
    Ros2McapWriter::in_memory(&WriterOptions::default()).unwrap()
}

#[test]
fn wrong_schema_is_a_clear_error() {
    let mut w = writer();
    let imu = w.add_topic(IMU, MsgType::Odometry).unwrap();
    let odom = w.add_topic(ODOM, MsgType::Odometry).unwrap();
    w.write_odometry(imu, 1, &Odometry::default()).unwrap();
    w.write_odometry(odom, 2, &Odometry::default()).unwrap();
    let bytes = w.finish().unwrap().into_inner();
    let err = McapLog::from_bytes(&bytes, &load_profile("jackal").unwrap()).unwrap_err();
    match &err {
        AdapterError::WrongSchema {
            topic,
            expected,
            got,
            ..
        } => {
            assert_eq!(
                (topic.as_str(), expected.as_str(), got.as_str()),
                (IMU, "sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry")
            );
        }
        e => panic!("{e}"),
    }
    assert_eq!(
        err.to_string(),
        "<memory>: topic `/imu/data` has schema `nav_msgs/msg/Odometry`, the profile's fields need `sensor_msgs/msg/Imu`"
    );
}

#[test]
fn missing_topic_is_a_clear_error() {
    let mut w = writer();
    let imu = w.add_topic(IMU, MsgType::Imu).unwrap();
    w.write_imu(imu, 1, &Imu::default()).unwrap();
    let bytes = w.finish().unwrap().into_inner();
    let err = McapLog::from_bytes(&bytes, &load_profile("jackal").unwrap()).unwrap_err();
    assert!(
        matches!(&err, AdapterError::MissingTopic { topic, .. } if topic == ODOM),
        "{err}"
    );
}

#[test]
fn nan_undecodable_and_unordered_messages() {
    let mut w = writer();
    let imu = w.add_topic(IMU, MsgType::Imu).unwrap();
    let odom = w.add_topic(ODOM, MsgType::Odometry).unwrap();
    let mut good = Imu::default();
    good.linear_acceleration.z = 9.8;
    // Written out of order: 30, 10, 20 ms.
    for t in [30u64, 10, 20] {
        good.angular_velocity.x = t as f64;
        w.write_imu(imu, t * 1_000_000, &good).unwrap();
    }
    let mut nan = good.clone();
    nan.angular_velocity.y = f64::NAN;
    w.write_imu(imu, 40_000_000, &nan).unwrap();
    let mut inf = good.clone();
    inf.linear_acceleration.x = 1e300; // finite f64, infinite as f32
    w.write_imu(imu, 41_000_000, &inf).unwrap();
    w.write_raw(imu, 42_000_000, &[0, 1, 0, 0, 7]).unwrap();
    w.write_raw(odom, 43_000_000, b"").unwrap();
    let mut o = Odometry::default();
    o.twist.twist.angular.z = 0.25;
    w.write_odometry(odom, 15_000_000, &o).unwrap();
    let bytes = w.finish().unwrap().into_inner();

    let profile = load_profile("jackal").unwrap();
    let log = McapLog::from_bytes(&bytes, &profile).unwrap();
    let st = log.stats();
    assert_eq!(st.messages_read, 4, "{st:?}");
    assert_eq!(st.messages_dropped, 4, "{st:?}");
    assert_eq!(st.drops_by_reason[&DropReason::NonFinite], 2);
    assert_eq!(st.drops_by_reason[&DropReason::Decode], 2);
    let times: Vec<u64> = log.messages().map(|(t, _)| t / 1_000_000).collect();
    assert_eq!(times, [10, 15, 20, 30]);
    let gx = profile.channel_index("gx").unwrap() as u16;
    let first: Vec<(u16, f32)> = log.messages().next().unwrap().1.to_vec();
    assert!(first.contains(&(gx, 10.0)), "{first:?}");
}

const ALL_TYPES_PROFILE: &str = r#"
name = "all-types"
description = "one channel per supported type"
trailing_min_s = 1.0
[window]
base_rate_hz = 10.0
rows = 20
stride = 1
hold_limit_s = 1.0
[vae]
latent = 16
channels = [64, 64]
kernels = [11, 7]
alpha = 16.0
beta = 16.0
gamma = 3.0
vic_h_s = 1.6
vic_lambda = 25.0
vic_mu = 25.0
vic_nu = 1.0
batch = 8
base_epochs = 1
online_epochs = 1
base_lr = 1e-3
online_lr = 1e-5
replay_bytes = 1000000
replay_old_fraction = 0.2
[sources]
vibration_channel = "imu_az"
vibration_window_s = 10.24
torque_channels = ["knee_effort"]
[schedule]
base_train_s = 1.0
reference_start_s = 0.0
reference_end_s = 1.0
online_period_s = 1.0
adopt_delay_cycles = 1
[[channels]]
name = "imu_az"
topic = "/imu"
field = "linear_acceleration.z"
rate_hz = 10.0
[[channels]]
name = "knee_effort"
topic = "/joints"
field = "effort[knee]"
rate_hz = 10.0
[[channels]]
name = "hip_velocity"
topic = "/joints"
field = "velocity[0]"
rate_hz = 10.0
[[channels]]
name = "odom_cov"
topic = "/odom"
field = "twist.covariance[35]"
rate_hz = 10.0
[[channels]]
name = "cmd_wz"
topic = "/cmd"
field = "angular.z"
rate_hz = 10.0
[[channels]]
name = "cmds_vx"
topic = "/cmd_stamped"
field = "twist.linear.x"
rate_hz = 10.0
"#;

#[test]
fn every_type_round_trips_through_the_writer_and_reader() {
    let profile = parse_profile_str(ALL_TYPES_PROFILE, "test").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("all.mcap");
    let mut w = Ros2McapWriter::create(&path).unwrap();
    let ids = [
        w.add_topic("/imu", MsgType::Imu).unwrap(),
        w.add_topic("/joints", MsgType::JointState).unwrap(),
        w.add_topic("/odom", MsgType::Odometry).unwrap(),
        w.add_topic("/cmd", MsgType::Twist).unwrap(),
        w.add_topic("/cmd_stamped", MsgType::TwistStamped).unwrap(),
    ];
    let mut imu = Imu::default();
    imu.linear_acceleration.z = 9.5;
    w.write_imu(ids[0], 100, &imu).unwrap();
    let js = JointState {
        name: vec!["hip".into(), "knee".into()],
        position: vec![0.1, 0.2],
        velocity: vec![1.5, 2.5],
        effort: vec![3.0, 4.0],
        ..Default::default()
    };
    w.write_joint_state(ids[1], 200, &js).unwrap();
    // Joint named "knee" absent: that message lacks a field and is dropped.
    let js_short = JointState {
        name: vec!["hip".into()],
        velocity: vec![1.0],
        effort: vec![1.0],
        ..Default::default()
    };
    w.write_joint_state(ids[1], 210, &js_short).unwrap();
    let mut odom = Odometry::default();
    odom.twist.covariance[35] = 0.04;
    w.write_odometry(ids[2], 300, &odom).unwrap();
    let mut tw = Twist::default();
    tw.angular.z = -0.3;
    w.write_twist(ids[3], 400, &tw).unwrap();
    let mut ts = TwistStamped::default();
    ts.twist.linear.x = 0.7;
    w.write_twist_stamped(ids[4], 500, &ts).unwrap();
    assert!(matches!(
        w.write_imu(ids[1], 600, &imu),
        Err(AdapterError::WriterTopic { .. })
    ));
    w.finish().unwrap();

    let log = McapLog::open(&path, &profile).unwrap();
    let got: Vec<(u64, Vec<(u16, f32)>)> = log.messages().map(|(t, v)| (t, v.to_vec())).collect();
    assert_eq!(
        got,
        vec![
            (100, vec![(0, 9.5)]),
            (200, vec![(1, 4.0), (2, 1.5)]),
            (300, vec![(3, 0.04)]),
            (400, vec![(4, -0.3)]),
            (500, vec![(5, 0.7)]),
        ]
    );
    assert_eq!(log.stats().drops_by_reason[&DropReason::FieldMissing], 1);
    assert_eq!(
        log.stats().per_topic[1].schema,
        "sensor_msgs/msg/JointState"
    );
}

#[test]
fn big_endian_and_hostile_cdr_payloads() {
    let mut imu = Imu::default();
    imu.header.frame_id = "imu_link".into();
    imu.orientation_covariance[8] = 2.0;
    let be = cdr::serialize::<_, _, cdr::CdrBe>(&imu, cdr::Infinite).unwrap();
    assert_eq!(&be[..2], &[0, 0]);
    assert_eq!(Imu::decode(&be).unwrap(), imu);
    // A JointState whose name list claims 4 billion entries, and a string of 4 GiB.
    let mut js = vec![0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0];
    js.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(JointState::decode(&js).is_err());
    let mut s = vec![0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    s.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(Imu::decode(&s).is_err());
    assert!(Odometry::decode(&[]).is_err());
    assert!(Twist::decode(&[0, 9, 0, 0]).is_err());
    let err = Twist::decode(&[0, 1, 0, 0, 1]).unwrap_err().to_string();
    assert!(
        err.starts_with("CDR decode of geometry_msgs/msg/Twist failed (5 bytes)"),
        "{err}"
    );
}
