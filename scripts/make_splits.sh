#!/usr/bin/env bash
# The data splits used for training, validation and test (git-ignored, under data/), built from
# the shared 7-Scenes redkitchen frames 250-999 at the paper's protocol (gap 100) on disjoint
# frame ranges, plus four synthetic sequences for training.
#   train  frames 400-849, stride 1 (351 triplets; overlap mostly 10%-80%, rotation 4-56 deg)
#   val    frames 250-399, stride 3 (17 triplets; overlap 30%-60%)
#   test   frames 850-999, stride 2 (25 triplets; overlap 40%-55%, rotation 35-42 deg)
# Frames 700-749 (P) have almost no overlap with their Q (under 10%) and stay in training only.
# Usage: scripts/make_splits.sh [SHARED_7SCENES_DIR]      (about 3 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-../shared/data/7scenes-redkitchen}
B=./target/release/imlove
mk() { [ -f "data/$1/manifest.json" ] || $B -q make-triplets --root "$R" --out "data/$1" --gap 100 "${@:2}"; }
mk redkitchen-train --frames 400..849 --stride 1
mk redkitchen-val --frames 250..399 --stride 3
mk redkitchen-test --frames 850..999 --stride 2
for s in 1 2 3 4; do
  [ -f "data/synth-$s/manifest.json" ] && continue
  $B -q synth --out "data/synth-seq-$s" --seed "$s" --frames 300
  $B -q make-triplets --root "data/synth-seq-$s" --out "data/synth-$s" --stride 4
done
for d in data/redkitchen-train data/redkitchen-val data/redkitchen-test data/synth-*/; do
  if [ -f "$d/manifest.json" ]; then echo "$d: $(ls "$d" | grep -c _) triplets"; fi
done
