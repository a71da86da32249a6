#!/usr/bin/env python3
"""The FPFH parity fixture: a small procedural scene (a floor and two walls meeting in a corner,
a box on the floor and a sphere, with 3 mm noise; no real data), voxelised at 5 cm, with
Open3D's normals (hybrid 10 cm / 30) and Open3D's FPFH (hybrid 25 cm / 100), the settings
of the FPFH + RANSAC pipeline. tests/fpfh.rs feeds the same points and normals to the Rust FPFH
and compares the histograms.

  pip install open3d          # (and Debian's libusb-1.0-0, libgomp1)
  python scripts/fpfh_fixture.py [--out tests/fixtures/fpfh]
      -> points.npy (N x 3 f64), normals.npy (N x 3 f64), fpfh.npy (N x 33 f32)
"""
import argparse
import os

import numpy as np
import open3d as o3d

VOXEL = 0.05
NORMAL_SEARCH = (2 * VOXEL, 30)
FPFH_SEARCH = (5 * VOXEL, 100)


def rect(rng, origin, u, v, n):
    """n uniform points on the parallelogram origin + [0,1] u + [0,1] v."""
    a, b = rng.random((n, 1)), rng.random((n, 1))
    return np.asarray(origin) + a * np.asarray(u) + b * np.asarray(v)


def scene(rng):
    parts = [
        rect(rng, [0, 0, 0], [1.2, 0, 0], [0, 1.2, 0], 12000),  # floor z = 0
        rect(rng, [0, 0, 0], [1.2, 0, 0], [0, 0, 0.8], 8000),  # wall y = 0
        rect(rng, [0, 0, 0], [0, 1.2, 0], [0, 0, 0.8], 8000),  # wall x = 0
    ]
    # A box 0.3 x 0.2 x 0.25 standing on the floor (its five visible faces).
    o, (sx, sy, sz) = np.array([0.6, 0.5, 0.0]), (0.3, 0.2, 0.25)
    parts += [
        rect(rng, o + [0, 0, sz], [sx, 0, 0], [0, sy, 0], 1500),
        rect(rng, o, [sx, 0, 0], [0, 0, sz], 1500),
        rect(rng, o + [0, sy, 0], [sx, 0, 0], [0, 0, sz], 1500),
        rect(rng, o, [0, sy, 0], [0, 0, sz], 1500),
        rect(rng, o + [sx, 0, 0], [0, sy, 0], [0, 0, sz], 1500),
    ]
    # A sphere of radius 0.15 resting at (0.3, 0.9).
    d = rng.normal(size=(5000, 3))
    parts.append(np.array([0.3, 0.9, 0.15]) + 0.15 * d / np.linalg.norm(d, axis=1, keepdims=True))
    pts = np.concatenate(parts)
    return pts + rng.normal(scale=0.003, size=pts.shape)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="tests/fixtures/fpfh")
    ap.add_argument("--seed", type=int, default=13)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scene(rng)))
    down = pcd.voxel_down_sample(VOXEL)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_SEARCH[0], max_nn=NORMAL_SEARCH[1]))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=FPFH_SEARCH[0], max_nn=FPFH_SEARCH[1]))
    os.makedirs(a.out, exist_ok=True)
    np.save(os.path.join(a.out, "points.npy"), np.asarray(down.points, dtype=np.float64))
    np.save(os.path.join(a.out, "normals.npy"), np.asarray(down.normals, dtype=np.float64))
    np.save(os.path.join(a.out, "fpfh.npy"), np.ascontiguousarray(np.asarray(fpfh.data).T, dtype=np.float32))
    print(f"{len(down.points)} points, Open3D {o3d.__version__} -> {a.out}")


if __name__ == "__main__":
    main()
