//! Guards the speed of the navigation chain (paper, "Path Evaluation"): A* on a 400 x 400
//! 2.5-D grid with the paper's edge cost, against the `pathfinding` crate's `astar` on the
//! same grid and costs in the same process (both must find paths of equal cost, checked
//! before timing). Grid, reference planner and check: `cotrate::bench_plan` (also behind
//! `cotrate bench plan`). Voxel fusion: `core/benches/voxel.rs`. Numbers in BENCHMARKS.md.
//!
//! `cargo bench -p cotrate --bench plan` (add `-- --quick` for a short run).

use std::hint::black_box;
use std::time::Duration;

use cotrate::bench_plan::{corners, equal_cost, terrain, Theirs, RESOLUTION_M};
use cotrate_core::plan::{AStar, GridView, PlanConfig};
use criterion::{criterion_group, criterion_main, Criterion};

const SIZE: usize = 400;

fn bench_plan(c: &mut Criterion) {
    let (elev, trav) = terrain(SIZE);
    let grid = GridView::new(SIZE, SIZE, RESOLUTION_M, [0.0, 0.0], &elev, &trav).unwrap();
    let mut astar = AStar::new(&PlanConfig::default(), SIZE, SIZE).unwrap();
    let mut their_cost = *astar.cost_model();
    their_cost.prepare(&grid);
    let theirs = Theirs::new(grid, their_cost);
    let mut path = astar.path_buffer();
    let (start, goal) = corners(SIZE);
    let check = equal_cost(&mut astar, &theirs, start, goal, &mut path).unwrap();
    eprintln!("plan {SIZE}x{SIZE}: {check:?}");
    let (s, t) = (grid.index(start), grid.index(goal));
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
        b.iter(|| black_box(theirs.plan(s, t).unwrap().1))
    });
    g.finish();
}

criterion_group!(benches, bench_plan);
criterion_main!(benches);
