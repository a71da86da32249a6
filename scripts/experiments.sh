#!/usr/bin/env bash
# The README's results. First the low-overlap splits (redkitchen-low-val / -low-test, 15-40%
# overlap, from scripts/make_splits.sh), where everything is judged: the image ablation (own
# image, another pair's image, a random frame's, the image-less model B), the paper's Table 4
# with a classical back-end (Open3D FPFH + RANSAC, the native FPFH + RANSAC with no network,
# FPFH matches restricted by the network's predicted overlap, learned matches, both; the image
# ablation again on the learned matches alone and on the paper's soft-SVD estimate), each with
# recall per overlap bin. Then the easy gap-100 splits, the match-sample study, the overlap sweep,
# the image-position study and plots. Needs scripts/setup.sh, ../shared/data, data/ from
# scripts/make_splits.sh, the shipped models, and for the Open3D rows `pip install open3d` (with
# Debian's libusb-1.0-0). The "imlove" rows are the CLI's default model (MODEL=DIR for another);
# imlove-kitchen (geometry only: no point colours) and imlove-kitchen-b (no image) are rows of
# their own.
# Usage: scripts/experiments.sh [OUT] [low|brief]   (about 60 minutes on 2 cores; `low`: only
#        the low-overlap tables, about 25 minutes; `brief`: only the README table's rows on the
#        low-overlap test split, about 10 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/experiments}
B=./target/release/imlove
PY=.venv/bin/python
R=../shared/data/7scenes-redkitchen
mkdir -p "$OUT"
M_ARG=${MODEL:+--model $MODEL}
HAS_O3D=0; $PY -c "import open3d" 2>/dev/null && HAS_O3D=1
low_split() {  # low_split NAME: every row of the low-overlap tables on data/redkitchen-NAME
  local D=data/redkitchen-$1 O=$OUT/$1
  local E="$B -q eval --dataset triplets --root $D --resume"
  local M="$E $M_ARG"
  $E --method identity --label identity --output "$O/identity" >/dev/null
  # the image ablation, on the default pipeline
  $M --label imlove --output "$O/imlove" >/dev/null
  $M --image other-pair --label "imlove, other pair's image" --output "$O/imlove-other" >/dev/null
  $M --image random-frame --label "imlove, random frame" --output "$O/imlove-random" >/dev/null
  $E --model models/imlove-kitchen-b --label "imlove-b (no image)" --output "$O/imlove-b" >/dev/null
  $E --model models/imlove-kitchen --label "imlove-kitchen (geometry)" --output "$O/imlove-geom" >/dev/null
  # Table 4: the back-ends (the default, --features both with every point, is the imlove row)
  ./target/release/fpfh_peer --root "$D" --out "$O/native" >/dev/null
  $E --method estimates --estimates "$O/native/fpfh_compatible.jsonl" --label "fpfh+ransac (no network)" --output "$O/fpfh-alone" >/dev/null
  $M --features learned --label "learned matches" --output "$O/learned" >/dev/null
  # the image ablation on the network's own estimates, where no FPFH match can stand in for it:
  # the learned matches alone and the paper's soft-SVD estimate
  $M --features learned --image other-pair --label "learned, other pair's image" --output "$O/learned-other" >/dev/null
  $E --model models/imlove-kitchen-b --features learned --label "learned, B (no image)" --output "$O/learned-b" >/dev/null
  $M --estimator soft --label "soft-SVD (paper)" --output "$O/soft" >/dev/null
  $M --estimator soft --image other-pair --label "soft-SVD, other pair's image" --output "$O/soft-other" >/dev/null
  $E --model models/imlove-kitchen-b --estimator soft --label "soft-SVD, B (no image)" --output "$O/soft-b" >/dev/null
  $M --features fpfh --label "fpfh, all points" --output "$O/fpfh-g1" >/dev/null
  $M --features fpfh --overlap-guide 0.5 --label "fpfh, overlap-guided" --output "$O/fpfh-g0.5" >/dev/null
  $M --features fpfh --overlap-guide 0.5 --image other-pair --label "fpfh, guided, other image" --output "$O/fpfh-g0.5-other" >/dev/null
  $E --model models/imlove-kitchen-b --features fpfh --overlap-guide 0.5 --label "fpfh, guided by B" --output "$O/fpfh-g0.5-b" >/dev/null
  $M --features both --overlap-guide 0.5 --label "both, overlap-guided" --output "$O/both-g0.5" >/dev/null
  local PEERS=()
  if [ $HAS_O3D = 1 ]; then
    [ -f "$O/o3d/fpfh_ransac_icp.jsonl" ] || $PY scripts/peers_open3d.py --root "$D" --out "$O/o3d"
    $E --method estimates --estimates "$O/o3d/fpfh_ransac.jsonl" --label "open3d fpfh+ransac" --output "$O/o3d-ransac" >/dev/null
    PEERS=("$O/o3d-ransac")
  fi
  echo "== $1: $(ls "$D" | grep -c _) triplets (image ablation, then Table 4)"
  $B eval --compare "$O/identity" "$O/imlove" "$O/imlove-other" "$O/imlove-random" "$O/imlove-b" "$O/imlove-geom" "${PEERS[@]}" \
    "$O/fpfh-alone" "$O/learned" "$O/learned-other" "$O/learned-b" "$O/soft" "$O/soft-other" "$O/soft-b" "$O/fpfh-g1" "$O/fpfh-g0.5" "$O/fpfh-g0.5-other" "$O/fpfh-g0.5-b" "$O/both-g0.5"
}
brief_rows() {  # brief_rows NAME: only the README table's rows on data/redkitchen-NAME
  local D=data/redkitchen-$1 O=$OUT/$1
  local E="$B -q eval --dataset triplets --root $D --resume"
  local M="$E $M_ARG"
  $M --label imlove --output "$O/imlove" >/dev/null
  $M --image other-pair --label "imlove, other pair's image" --output "$O/imlove-other" >/dev/null
  $M --image random-frame --label "imlove, random frame" --output "$O/imlove-random" >/dev/null
  $E --model models/imlove-kitchen-b --label "imlove-b (no image)" --output "$O/imlove-b" >/dev/null
  $E --model models/imlove-kitchen --label "imlove-kitchen (geometry)" --output "$O/imlove-geom" >/dev/null
  [ -f "$O/native/fpfh_compatible.jsonl" ] || ./target/release/fpfh_peer --root "$D" --out "$O/native" >/dev/null
  $E --method estimates --estimates "$O/native/fpfh_compatible.jsonl" --label "fpfh+ransac (no network)" --output "$O/fpfh-alone" >/dev/null
  if [ $HAS_O3D = 1 ]; then
    [ -f "$O/o3d/fpfh_ransac_icp.jsonl" ] || $PY scripts/peers_open3d.py --root "$D" --out "$O/o3d"
    $E --method estimates --estimates "$O/o3d/fpfh_ransac.jsonl" --label "open3d fpfh+ransac" --output "$O/o3d-ransac" >/dev/null
  fi
}
if [ "${2:-}" = brief ]; then
  brief_rows low-test
else
  low_split low-val > "$OUT/low-val.txt" &
  low_split low-test > "$OUT/low-test.txt"
  wait
  cat "$OUT/low-val.txt" "$OUT/low-test.txt"
fi
# the README's first table: the default pipeline, its image ablation, the geometry-only model, Open3D
O=$OUT/low-test
$B eval --compare "$O/imlove" "$O/imlove-other" "$O/imlove-random" "$O/imlove-b" "$O/imlove-geom" \
  $([ $HAS_O3D = 1 ] && echo "$O/o3d-ransac") "$O/fpfh-alone" | $PY scripts/brief_table.py | tee "$OUT/brief-low-test.txt"
[ "${2:-}" = low ] || [ "${2:-}" = brief ] && exit 0
T=$OUT/redkitchen-test
[ -f "$T/manifest.json" ] || $B -q make-triplets --root $R --out "$T" --frames 850..999 --gap 100 --stride 2
E="$B -q eval --dataset triplets --root $T --resume"
$E --method identity --output "$OUT/identity" >/dev/null
$E $M_ARG --output "$OUT/imlove" >/dev/null
$E $M_ARG --estimator soft --output "$OUT/imlove-soft" >/dev/null
$E $M_ARG --refine icp --output "$OUT/imlove-icp" >/dev/null
$E --model models/imlove-kitchen-b --output "$OUT/imlove-b" >/dev/null
if [ $HAS_O3D = 1 ]; then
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
$EV $M_ARG --output "$OUT/val/imlove" >/dev/null
$EV $M_ARG --refine icp --output "$OUT/val/imlove-icp" >/dev/null
$EV --model models/imlove-kitchen-b --output "$OUT/val/imlove-b" >/dev/null
VPEERS=()
if [ $HAS_O3D = 1 ]; then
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
  $E $M_ARG --match-samples $k --label "samples=$k" --output "$OUT/samples/test-$k" >/dev/null
  $EV $M_ARG --match-samples $k --label "samples=$k" --output "$OUT/samples/val-$k" >/dev/null
done
echo "== match samples: test split"
$B eval --compare "$OUT"/samples/test-{1,2,4,8}
echo "== match samples: validation split"
$B eval --compare "$OUT"/samples/val-{1,2,4,8}
# Overlap sweep: high-overlap pairs (gap 20) with overlap points removed down to 20%..80%.
S="$B -q eval --dataset 7scenes --root $R --frames 850..999 --gap 20 --stride 10 --resume"
for target in 0.2 0.3 0.4 0.5 0.6 0.7 0.8; do
  $S --overlap-target $target $M_ARG --label "imlove@$target" --output "$OUT/sweep/imlove-$target" >/dev/null
  $S --overlap-target $target --model models/imlove-kitchen-b --label "imlove-b@$target" --output "$OUT/sweep/b-$target" >/dev/null
done
echo "== overlap sweep (frames 850-999, gap 20, stride 10)"
$B eval --compare "$OUT"/sweep/imlove-* "$OUT"/sweep/b-*
# Image position: I near P, three near the middle, near Q, and a random frame of the sequence.
I="$B -q eval --dataset 7scenes --root $R --frames 850..999 --gap 100 --stride 5 $M_ARG --resume"
for off in 5 40 50 60 95; do
  $I --image-offset $off --label "image@$off" --output "$OUT/image/$off" >/dev/null
done
$I --image random-frame --label "image@random-frame" --output "$OUT/image/random-frame" >/dev/null
echo "== image position (frames 850-999, gap 100, stride 5)"
$B eval --compare "$OUT"/image/5 "$OUT"/image/40 "$OUT"/image/50 "$OUT"/image/60 "$OUT"/image/95 "$OUT"/image/random-frame
$PY scripts/plot_eval.py --out "$OUT/plots" "$OUT/identity" "$OUT/imlove" "$OUT/imlove-icp" "$OUT/imlove-b" "${PEERS[@]}" >/dev/null
$PY scripts/plot_sweep.py --out "$OUT/plots/overlap_sweep.png" "$OUT"/sweep
echo "plots: $OUT/plots"
