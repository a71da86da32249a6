#!/usr/bin/env bash
# Clouds not in their sensor's frame: every validation split registered by the default as the
# clouds are, and with each P moved by a random rigid motion (--move 1) under each --sensor
# choice: auto (the default: the sensor found, registered from it and as given, the more
# confident estimate kept), found (from the sensor found alone) and origin (every cloud taken as
# in its sensor's frame, as before the sensor was found). Prints one table per split and the
# confidence over all moved pairs.
# Usage: scripts/sensor_frames.sh [OUT] [SPLIT...]      (about 50 minutes on 2 cores for all seven)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/sensor-frames}
shift || true
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val synth-low-val synth-vlow-val)
[ $# -gt 0 ] && VAL=("$@")
for s in "${VAL[@]}"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume"
  $E --label "as they are" --output "$OUT/unmoved/$s" >/dev/null
  for c in auto found origin; do
    $E --move 1 --sensor "$c" --label "moved, --sensor $c" --output "$OUT/moved-$c/$s" >/dev/null
  done
  echo "== $s"
  $B eval --compare "$OUT/unmoved/$s" "$OUT"/moved-{auto,found,origin}/"$s" | grep -v "^ *overlap "
done
cat "$OUT"/moved-auto/*/pairs.jsonl > "$OUT/all-moved-auto.jsonl"
echo "== every split moved, the default (--sensor auto): its confidence"
$B eval --compare "$OUT/all-moved-auto.jsonl" | grep -E "^method|^[a-z]|AUROC|confidence"
