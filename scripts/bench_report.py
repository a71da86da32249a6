"""Times imlove register and Open3D FPFH+RANSAC on the same pairs in the same run and prints a
table with ratios to Open3D, and the CPU seconds each spends (user + system, all threads: a pair
cannot take less wall time than its CPU time over the cores); then the throughput of `imlove
eval` over the same pairs one at a time and with two workers. Called by scripts/bench.sh (argv:
binary, triplet folder, pairs, optional baseline binary to time beside the current one)."""
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(__file__))
import peers_open3d as peers  # noqa: E402
import open3d as o3d  # noqa: E402

binary, root, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
baseline = sys.argv[4] if len(sys.argv) > 4 else None
names = json.load(open(os.path.join(root, "manifest.json")))["triplets"][:n]
rows = {"imlove register (process)": [], "imlove in process (no load)": []}
if baseline:
    rows["baseline binary register (process)"] = []
rows["open3d fpfh+ransac"] = []
stages = {}
sizes = []
cpu = {k: [] for k in rows if k != "imlove in process (no load)"}


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(cmd):
    """Wall seconds, stdout and CPU seconds (user + system) of one command."""
    c0, t0 = children_cpu(), time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - t0, out, children_cpu() - c0


def flat(prefix, d):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from flat(prefix + k + ".", v)
        else:
            yield prefix + k, v


for name in names:
    d = os.path.join(root, name)
    P, Q, I = (os.path.join(d, f) for f in ("P.ply", "Q.ply", "I.png"))
    s, out, c = timed([binary, "-q", "register", P, Q, I, "--json"])
    rows["imlove register (process)"].append(s)
    cpu["imlove register (process)"].append(c)
    rep = json.loads(out)["timings_s"]
    rows["imlove in process (no load)"].append(rep["total"])
    for k, v in flat("", rep):
        if k != "total":
            stages.setdefault(k.replace("network.", ""), []).append(v)
    if baseline:
        s, _, c = timed([baseline, "-q", "register", P, Q, I])
        rows["baseline binary register (process)"].append(s)
        cpu["baseline binary register (process)"].append(c)
    p, q = o3d.io.read_point_cloud(P), o3d.io.read_point_cloud(Q)
    sizes.append((len(p.points), len(q.points)))
    c0, t0 = time.process_time(), time.perf_counter()
    peers.fpfh_ransac(p, q)
    rows["open3d fpfh+ransac"].append(time.perf_counter() - t0)
    cpu["open3d fpfh+ransac"].append(time.process_time() - c0)
base = statistics.median(rows["open3d fpfh+ransac"])
print(f"{len(names)} pairs, median points P {statistics.median(s[0] for s in sizes):.0f} Q {statistics.median(s[1] for s in sizes):.0f}, "
      f"image 640x480; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
print(f"{'method':<38} {'median s/pair':>14} {'ratio to open3d':>16}")
for k, v in rows.items():
    m = statistics.median(v)
    print(f"{k:<38} {m:>14.3f} {m / base:>16.2f}")
print("CPU s/pair (user + system, median): " + ", ".join(f"{k} {statistics.median(v):.3f}" for k, v in cpu.items())
      + f"; on {os.cpu_count()} cores imlove cannot go under {statistics.median(cpu['imlove register (process)']) / os.cpu_count():.3f} s")
print("imlove stages (median s; further_samples and fpfh_features run beside the network): "
      + ", ".join(f"{k} {statistics.median(v):.3f}" for k, v in sorted(stages.items()) if statistics.median(v) > 0))
# Throughput of eval over the same pairs: one at a time (2 ONNX Runtime threads) against two
# workers (1 thread each).
with tempfile.TemporaryDirectory() as tmp:
    tput = {}
    for jobs, threads in ((1, 2), (2, 1)):
        cmd = [binary, "-q", "eval", "--dataset", "triplets", "--root", root, "--limit", str(len(names)),
               "--jobs", str(jobs), "--threads", str(threads), "--output", os.path.join(tmp, f"j{jobs}")]
        tput[jobs] = len(names) / timed(cmd)[0]
    print(f"imlove eval throughput: {tput[1]:.2f} pairs/s one at a time (--threads 2), {tput[2]:.2f} pairs/s with "
          f"--jobs 2 --threads 1: {tput[2] / tput[1]:.2f}x")
