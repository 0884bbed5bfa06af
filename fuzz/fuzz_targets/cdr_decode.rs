//! Fuzz target: arbitrary bytes as a CDR payload of every supported ROS 2 message type.
//! Decoding must never panic; whatever decodes must re-encode and decode to the same bytes.
//! A decoded PointCloud2 also goes through `PointCloudView`: a layout it accepts must read
//! without panicking, every point landing in exactly one of kept / non-finite / over capacity.
#![no_main]

use cotrate_adapters::point_cloud::PointCloudView;
use cotrate_adapters::ros2_msgs::{
    CompressedImage, GridMap, Imu, JointState, OccupancyGrid, Odometry, Path, PointCloud2,
    PoseStamped, Ros2Message, Score, Twist, TwistStamped,
};
use libfuzzer_sys::fuzz_target;

fn round_trip<M: Ros2Message>(data: &[u8]) -> Option<M> {
    let m = M::decode(data).ok()?;
    let once = m.encode().expect("a decoded message encodes");
    let again = M::decode(&once).expect("an encoded message decodes");
    assert_eq!(again.encode().expect("encodes"), once);
    Some(m)
}

/// Read an accepted cloud into a small buffer, with and without its `intensity`.
fn view(cloud: &PointCloud2) {
    let Ok(view) = PointCloudView::new(cloud) else {
        return;
    };
    let mut xyz = [[0.0f32; 3]; 64];
    let mut values = [0.0f32; 64];
    let read = view.read_xyz(&mut xyz);
    assert_eq!(read.points + read.non_finite + read.over_capacity, view.len());
    assert!(xyz[..read.points].iter().flatten().all(|v| v.is_finite()));
    if let Ok(field) = view.field("intensity") {
        let with = view.read_xyz_with(field, &mut xyz, &mut values);
        assert_eq!((with.points, with.non_finite), (read.points, read.non_finite));
    }
    for i in 0..view.len().min(8) {
        assert!(view.point(i).is_some());
    }
    assert!(view.point(view.len()).is_none());
}

fuzz_target!(|data: &[u8]| {
    round_trip::<Imu>(data);
    round_trip::<JointState>(data);
    round_trip::<Odometry>(data);
    round_trip::<Twist>(data);
    round_trip::<TwistStamped>(data);
    round_trip::<Path>(data);
    round_trip::<OccupancyGrid>(data);
    round_trip::<GridMap>(data);
    round_trip::<CompressedImage>(data);
    round_trip::<PoseStamped>(data);
    round_trip::<Score>(data);
    if let Some(cloud) = round_trip::<PointCloud2>(data) {
        view(&cloud);
    }
});
