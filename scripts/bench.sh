#!/usr/bin/env bash
# Benchmark (not a test): seconds per pair of `imlove register` (whole process, and per stage
# from --json) beside Open3D FPFH+RANSAC on the same pairs in the same run, with their ratio, and
# the throughput of `imlove eval` one pair at a time against two workers.
# Pairs: gap-100 triplets of the shared 7-Scenes frames at 1 cm voxels (about 50k points per
# cloud) and the 640x480 image.
# Usage: scripts/bench.sh [PAIRS] [BASELINE_BINARY]   (needs scripts/setup.sh, ../shared/data, and
#        `pip install open3d`; BASELINE_BINARY, e.g. an older build, is timed beside the current one)
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-10}
B=./target/release/imlove
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
$B -q make-triplets --root ../shared/data/7scenes-redkitchen --out "$TMP/t" --frames 850..999 --stride 5 --voxel 0.01
.venv/bin/python scripts/bench_report.py "$B" "$TMP/t" "$N" ${2:+"$2"}
