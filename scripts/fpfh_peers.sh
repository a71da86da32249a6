#!/usr/bin/env bash
# Classical FPFH + RANSAC on the same pairs in one run: Open3D (scripts/peers_open3d.py) and the
# native back-end (fpfh_peer: compatible RANSAC, Open3D-like RANSAC, and the latter with an
# inlier refit), each scored by `imlove eval --method estimates`.
# Usage: scripts/fpfh_peers.sh TRIPLETS_DIR OUT_DIR   (needs scripts/setup.sh and `pip install open3d`)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$1
OUT=$2
mkdir -p "$OUT"
.venv/bin/python scripts/peers_open3d.py --root "$ROOT" --out "$OUT/open3d"
./target/release/fpfh_peer --root "$ROOT" --out "$OUT/native"
for f in "$OUT/open3d/fpfh_ransac.jsonl" "$OUT/native/"fpfh_*.jsonl; do
    n=$(basename "$f" .jsonl)
    ./target/release/imlove -q eval --dataset triplets --root "$ROOT" --method estimates --estimates "$f" --label "$n" \
        --output "$OUT/eval/$n" > "$OUT/eval-$n.txt"
done
./target/release/imlove -q eval --compare "$OUT/eval/"* | tee "$OUT/table.txt"
