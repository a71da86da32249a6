#!/usr/bin/env bash
# The second draw where unsure (--redraw-gate), chosen and checked on every validation split:
# each split registered with draws 0 and 1 alone (--redraw-gate 0), as the clouds are and with
# each P moved by a random rigid motion (--move 1); then what the default's rule (draw 1's
# estimate where draw 0's calibrated confidence is under the gate and draw 1's is higher) makes
# of them: per split at the default's gate, and over all splits at each gate, with the
# confidence's AUROC of the kept estimates. The layout is scripts/draws.sh's (OUT/draw0/SPLIT,
# OUT/draw1-moved/SPLIT, ...), so either reads the other's records with --resume.
# Usage: scripts/second_draw.sh [OUT] [SPLIT...]      (about 90 minutes on 2 cores for all eleven)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/draws}
shift || true
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val
  synth-low-val synth-vlow-val synth-vlow-val2 synth-vlow-val3 synth-vlow-val4 synth-vlow-val5)
[ $# -gt 0 ] && VAL=("$@")
for s in "${VAL[@]}"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume --redraw-gate 0"
  for d in 0 1; do
    $E --draw $d --label "as they are, draw $d" --output "$OUT/draw$d/$s" >/dev/null
    $E --draw $d --move 1 --label "moved, draw $d" --output "$OUT/draw$d-moved/$s" >/dev/null
  done
done
GATE=$(sed -n 's/^pub const REDRAW_GATE: f64 = \(.*\);/\1/p' src/pipeline/estimate.rs)
.venv/bin/python -m imlove.draws second "$OUT" "${GATE:-0.9}" "${VAL[@]}"
