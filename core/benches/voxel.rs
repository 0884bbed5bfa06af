//! Guards the speed of voxel fusion (paper, "Traversability-Aware Navigation"): an
//! Ouster-like scan (128 x 1024 points, the paper's OS0-128) into the voxel map, in points/s
//! (the sensor delivers ~1.3 M points/s at 10 Hz), with and without a prediction. The A*
//! comparison with `pathfinding` is `runtime/cli/benches/plan.rs`; the whole input path
//! (PointCloud2 to voxels) is `cotrate bench map`. Numbers in BENCHMARKS.md.
//!
//! `cargo bench -p cotrate-core --bench voxel` (add `-- --quick` for a short run).

#[path = "../tests/common/scene.rs"]
mod scene;

use std::hint::black_box;
use std::time::Duration;

use cotrate_core::map::{MapConfig, PointTraversability, TravImage, VoxelMap};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Isometry3;

fn bench_voxels(c: &mut Criterion) {
    let cfg = MapConfig::default();
    let mut voxels = VoxelMap::new(&cfg).unwrap();
    let scan = scene::ouster_scan(128, 1024, 0.6, 12.0);
    let (cam, cam_pose) = scene::camera_overhead();
    let image: Vec<f32> = (0..64 * 64).map(|i| (i % 64) as f32 / 64.0).collect();
    let pose = Isometry3::translation(0.0, 0.0, 0.5);
    let mut g = c.benchmark_group("voxel_insert");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(5))
        .throughput(Throughput::Elements(scan.len() as u64));
    g.bench_function("ouster_128x1024_with_prediction", |b| {
        b.iter(|| {
            let img = TravImage::new(&image, 64, 64).unwrap();
            let trav = PointTraversability::new(&cam, &cam_pose, img, 0.0, 0.5);
            black_box(voxels.insert(&pose, &scan, &trav).inserted)
        })
    });
    g.bench_function("ouster_128x1024_geometry_only", |b| {
        b.iter(|| {
            let trav = PointTraversability::geometry_only();
            black_box(voxels.insert(&pose, &scan, &trav).inserted)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_voxels);
criterion_main!(benches);
