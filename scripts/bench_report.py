"""Times imlove register and Open3D FPFH+RANSAC on the same pairs; prints a table with ratios.
Called by scripts/bench.sh."""
import json
import os
import platform
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import peers_open3d as peers  # noqa: E402
import open3d as o3d  # noqa: E402

binary, root, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
names = json.load(open(os.path.join(root, "manifest.json")))["triplets"][:n]
rows = {"imlove register (process)": [], "imlove network+prep (in process)": [],
        "imlove --match-samples 1 (process)": [], "open3d fpfh+ransac": []}
stages = {}
sizes = []
for name in names:
    d = os.path.join(root, name)
    P, Q, I = (os.path.join(d, f) for f in ("P.ply", "Q.ply", "I.png"))
    t0 = time.perf_counter()
    out = subprocess.run([binary, "-q", "register", P, Q, I, "--json"], check=True, capture_output=True, text=True).stdout
    rows["imlove register (process)"].append(time.perf_counter() - t0)
    rep = json.loads(out)
    rows["imlove network+prep (in process)"].append(rep["timings_s"]["total"])
    for k, v in rep["timings_s"]["network"].items():
        stages.setdefault(k, []).append(v)
    for k in ("prepare", "robust", "overlap_after"):
        stages.setdefault(k, []).append(rep["timings_s"][k])
    t0 = time.perf_counter()
    subprocess.run([binary, "-q", "register", P, Q, I, "--match-samples", "1"], check=True, capture_output=True)
    rows["imlove --match-samples 1 (process)"].append(time.perf_counter() - t0)
    p, q = o3d.io.read_point_cloud(P), o3d.io.read_point_cloud(Q)
    sizes.append((len(p.points), len(q.points)))
    t0 = time.perf_counter()
    peers.fpfh_ransac(p, q)
    rows["open3d fpfh+ransac"].append(time.perf_counter() - t0)
base = statistics.median(rows["open3d fpfh+ransac"])
print(f"{len(names)} pairs, median points P {statistics.median(s[0] for s in sizes):.0f} Q {statistics.median(s[1] for s in sizes):.0f}, "
      f"image 640x480; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
print(f"{'method':<36} {'median s/pair':>14} {'ratio to open3d':>16}")
for k, v in rows.items():
    m = statistics.median(v)
    print(f"{k:<36} {m:>14.3f} {m / base:>16.2f}")
print("imlove stages (median s): " + ", ".join(f"{k} {statistics.median(v):.3f}" for k, v in stages.items()))
