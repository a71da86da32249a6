#!/usr/bin/env bash
# Where the photo pays: on the very-low-overlap validation splits (kitchen, TUM, synthetic rooms;
# scripts/make_domains.sh), the default with the pair's own image, with another pair's image
# (--image other-pair), model B (no image branch), and the oracle of where the photo looks (P and
# Q cut to the ground truth's frustum of the image, --oracle-frustum): the ceiling the photo's
# estimated frustum can reach.
# Usage: scripts/photo.sh [OUT]      (about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/photo}
B=./target/release/imlove
for s in redkitchen-vlow-val tum-rpy-vlow-val synth-vlow-val; do
  D=data/$s; O=$OUT/$s
  E="$B -q eval --dataset triplets --root $D --jobs 2 --threads 1 --resume"
  $E --output "$O/default" >/dev/null
  $E --image other-pair --label "other pair's image" --output "$O/other-image" >/dev/null
  $E --model models/imlove-kitchen-b --label "B (no image)" --output "$O/b" >/dev/null
  $E --oracle-frustum --label "oracle frustum" --output "$O/oracle" >/dev/null
  echo "== $s: $(ls "$D" | grep -c _) triplets"
  $B eval --compare "$O/default" "$O/other-image" "$O/b" "$O/oracle"
done
