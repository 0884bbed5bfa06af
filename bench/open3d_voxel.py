#!/usr/bin/env python3
"""Open3D reference for `cotrate bench map` (COTRATE, "Traversability-Aware Navigation"):
voxel down-sampling (`PointCloud.voxel_down_sample`) of the same Ouster-like clouds the Rust
voxel map fuses, at the same voxel size, one cloud at a time, on one thread.

Clouds come from `cotrate bench map --open3d bench/open3d_voxel.py` (which runs this script in
the same session): little-endian u32 cloud count, then per cloud u32 n and n x 3 float32.

    python3 bench/open3d_voxel.py --clouds clouds.bin --voxel 0.2 --json out.json
prints and writes {"points_per_s", "median_ms_per_cloud", "clouds", "points_per_cloud",
"version"}. Timed: building the Open3D point cloud from the numpy array and the down-sampling
(the Rust side is timed from the PointCloud2 message to the fused voxels).
"""
import argparse
import json
import os
import statistics
import struct
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402


def read_clouds(path):
    with open(path, "rb") as f:
        data = f.read()
    (count,) = struct.unpack_from("<I", data, 0)
    at, clouds = 4, []
    for _ in range(count):
        (n,) = struct.unpack_from("<I", data, at)
        at += 4
        clouds.append(np.frombuffer(data, dtype="<f4", count=3 * n, offset=at).reshape(n, 3))
        at += 12 * n
    return clouds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--clouds", required=True)
    ap.add_argument("--voxel", type=float, default=0.2)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", required=True)
    a = ap.parse_args()
    clouds = [c.astype(np.float64) for c in read_clouds(a.clouds)]
    ms, kept = [], 0
    for _ in range(a.rounds):
        for c in clouds:
            t = time.perf_counter()
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(c))
            down = pc.voxel_down_sample(a.voxel)
            ms.append((time.perf_counter() - t) * 1e3)
            kept = len(down.points)
    per_cloud = sum(len(c) for c in clouds) / len(clouds)
    med = statistics.median(ms)
    out = {
        "points_per_s": per_cloud / (med * 1e-3),
        "median_ms_per_cloud": med,
        "clouds": len(clouds),
        "points_per_cloud": per_cloud,
        "voxels_last_cloud": kept,
        "version": o3d.__version__,
    }
    print(
        f"open3d {o3d.__version__} voxel_down_sample({a.voxel}): "
        f"{out['points_per_s'] / 1e6:.2f} M points/s, median {med:.2f} ms per cloud"
    )
    with open(a.json, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
