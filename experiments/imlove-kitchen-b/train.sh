#!/usr/bin/env bash
# The recipe of imlove-kitchen-b (2026-12-17), ablation B: the default model's two runs without
# the image branch, each chosen the same way (the CLI's best recall on low-val,
# scripts/select_checkpoint.sh).
#   1. imlove-kitchen-rgb's recipe with --no-image, stopped at the same 13 epochs as that run
#      (--epochs 13; --minutes then only sets the learning-rate cosine): RUNS/kitchen-b.
#   2. imlove-kitchen-i6's fine-tune of it (config.json: that recipe with use_image false), 9 epochs
#      as for the default: RUNS/kitchen-b-i6; the after-registration overlap head on top.
# The budget is counted in epochs (and steps), not minutes: a step without the image branch is
# cheaper. Resumable as the other recipes. Then: bash scripts/ship.sh imlove-kitchen-b RUNS/kitchen-b-i6.
# (The shipped model's first run was read back from its graphs instead, its folder being gone:
# see the card's notes.)
# Usage: [RUNS=DIR] bash experiments/imlove-kitchen-b/train.sh [HEAD_MINUTES]   (default 10)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs}
VAL=data/redkitchen-low-val
RGB_DATA=(--data data/redkitchen-train --data data/redkitchen-train-gaps
          --data data/synth-1 --data data/synth-2 --data data/synth-3 --data data/synth-4)
I6_DATA=(--data data/redkitchen-train --data data/redkitchen-train-gaps --data data/redkitchen-train-i6
         --data data/redkitchen-train-i6b --data data/synth-1 --data data/synth-2 --data data/synth-3 --data data/synth-4)
bash scripts/make_splits.sh
mkdir -p "$RUNS"
export PYTHONPATH=python
$PY -m imlove.train --config experiments/imlove-kitchen-rgb "${RGB_DATA[@]}" --val $VAL --out "$RUNS/kitchen-b" \
  --threads 1 --resume --no-image --minutes 135 --epochs 13 --keep-every 1
bash scripts/select_checkpoint.sh "$RUNS/kitchen-b" $VAL
RUN=$RUNS/kitchen-b-i6
X=experiments/imlove-kitchen-b
$PY -m imlove.train --config $X --init "$RUNS/kitchen-b/selected.pt" "${I6_DATA[@]}" --val $VAL --out "$RUN" \
  --threads 1 --resume --minutes 100 --epochs 9 --keep-every 1
bash scripts/select_checkpoint.sh "$RUN" $VAL
$PY -m imlove.train --config $X --init "$RUN/selected.pt" --train-only aligned_overlap "${I6_DATA[@]}" --val $VAL \
  --out "$RUN-aligned" --threads 1 --resume --minutes "${1:-10}"
echo "next: bash scripts/ship.sh imlove-kitchen-b $RUN"
