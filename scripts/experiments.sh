#!/usr/bin/env bash
# The README's results: every method on the held-out test triplets (7-Scenes redkitchen frames
# 850-999, gap 100, stride 2), compared in one table; the overlap sweep; the image-position
# study; plots. Needs scripts/setup.sh, ../shared/data, models/imlove-kitchen{,-b}, and for the
# Open3D rows `pip install open3d` (with Debian's libusb-1.0-0).
# Usage: scripts/experiments.sh [OUT]        (about 30 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/experiments}
B=./target/release/imlove
PY=.venv/bin/python
R=../shared/data/7scenes-redkitchen
mkdir -p "$OUT"
T=$OUT/redkitchen-test
[ -f "$T/manifest.json" ] || $B -q make-triplets --root $R --out "$T" --frames 850..999 --gap 100 --stride 2
E="$B -q eval --dataset triplets --root $T --resume"
$E --method identity --output "$OUT/identity" >/dev/null
$E --model models/imlove-kitchen --output "$OUT/imlove" >/dev/null
$E --model models/imlove-kitchen --estimator soft --output "$OUT/imlove-soft" >/dev/null
$E --model models/imlove-kitchen --refine icp --output "$OUT/imlove-icp" >/dev/null
$E --model models/imlove-kitchen-b --output "$OUT/imlove-b" >/dev/null
if $PY -c "import open3d" 2>/dev/null; then
  [ -f "$OUT/o3d/fpfh_ransac_icp.jsonl" ] || $PY scripts/peers_open3d.py --root "$T" --out "$OUT/o3d"
  $E --method estimates --estimates "$OUT/o3d/fpfh_ransac.jsonl" --output "$OUT/o3d-ransac" >/dev/null
  $E --method estimates --estimates "$OUT/o3d/fpfh_ransac_icp.jsonl" --output "$OUT/o3d-ransac-icp" >/dev/null
  PEERS=("$OUT/o3d-ransac" "$OUT/o3d-ransac-icp")
else
  echo "open3d not installed: no Open3D rows" >&2; PEERS=()
fi
echo "== test split: $(ls "$T" | grep -c _) triplets"
$B eval --compare "$OUT/identity" "$OUT/imlove-soft" "$OUT/imlove" "$OUT/imlove-icp" "$OUT/imlove-b" "${PEERS[@]}" --output "$OUT"
# The validation split (frames 250-399, gap 100, stride 3), where issue 4 compares recall with
# Open3D: the same methods on the same triplets.
V=$OUT/redkitchen-val
[ -f "$V/manifest.json" ] || $B -q make-triplets --root $R --out "$V" --frames 250..399 --gap 100 --stride 3
EV="$B -q eval --dataset triplets --root $V --resume"
$EV --method identity --label identity --output "$OUT/val/identity" >/dev/null
$EV --model models/imlove-kitchen --output "$OUT/val/imlove" >/dev/null
$EV --model models/imlove-kitchen --refine icp --output "$OUT/val/imlove-icp" >/dev/null
$EV --model models/imlove-kitchen-b --output "$OUT/val/imlove-b" >/dev/null
VPEERS=()
if $PY -c "import open3d" 2>/dev/null; then
  [ -f "$OUT/o3d-val/fpfh_ransac_icp.jsonl" ] || $PY scripts/peers_open3d.py --root "$V" --out "$OUT/o3d-val"
  $EV --method estimates --estimates "$OUT/o3d-val/fpfh_ransac.jsonl" --output "$OUT/val/o3d-ransac" >/dev/null
  $EV --method estimates --estimates "$OUT/o3d-val/fpfh_ransac_icp.jsonl" --output "$OUT/val/o3d-ransac-icp" >/dev/null
  VPEERS=("$OUT/val/o3d-ransac" "$OUT/val/o3d-ransac-icp")
fi
echo "== validation split: $(ls "$V" | grep -c _) triplets"
$B eval --compare "$OUT/val/identity" "$OUT/val/imlove" "$OUT/val/imlove-icp" "$OUT/val/imlove-b" "${VPEERS[@]}"
# Descriptor matches over 1, 2, 4 (the default) and 8 farthest-point samples of each cloud
# (--match-samples), on both splits.
for k in 1 2 4 8; do
  $E --model models/imlove-kitchen --match-samples $k --label "samples=$k" --output "$OUT/samples/test-$k" >/dev/null
  $EV --model models/imlove-kitchen --match-samples $k --label "samples=$k" --output "$OUT/samples/val-$k" >/dev/null
done
echo "== match samples: test split"
$B eval --compare "$OUT"/samples/test-{1,2,4,8}
echo "== match samples: validation split"
$B eval --compare "$OUT"/samples/val-{1,2,4,8}
# Overlap sweep: high-overlap pairs (gap 20) with overlap points removed down to 20%..80%.
S="$B -q eval --dataset 7scenes --root $R --frames 850..999 --gap 20 --stride 10 --resume"
for target in 0.2 0.3 0.4 0.5 0.6 0.7 0.8; do
  $S --overlap-target $target --model models/imlove-kitchen --label "imlove@$target" --output "$OUT/sweep/imlove-$target" >/dev/null
  $S --overlap-target $target --model models/imlove-kitchen-b --label "imlove-b@$target" --output "$OUT/sweep/b-$target" >/dev/null
done
echo "== overlap sweep (frames 850-999, gap 20, stride 10)"
$B eval --compare "$OUT"/sweep/imlove-* "$OUT"/sweep/b-*
# Image position: I near P, three near the middle, near Q, and a random frame.
I="$B -q eval --dataset 7scenes --root $R --frames 850..999 --gap 100 --stride 5 --model models/imlove-kitchen --resume"
for off in 5 40 50 60 95 random; do
  $I --image-offset $off --label "image@$off" --output "$OUT/image/$off" >/dev/null
done
echo "== image position (frames 850-999, gap 100, stride 5)"
$B eval --compare "$OUT"/image/5 "$OUT"/image/40 "$OUT"/image/50 "$OUT"/image/60 "$OUT"/image/95 "$OUT"/image/random
$PY scripts/plot_eval.py --out "$OUT/plots" "$OUT/identity" "$OUT/imlove" "$OUT/imlove-icp" "$OUT/imlove-b" "${PEERS[@]}" >/dev/null
$PY scripts/plot_sweep.py --out "$OUT/plots/overlap_sweep.png" "$OUT"/sweep
echo "plots: $OUT/plots"
