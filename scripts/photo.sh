#!/usr/bin/env bash
# Where the photo pays: on the very-low-overlap splits (kitchen, TUM, synthetic rooms;
# scripts/make_domains.sh), the default with the pair's own image, with another pair's image
# (--image other-pair), with a random frame of the sequence (--image random-frame), without the
# photo-pose candidate (--photo-pose false), model B (no image branch; the photo-pose candidate
# still uses the photo), model B without the photo-pose candidate (no use of the photo at all),
# the clouds without their colours (--no-colours: no photo pose, the model's colour input zero;
# with the default model and with the geometry-only imlove-kitchen, the paper's setting), and the
# oracle of where the photo looks (P and Q cut to the ground truth's frustum of the image,
# --oracle-frustum).
# Usage: scripts/photo.sh [OUT] [val|test]   (2 cores: test 33 minutes on 2026-12-24 before the
#        random frame's row, which took about 7 more on the two new rooms; val 12 minutes on
#        2026-12-18, before synth-vlow-val2..5 (203 more pairs) and the random frame)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/photo}
case "${2:-val}" in
  val) SPLITS=(redkitchen-vlow-val tum-rpy-vlow-val synth-vlow-val synth-vlow-val{2,3,4,5}) ;;
  # frames 850-999 of the kitchen give no very-low-overlap split
  test) SPLITS=(tum-rpy-vlow-test synth-vlow-test synth-vlow-test2 synth-vlow-test3) ;;
  *) echo "usage: scripts/photo.sh [OUT] [val|test]" >&2; exit 2 ;;
esac
B=./target/release/imlove
for s in "${SPLITS[@]}"; do
  D=data/$s; O=$OUT/$s
  E="$B -q eval --dataset triplets --root $D --jobs 2 --threads 1 --resume"
  $E --output "$O/default" >/dev/null
  $E --image other-pair --label "other pair's image" --output "$O/other-image" >/dev/null
  $E --image random-frame --label "random frame" --output "$O/random-frame" >/dev/null
  $E --photo-pose false --label "no photo pose" --output "$O/no-photo-pose" >/dev/null
  $E --model models/imlove-kitchen-b --label "B (no image branch)" --output "$O/b" >/dev/null
  $E --model models/imlove-kitchen-b --photo-pose false --label "B, no photo pose" --output "$O/b-no-photo" >/dev/null
  $E --no-colours --label "no colours" --output "$O/no-colours" >/dev/null
  $E --no-colours --model models/imlove-kitchen --label "geometry model, no colours" --output "$O/geometry" >/dev/null
  $E --oracle-frustum --label "oracle frustum" --output "$O/oracle" >/dev/null
  echo "== $s: $(ls "$D" | grep -c _) triplets"
  $B eval --compare "$O/default" "$O/other-image" "$O/random-frame" "$O/no-photo-pose" "$O/b" "$O/b-no-photo" "$O/no-colours" "$O/geometry" "$O/oracle"
done
