//! Zero-allocation proof for the mapping and planning path (paper, "Traversability-Aware
//! Navigation"; STYLE: "a counting allocator test proves it"): after `new`, binding a
//! prediction (`PointTraversability::new`), `VoxelMap::scroll_to` / `insert` of a full
//! Ouster-like scan, `ElevationMap::update` (RANSAC and layers) and `AStar::plan` allocate
//! nothing, cycle after cycle while the robot drives.

mod common;

use common::alloc::allocations_in;
use common::scene::{camera_overhead, ouster_scan};
use cotrate_core::map::{ElevationMap, MapConfig, PointTraversability, TravImage, VoxelMap};
use cotrate_core::plan::{AStar, PlanConfig};
use nalgebra::Isometry3;

common::alloc::install_counting_allocator!();

#[test]
fn map_and_plan_allocate_nothing_after_new() {
    let cfg = MapConfig::default();
    let mut voxels = VoxelMap::new(&cfg).unwrap();
    let mut map = ElevationMap::new(&cfg).unwrap();
    let n = map.cells();
    let mut astar = AStar::new(&PlanConfig::default(), n, n).unwrap();
    let mut path = astar.path_buffer();
    let scan = ouster_scan(128, 1024, 0.6, 30.0);
    let (cam, cam_pose) = camera_overhead();
    let image: Vec<f32> = (0..64 * 64).map(|i| (i % 64) as f32 / 64.0).collect();

    let mut cycle = |k: usize| {
        // The robot drives along x at 1 m per cycle, the sensor 0.6 m above the ground at
        // odom z = -0.1 (inside one voxel layer); the wall 30 m away is outside the map.
        let x = k as f64;
        voxels.scroll_to([x, 0.0, 0.0]);
        let img = TravImage::new(&image, 64, 64).unwrap();
        let trav = PointTraversability::new(&cam, &cam_pose, img, 0.05, cfg.max_prediction_age_s);
        let stats = voxels.insert(&Isometry3::translation(x, 0.0, 0.5), &scan, &trav);
        let plane = map.update(&voxels).unwrap();
        let plan = astar
            .plan(&map.grid(), [x, 0.0], [x + 8.0, 5.0], &mut path)
            .unwrap();
        (stats, plane, plan)
    };
    cycle(0);
    let mut results = Vec::with_capacity(10);
    let counted = allocations_in(|| {
        for k in 1..=10 {
            results.push(cycle(k));
        }
    });
    assert_eq!(counted, 0, "allocations on the map + plan path after new");
    for (stats, plane, plan) in &results {
        assert!(
            stats.inserted > 50_000 && stats.with_trav == stats.inserted,
            "{stats:?}"
        );
        assert!(stats.non_finite > 0 && stats.outside > 0, "{stats:?}");
        assert!(
            (plane.c + 0.1).abs() < 1e-6 && plane.a.abs() < 1e-6,
            "{plane:?}"
        );
        assert!(
            plan.cost >= (64.0f64 + 25.0).sqrt() && plan.cost < 25.0,
            "{plan:?}"
        );
    }
    assert!(path.len() > 40);
}
