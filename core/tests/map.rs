//! The mapping chain (paper, "Traversability-Aware Navigation"): bilinear traversability
//! per point through the camera of the closest prediction, the voxel map's recursive
//! moving average, budgets and drop counts, ring-indexed scrolling checked against a
//! brute-force model, and the 2.5-D map of a synthetic scene (a box and a canopy on the
//! ground) with a path planned around the box.

mod common;

use std::collections::HashMap;

use common::scene::{camera_overhead, linear_image, linear_value, pinhole};
use cotrate_core::map::{ElevationMap, MapConfig, PointTraversability, TravImage, VoxelMap};
use cotrate_core::plan::{AStar, PlanConfig};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn small(extent_xy_m: f64) -> MapConfig {
    MapConfig {
        extent_xy_m,
        ..MapConfig::default()
    }
}

fn insert_with(map: &mut VoxelMap, points: &[[f32; 3]], value: f32) {
    let (cam, pose) = camera_overhead();
    let data = [value];
    let img = TravImage::new(&data, 1, 1).unwrap();
    let trav = PointTraversability::new(&cam, &pose, img, 0.0, 0.5);
    let stats = map.insert(&Isometry3::identity(), points, &trav);
    assert_eq!(stats.with_trav, stats.inserted);
}

#[test]
fn bilinear_is_exact_on_a_linear_image() {
    let data = linear_image(8, 6);
    let img = TravImage::new(&data, 8, 6).unwrap();
    for &(u, v) in &[(0.5, 0.5), (3.2, 2.7), (7.5, 5.5), (4.0, 1.0), (6.99, 0.51)] {
        let got = f64::from(img.bilinear(u, v).unwrap());
        assert!((got - linear_value(u, v)).abs() < 1e-6, "({u}, {v}): {got}");
    }
    // Clamped between the border and the outermost centres, None outside.
    assert_eq!(img.bilinear(0.0, 0.0), img.bilinear(0.5, 0.5));
    assert_eq!(img.bilinear(8.0, 1.0), None);
    assert_eq!(img.bilinear(-0.1, 1.0), None);
    assert_eq!(img.bilinear(f64::NAN, 1.0), None);
    assert!(TravImage::new(&data, 8, 5).is_err());
}

#[test]
fn points_read_the_prediction_they_project_into() {
    let cam = pinhole(160, 120, 100.0);
    // Camera at (1, 2, 0.5) in odom, optical z along odom x (forward), x along -y, y along
    // -z: the usual forward-looking camera.
    let rot = UnitQuaternion::from_basis_unchecked(&[
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(1.0, 0.0, 0.0),
    ]);
    let pose = Isometry3::from_parts(Translation3::new(1.0, 2.0, 0.5), rot);
    // A half-resolution prediction: pixel coordinates scale by 1/2.
    let data = linear_image(80, 60);
    let img = TravImage::new(&data, 80, 60).unwrap();
    let pt = PointTraversability::new(&cam, &pose, img, 0.1, 0.5);
    // 4 m ahead, 0.4 m right (odom -y), 0.2 m below: optical (0.4, 0.2, 4).
    let p = Point3::new(5.0, 1.6, 0.3);
    let (u, v) = ((100.0 * 0.1 + 80.0) / 2.0, (100.0 * 0.05 + 60.0) / 2.0);
    assert!((f64::from(pt.at(&p).unwrap()) - linear_value(u, v)).abs() < 1e-5);
    assert_eq!(pt.at(&Point3::new(-3.0, 2.0, 0.5)), None, "behind");
    assert_eq!(pt.at(&Point3::new(1.5, 10.0, 0.5)), None, "outside");
    // A range limit: the point is sqrt(0.4^2 + 0.2^2 + 4^2) = 4.025 m from the camera.
    assert_eq!(pt.within(Some(4.0)).at(&p), None, "beyond the range limit");
    assert_eq!(pt.within(Some(4.1)).at(&p), pt.at(&p), "within it");
    assert_eq!(pt.within(None).at(&p), pt.at(&p), "no limit");
    // Too old (either side of the cloud) or of unknown age: geometry only.
    for age in [-0.6, 0.6, f64::NAN] {
        let old = PointTraversability::new(&cam, &pose, img, age, 0.5);
        assert!(!old.has_prediction());
        assert_eq!(old.at(&p), None);
    }
}

#[test]
fn voxels_average_their_traversability_recursively() {
    let cfg = MapConfig {
        average_window: 3,
        ..small(4.0)
    };
    let mut map = VoxelMap::new(&cfg).unwrap();
    let p = [0.55f32, -0.3, 0.1];
    for v in [0.2, 0.4, 0.9] {
        insert_with(&mut map, &[p], v);
    }
    let at = |map: &VoxelMap| *map.voxel_at(p.map(f64::from)).unwrap();
    let v = at(&map);
    assert_eq!((v.hits, v.trav_updates), (3, 3));
    assert!((v.trav - 0.5).abs() < 1e-6, "plain mean up to the window");
    // Past the window: an exponential average with weight 1/3.
    insert_with(&mut map, &[p], 0.8);
    assert!((at(&map).trav - (0.5 + (0.8 - 0.5) / 3.0)).abs() < 1e-6);
    // Geometry only: a hit, the average untouched.
    let before = at(&map).trav;
    map.insert(
        &Isometry3::identity(),
        &[p],
        &PointTraversability::geometry_only(),
    );
    let v = at(&map);
    assert_eq!((v.hits, v.trav_updates, v.trav), (5, 4, before));
    // A neighbouring voxel is untouched.
    assert_eq!(map.voxel_at([0.75, -0.3, 0.1]).unwrap().hits, 0);
}

#[test]
fn insert_counts_what_it_drops() {
    let cfg = MapConfig {
        max_points_per_cloud: 5,
        ..small(4.0)
    };
    let mut map = VoxelMap::new(&cfg).unwrap();
    let cloud = [
        [0.1, 0.1, 0.1],
        [f32::NAN, 0.0, 0.0],
        [0.0, f32::INFINITY, 0.0],
        [30.0, 0.0, 0.0], // outside the 4 m window
        [0.1, 0.1, 0.1],
        [0.5, 0.5, 0.5], // over budget from here on
        [0.5, 0.5, 0.5],
    ];
    // The sensor 1 m up: points move with the pose.
    let pose = Isometry3::translation(0.0, 0.0, 1.0);
    let s = map.insert(&pose, &cloud, &PointTraversability::geometry_only());
    assert_eq!(
        (
            s.inserted,
            s.non_finite,
            s.outside,
            s.over_budget,
            s.with_trav
        ),
        (2, 2, 1, 2, 0)
    );
    assert_eq!(map.voxel_at([0.1, 0.1, 1.1]).unwrap().hits, 2);
    assert_eq!(map.voxel_at([0.5, 0.5, 1.5]).unwrap().hits, 0);
    map.insert(&pose, &cloud, &PointTraversability::geometry_only());
    assert_eq!(map.totals().non_finite, 4);
    assert_eq!(map.totals().over_budget, 4);
}

#[test]
fn scrolling_reuses_and_clears_voxels() {
    let mut map = VoxelMap::new(&small(4.0)).unwrap(); // 20 x 20 x 30 voxels of 0.2 m
    let near = [1.05, 1.05, 0.1];
    insert_with(&mut map, &[near.map(|c| c as f32)], 0.3);
    assert_eq!(map.voxel_at(near).unwrap().hits, 1);
    // 8 m along x: the voxel has left the window ...
    map.scroll_to([8.0, 0.0, 0.0]);
    assert!(map.voxel_at(near).is_none());
    // ... and its slot (x index 5 + 40 = 45, same slot mod 20) now holds an empty voxel.
    let reused = [9.05, 1.05, 0.1];
    assert_eq!(map.voxel_at(reused).unwrap().hits, 0);
    insert_with(&mut map, &[reused.map(|c| c as f32)], 0.9);
    assert_eq!(map.voxel_at(reused).unwrap().hits, 1);
    // Back home: neither the old data nor the slot's new tenant shows up.
    map.scroll_to([0.0, 0.0, 0.0]);
    assert_eq!(*map.voxel_at(near).unwrap(), Default::default());
    // A small move keeps what stays inside, along every axis.
    insert_with(&mut map, &[near.map(|c| c as f32)], 0.3);
    map.scroll_to([0.5, -0.7, 0.3]);
    assert_eq!(map.voxel_at(near).unwrap().hits, 1);
}

#[test]
fn scrolling_matches_a_brute_force_model() {
    // A 6 x 6 x 4 window, random walks and inserts; the model keeps every world voxel in a
    // hash map and forgets those outside the window after each scroll.
    let cfg = MapConfig {
        extent_xy_m: 1.2,
        extent_z_m: 0.8,
        ..MapConfig::default()
    };
    for seed in 0..4 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut map = VoxelMap::new(&cfg).unwrap();
        let mut model: HashMap<[i64; 3], u32> = HashMap::new();
        let mut centre = [0.0f64; 3];
        for _ in 0..300 {
            for c in &mut centre {
                *c += rng.gen_range(-0.5..0.5);
            }
            map.scroll_to(centre);
            let o = map.origin();
            let dims = [6, 6, 4];
            model.retain(|k, _| (0..3).all(|a| (o[a]..o[a] + dims[a]).contains(&k[a])));
            let points: Vec<[f32; 3]> = (0..5)
                .map(|_| centre.map(|c| (c + rng.gen_range(-0.7..0.7)) as f32))
                .collect();
            map.insert(
                &Isometry3::identity(),
                &points,
                &PointTraversability::geometry_only(),
            );
            for p in &points {
                let k = map.index_of(p.map(f64::from));
                if (0..3).all(|a| (o[a]..o[a] + dims[a]).contains(&k[a])) {
                    *model.entry(k).or_default() += 1;
                }
            }
            for i in o[0]..o[0] + 6 {
                for j in o[1]..o[1] + 6 {
                    for k in o[2]..o[2] + 4 {
                        let want = model.get(&[i, j, k]).copied().unwrap_or(0);
                        assert_eq!(map.voxel([i, j, k]).unwrap().hits, want, "seed {seed}");
                    }
                }
            }
        }
    }
}

#[test]
fn elevation_map_of_a_box_and_a_canopy_on_the_ground() {
    let cfg = small(12.0); // 60 x 60 cells of 0.2 m
    let (mut voxels, mut map) = (
        VoxelMap::new(&cfg).unwrap(),
        ElevationMap::new(&cfg).unwrap(),
    );
    // Ground at z = 0.05 every 0.1 m over x, y in [-6, 5]; a 1 x 1 m box, 0.5 m tall, at x in [2, 3], y in
    // [-0.5, 0.5] (top and walls); a canopy 1.6 m up over x in [-3, -2]: above h_max.
    let mut ground = Vec::new();
    let mut objects = Vec::new();
    for i in 0..110 {
        for j in 0..110 {
            let (x, y) = (-5.95 + 0.1 * i as f32, -5.95 + 0.1 * j as f32);
            let in_box = (2.0..3.0).contains(&x) && (-0.5..0.5).contains(&y);
            ground.push([x, y, if in_box { 0.55 } else { 0.05 }]);
            if (-3.0..-2.0).contains(&x) && (-1.0..1.0).contains(&y) {
                objects.push([x, y, 1.65]);
            }
            if in_box {
                objects.extend((1..5).map(|k| [x, y, 0.05 + 0.1 * k as f32]));
            }
        }
    }
    insert_with(&mut voxels, &ground, 0.8);
    insert_with(&mut voxels, &objects, 0.2);
    let plane = map.update(&voxels).unwrap();
    // Ground voxels [0, 0.2) have centres at 0.1.
    assert!(plane.a.abs() < 1e-6 && plane.b.abs() < 1e-6 && (plane.c - 0.1).abs() < 1e-6);
    let grid = map.grid();
    let at = |x: f64, y: f64| grid.index(grid.cell_of([x, y]).unwrap());
    let (elev, trav, count) = (map.elevation(), map.traversability(), map.count());
    // Ground: its voxel, the ground's prediction, 4 points per 0.2 m cell.
    let g = at(0.1, 3.1);
    assert!((elev[g] - 0.1).abs() < 1e-6 && (trav[g] - 0.8).abs() < 1e-6 && count[g] == 4);
    // Box: the top voxel (0.55 -> [0.4, 0.6), centre 0.5), within a voxel of the truth.
    let b = at(2.5, 0.1);
    assert!((elev[b] - 0.5).abs() < 1e-6, "{}", elev[b]);
    assert!(trav[b] > 0.2 && trav[b] < 0.8, "{}", trav[b]);
    // Canopy: above h_max, ignored: the cell is plain ground.
    let c = at(-2.5, 0.1);
    assert_eq!((elev[c], trav[c], count[c]), (elev[g], trav[g], count[g]));
    // Beyond the scanned square: unknown.
    let u = grid.index([59, 59]);
    assert!(elev[u].is_nan() && trav[u].is_nan() && count[u] == 0);
    assert!(map.origin_m().iter().all(|o| (o + 6.0).abs() < 1e-9));

    // The planner goes around the box (0.4 m step > 0.3 m limit).
    let mut astar = AStar::new(&PlanConfig::default(), 60, 60).unwrap();
    let mut path = astar.path_buffer();
    astar
        .plan(&grid, [0.0, 0.1], [4.5, 0.1], &mut path)
        .unwrap();
    assert!(
        path.iter().all(|&c| elev[grid.index(c)] < 0.3),
        "over the box"
    );
    assert!(
        path.iter().any(|&c| grid.center_of(c)[1].abs() > 0.6),
        "no detour"
    );
    assert_eq!(path.last().copied(), grid.cell_of([4.5, 0.1]));
}

#[test]
fn elevation_update_rejects_a_foreign_voxel_map_and_keeps_its_layers() {
    let mut map = ElevationMap::new(&small(4.0)).unwrap();
    let other = VoxelMap::new(&small(8.0)).unwrap();
    assert!(map.update(&other).is_err());
    let empty = VoxelMap::new(&small(4.0)).unwrap();
    assert!(map.update(&empty).is_err(), "no ground in an empty map");
    assert!(map.elevation().iter().all(|e| e.is_nan()) && map.plane().is_none());
}
