//! The simulator's LiDAR clouds (`/lidar/points`, `sensor_msgs/msg/PointCloud2`) read through
//! the adapters' `PointCloudView`: the layout the sim writes passes the checks, every point of
//! a dense cloud comes out finite and within range, and intensity reads beside it.

use cotrate_adapters::point_cloud::PointCloudView;
use cotrate_adapters::ros2_msgs::{PointCloud2, Ros2Message};
use cotrate_sim::{simulate, LidarConfig, Robot, Scenario, SimConfig};

#[test]
fn sim_clouds_decode_by_their_fields() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.mcap");
    let lidar = LidarConfig {
        rings: 8,
        columns: 64,
        ..LidarConfig::default()
    };
    let cfg = SimConfig {
        robot: Robot::Husky,
        scenario: Scenario::E2,
        seconds: 1.0,
        seed: 5,
        camera_size: (16, 16),
        lidar,
        ..SimConfig::default()
    };
    simulate(&cfg, &path, &mut |_| {}).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let (mut clouds, mut points, mut below) = (0, 0, 0);
    let mut xyz = vec![[0.0f32; 3]; lidar.rings * lidar.columns];
    let mut intensity = vec![0.0f32; xyz.len()];
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/lidar/points" {
            continue;
        }
        let cloud = PointCloud2::decode(&m.data).unwrap();
        let view = PointCloudView::new(&cloud).unwrap();
        let field = view.field("intensity").unwrap();
        let read = view.read_xyz_with(field, &mut xyz, &mut intensity);
        assert!(cloud.is_dense);
        assert_eq!((read.points, read.non_finite), (view.len(), 0));
        assert!(read.points > lidar.columns, "{} points", read.points);
        // The first point as the raw little-endian bytes say, independently of the view.
        let raw: Vec<f32> = (0..3)
            .map(|i| f32::from_le_bytes(cloud.data[4 * i..4 * i + 4].try_into().unwrap()))
            .collect();
        assert_eq!(xyz[0].to_vec(), raw);
        for (p, v) in xyz[..read.points].iter().zip(&intensity) {
            let r = p.iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!(r <= lidar.max_range_m as f32 + 0.1, "range {r}");
            assert!(v.is_finite() && *v >= 0.0, "intensity {v}");
            below += usize::from(p[2] < 0.0);
        }
        clouds += 1;
        points += read.points;
    }
    assert!(
        (10..=11).contains(&clouds),
        "{clouds} clouds in 1 s at 10 Hz"
    );
    // Beams from -30 degrees up hit the ground below the sensor.
    assert!(
        below * 4 > points,
        "{below} of {points} points below the LiDAR"
    );
}
