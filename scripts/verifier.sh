#!/usr/bin/env bash
# The verifier's data and fit: the default pipeline with the photo pose always computed
# (--photo-gate 1) on every validation split, with the clouds as they are and moved by random
# rigid motions (--move 1), each pair's candidates and their evidence in the records; then
# `python -m imlove.verifier --ranking` over all of them (leave-one-domain-out and all-domain recall and
# confidence AUROC, the weights of src/pipeline/verification.rs, and what each photo gate would
# register). The candidates and their evidence do not depend on the selection rule, except on
# moved pairs with a sensor found: their records hold the candidates of the frames the confidence
# kept, so a rerun with new weights gives a slightly different fit. Last, the default
# itself (the photo pose only where the estimate without it is unsure) on the same pairs, and the
# shipped confidence's AUROC over all of them as `imlove eval --compare` reports it.
# The VERIFIER it prints is the shipped one; the CONFIDENCE is then refitted on what the
# default keeps by scripts/confidence.sh (after scripts/second_draw.sh).
# Usage: scripts/verifier.sh [OUT]      (about 30 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/verifier}
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val synth-low-val synth-vlow-val)
for s in "${VAL[@]}"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume"
  $E --photo-gate 1 --output "$OUT/unmoved/$s" >/dev/null
  $E --photo-gate 1 --move 1 --label "moved" --output "$OUT/moved/$s" >/dev/null
done
.venv/bin/python -m imlove.verifier "$OUT"/unmoved/* "$OUT"/moved/* --ranking --rust --gates 0.5,0.8,0.9,0.95,0.98,0.99
bash scripts/val_default.sh "$OUT" "${VAL[@]}"
