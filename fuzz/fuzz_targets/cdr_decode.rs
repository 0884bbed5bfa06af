//! Fuzz target: arbitrary bytes as a CDR payload of every supported ROS 2 message type.
//! Decoding must never panic; whatever decodes must re-encode and decode to the same bytes.
#![no_main]

use cotrate_adapters::ros2_msgs::{Imu, JointState, Odometry, Ros2Message, Twist, TwistStamped};
use libfuzzer_sys::fuzz_target;

fn round_trip<M: Ros2Message>(data: &[u8]) {
    if let Ok(m) = M::decode(data) {
        let once = m.encode().expect("a decoded message encodes");
        let again = M::decode(&once).expect("an encoded message decodes");
        assert_eq!(again.encode().expect("encodes"), once);
    }
}

fuzz_target!(|data: &[u8]| {
    round_trip::<Imu>(data);
    round_trip::<JointState>(data);
    round_trip::<Odometry>(data);
    round_trip::<Twist>(data);
    round_trip::<TwistStamped>(data);
});
