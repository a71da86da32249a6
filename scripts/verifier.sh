#!/usr/bin/env bash
# The verifier's data and fit: the default pipeline on every validation split, with the clouds as
# they are and moved by random rigid motions (--move 1), each pair's candidates and their evidence
# in the records; then `python -m imlove.verifier` over all of them (leave-one-domain-out and
# all-domain recall and AUROC, and the weights of src/pipeline/verification.rs). The candidates
# and their evidence do not depend on the selection rule, so a rerun reproduces the fit.
# Usage: scripts/verifier.sh [OUT]      (about 10 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/verifier}
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val synth-low-val synth-vlow-val)
for s in "${VAL[@]}"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume"
  $E --output "$OUT/unmoved/$s" >/dev/null
  $E --move 1 --label "moved" --output "$OUT/moved/$s" >/dev/null
done
.venv/bin/python -m imlove.verifier "$OUT"/unmoved/* "$OUT"/moved/* --rust
