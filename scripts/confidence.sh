#!/usr/bin/env bash
# The confidence, refitted on what the default keeps and checked: `python -m imlove.draws refit`
# on scripts/second_draw.sh's records in DRAWS (draws 0 and 1 alone on every validation split, as
# the clouds are and moved), whose last line is the CONFIDENCE constant of
# src/pipeline/verification.rs; then, with the binary built from it, the default on every
# validation split as they are and moved (scripts/val_default.sh: OUT/default/SPLIT,
# OUT/default-moved/SPLIT) and the kept confidences' AUROC over all of them as `imlove eval
# --compare` reports it.
# Usage: scripts/confidence.sh DRAWS [OUT]      (the refit: seconds; the runs: about 45 minutes
# on 2 cores; run the refit alone with: .venv/bin/python -m imlove.draws refit DRAWS 0.9 SPLIT...)
set -euo pipefail
cd "$(dirname "$0")/.."
DRAWS=$1
OUT=${2:-out/confidence}
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val
  synth-low-val synth-vlow-val synth-vlow-val2 synth-vlow-val3 synth-vlow-val4 synth-vlow-val5)
GATE=$(sed -n 's/^pub const REDRAW_GATE: f64 = \(.*\);/\1/p' src/pipeline/estimate.rs)
mkdir -p "$OUT"
.venv/bin/python -m imlove.draws refit "$DRAWS" "${GATE:-0.9}" "${VAL[@]}" | tee "$OUT/refit.md"
bash scripts/val_default.sh "$OUT" "${VAL[@]}"
