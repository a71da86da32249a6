#!/usr/bin/env bash
# The data splits used for training, validation and test (git-ignored, under data/), built from
# the shared 7-Scenes redkitchen frames 250-999 at the paper's protocol (gap 100) on disjoint
# frame ranges, plus four synthetic sequences for training.
#   train  frames 400-849, stride 1 (350 triplets; overlap mostly 10%-80%, rotation 4-56 deg)
#   val    frames 250-399, stride 3 (17 triplets; overlap 30%-60%)
#   test   frames 850-999, stride 2 (25 triplets; overlap 40%-55%, rotation 35-42 deg)
# Frames 700-749 (P) have almost no overlap with their Q (under 10%) and stay in training only.
# The low-overlap splits, on the same frame ranges, at the paper's overlap (issue 12): triplets at
# gaps 80-160 (image at gap / 2) whose overlap ratio (the smaller of P's and Q's, 5 cm) is 15-40%;
# these are the splits every result is judged on ("low-val", "low-test"); the gap-100 ones above
# are the "easy" splits.
#   low-val-i6, low-test-i6  the same pairs, each image from a random frame of the split's range
#               (seeds 11, 12), frustum labels following it: the test of whether stage 1 reads the image
#   train-gaps  frames 400-849, gaps 60/80/120/140/160, stride 3 (more training pairs at and
#               beyond the paper's overlap)
#   train-i6, train-i6b  frames 400-849, gaps 80-140 stride 4 and gap 100 stride 2, each image from a
#               random training frame (the paper's I6; 342 + 175 triplets): frustum labels that only
#               the image can give, for training stage 1 to read it (cpu-rgb-i6)
#   low-val     frames 250-399, gaps 80-160, stride 2, overlap 15-40% (39 triplets, mean 29%)
#   low-test    frames 850-999, gaps 80-160, stride 1, overlap 15-40% (49 triplets, mean 36%)
# Usage: scripts/make_splits.sh [SHARED_7SCENES_DIR]      (about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-../shared/data/7scenes-redkitchen}
B=./target/release/imlove
mk() { [ -f "data/$1/manifest.json" ] || $B -q make-triplets --root "$R" --out "data/$1" "${@:2}"; }
mk redkitchen-train --frames 400..849 --gap 100 --stride 1
mk redkitchen-val --frames 250..399 --gap 100 --stride 3
mk redkitchen-test --frames 850..999 --gap 100 --stride 2
LOW=(--gap 80,100,120,140,160 --overlap 0.15..0.40)
mk redkitchen-low-val --frames 250..399 "${LOW[@]}" --stride 2
mk redkitchen-low-test --frames 850..999 "${LOW[@]}" --stride 1
mk redkitchen-low-val-i6 --frames 250..399 "${LOW[@]}" --stride 2 --image random-frame --seed 11
mk redkitchen-low-test-i6 --frames 850..999 "${LOW[@]}" --stride 1 --image random-frame --seed 12
mk redkitchen-train-gaps --frames 400..849 --gap 60,80,120,140,160 --stride 3
mk redkitchen-train-i6 --frames 400..849 --gap 80,100,120,140 --stride 4 --image random-frame --seed 6
mk redkitchen-train-i6b --frames 400..849 --gap 100 --stride 2 --image random-frame --seed 7
for s in 1 2 3 4; do
  [ -f "data/synth-$s/manifest.json" ] && continue
  $B -q synth --out "data/synth-seq-$s" --seed "$s" --frames 300
  $B -q make-triplets --root "data/synth-seq-$s" --out "data/synth-$s" --stride 4
done
for d in data/redkitchen-*/ data/synth-*/; do
  if [ -f "$d/manifest.json" ]; then echo "$d: $(ls "$d" | grep -c _) triplets"; fi
done
