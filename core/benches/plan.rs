//! Guards the speed of the navigation chain (paper, "Traversability-Aware Navigation"):
//! A* on a 400 x 400 2.5-D grid with the paper's edge cost, against the `pathfinding`
//! crate's `astar` on the same grid and costs in the same process (issue 10's goal: no
//! slower; both must find paths of equal cost, asserted before timing), and voxel fusion of
//! an Ouster-like scan (128 x 1024 points, the paper's OS0-128) in points/s (the sensor
//! delivers ~1.3 M points/s at 10 Hz). Numbers in BENCHMARKS.md.
//!
//! `pathfinding` gets its obstacles precomputed outside the timing (its successor closure
//! reads a `Vec<bool>`) and integer costs (micrometres, rounded up, so its heuristic stays
//! admissible); ours finds obstacles lazily inside `plan`.
//!
//! `cargo bench -p cotrate-core --bench plan` (add `-- --quick` for a short run).

#[path = "../tests/common/scene.rs"]
mod scene;

use std::hint::black_box;
use std::time::Duration;

use cotrate_core::map::{MapConfig, PointTraversability, TravImage, VoxelMap};
use cotrate_core::plan::{AStar, CostModel, GridView, PlanConfig};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SIZE: usize = 400;

/// Rolling hills, 3 % rocks (0.5 m steps: obstacles; none near the corners where the
/// plan starts and ends) and a smooth traversability field.
fn terrain() -> (Vec<f32>, Vec<f32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let mut elev = Vec::with_capacity(SIZE * SIZE);
    let mut trav = Vec::with_capacity(SIZE * SIZE);
    for i in 0..SIZE * SIZE {
        let (x, y) = ((i % SIZE) as f32 * 0.1, (i / SIZE) as f32 * 0.1);
        let hills = 0.5 * (x / 5.0).sin() * (y / 7.0).cos();
        let corner = (x < 2.0 && y < 2.0) || (x > 37.0 && y > 37.0);
        let rock = if rng.gen_range(0..100) < 3 && !corner {
            0.5
        } else {
            0.0
        };
        elev.push(hills + rock);
        trav.push(0.5 + 0.45 * (x / 3.0 + (y / 4.0).sin()).sin());
    }
    (elev, trav)
}

/// `R_edge` in micrometres, rounded up.
fn micro(cost: f64) -> u64 {
    (cost * 1e6).ceil() as u64
}

fn bench_plan(c: &mut Criterion) {
    let (elev, trav) = terrain();
    let grid = GridView::new(SIZE, SIZE, 0.1, [0.0, 0.0], &elev, &trav).unwrap();
    let mut astar = AStar::new(&PlanConfig::default(), SIZE, SIZE).unwrap();
    let cost = *astar.cost_model();
    let mut path = astar.path_buffer();
    let (start, goal) = ([10u32, 10], [390u32, 380]);
    let (s, t) = (grid.index(start), grid.index(goal));
    let blocked: Vec<bool> = (0..SIZE * SIZE)
        .map(|i| cost.is_blocked(&grid, i))
        .collect();
    let theirs = || {
        pathfinding::prelude::astar(
            &s,
            |&u| {
                CostModel::neighbours(&grid, u)
                    .filter(|&(v, _)| !blocked[v])
                    .map(|(v, l)| (v, micro(cost.edge(&grid, u, v, l))))
                    .collect::<Vec<_>>()
            },
            |&u| (CostModel::heuristic(&grid, u, t) * 1e6).floor() as u64,
            |&u| u == t,
        )
    };

    let ours = astar.plan_cells(&grid, start, goal, &mut path).unwrap();
    let (their_path, their_micro) = theirs().expect("pathfinding finds the path");
    let their_cost: f64 = their_path
        .windows(2)
        .map(|p| {
            let (_, l) = CostModel::neighbours(&grid, p[0])
                .find(|n| n.0 == p[1])
                .unwrap();
            cost.edge(&grid, p[0], p[1], l)
        })
        .sum();
    // Equal optimal costs: ours is no worse than theirs under the f64 cost, and theirs, in
    // its rounded-up integer costs, is within a micrometre per edge of ours.
    assert!(
        ours.cost <= their_cost + 1e-9,
        "{} vs {their_cost}",
        ours.cost
    );
    let slack = their_path.len() as f64 * 1e-6;
    assert!(
        (their_micro as f64 * 1e-6 - ours.cost).abs() <= slack,
        "{their_micro} vs {ours:?}"
    );
    eprintln!(
        "plan 400x400: cost {:.4} m-equivalent, {} cells, {} expanded; pathfinding cost {:.4}",
        ours.cost,
        path.len(),
        ours.expanded,
        their_cost
    );

    let mut g = c.benchmark_group("plan_400x400");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function("cotrate_astar", |b| {
        b.iter(|| {
            black_box(
                astar
                    .plan_cells(&grid, start, goal, &mut path)
                    .unwrap()
                    .cost,
            )
        })
    });
    g.bench_function("pathfinding_astar", |b| {
        b.iter(|| black_box(theirs().unwrap().1))
    });
    g.finish();
}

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

criterion_group!(benches, bench_plan, bench_voxels);
criterion_main!(benches);
