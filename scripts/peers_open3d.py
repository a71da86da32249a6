#!/usr/bin/env python3
"""Open3D FPFH + RANSAC (3DMatch settings: 5 cm voxels), with and without point-to-plane ICP,
on a folder of pairs or triplets (each <pair>/{P.ply,Q.ply}). Writes one estimate per line,
{"name", "T", "seconds"}, which `imlove eval --method estimates --estimates FILE` scores with
the same metrics as every other method.

  pip install open3d          # (and Debian's libusb-1.0-0, libgomp1)
  python scripts/peers_open3d.py --root data/redkitchen-test --out out/o3d
      -> out/o3d/fpfh_ransac.jsonl, out/o3d/fpfh_ransac_icp.jsonl
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import open3d as o3d

VOXEL = 0.05


def preprocess(pcd):
    down = pcd.voxel_down_sample(VOXEL)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * VOXEL, max_nn=30))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * VOXEL, max_nn=100))
    return down, fpfh


def fpfh_ransac(src, dst):
    s, fs = preprocess(src)
    d, fd = preprocess(dst)
    reg = o3d.pipelines.registration
    res = reg.registration_ransac_based_on_feature_matching(
        s, d, fs, fd, True, 1.5 * VOXEL, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * VOXEL)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    return res.transformation


def icp(src, dst, init):
    reg = o3d.pipelines.registration
    d = dst.voxel_down_sample(0.01)
    d.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * VOXEL, max_nn=30))
    s = src.voxel_down_sample(0.01)
    res = reg.registration_icp(s, d, 0.4 * VOXEL, init, reg.TransformationEstimationPointToPlane())
    return res.transformation


def pair_dirs(root):
    man = os.path.join(root, "manifest.json")
    if os.path.isfile(man):
        names = json.load(open(man))["triplets"]
    else:
        names = sorted(n for n in os.listdir(root) if os.path.isfile(os.path.join(root, n, "gt.txt")))
    return names


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--limit", type=int)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    o3d.utility.random.seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    names = pair_dirs(a.root)[: a.limit]
    f1 = open(os.path.join(a.out, "fpfh_ransac.jsonl"), "w")
    f2 = open(os.path.join(a.out, "fpfh_ransac_icp.jsonl"), "w")
    for k, n in enumerate(names):
        P = o3d.io.read_point_cloud(os.path.join(a.root, n, "P.ply"))
        Q = o3d.io.read_point_cloud(os.path.join(a.root, n, "Q.ply"))
        t0 = time.perf_counter()
        T = fpfh_ransac(P, Q)
        t1 = time.perf_counter()
        T2 = icp(P, Q, T)
        t2 = time.perf_counter()
        f1.write(json.dumps({"name": n, "T": np.asarray(T).tolist(), "seconds": t1 - t0}) + "\n")
        f2.write(json.dumps({"name": n, "T": np.asarray(T2).tolist(), "seconds": t2 - t0}) + "\n")
        f1.flush()
        f2.flush()
        print(f"\r{k + 1}/{len(names)} pairs", end="", file=sys.stderr)
    print(file=sys.stderr)


if __name__ == "__main__":
    main()
