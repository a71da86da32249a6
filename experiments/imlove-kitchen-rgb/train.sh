#!/usr/bin/env bash
# The recipe of imlove-kitchen-rgb (2026-12-15, config.json: per-point colours, the matching loss
# at 0.25, stage 2 on the labelled frustum sets in half the steps, learning rate 3e-4, cached
# point draws): the real training triplets (redkitchen-train and -train-gaps) and the four
# synthetic rooms, validated on the low-overlap split redkitchen-low-val, one torch thread, every
# epoch's weights kept; the checkpoint with the CLI's best recall on low-val chosen
# (scripts/select_checkpoint.sh); the after-registration overlap head trained on top (everything
# else frozen). Resumable: run it again with the same RUNS and the run goes on from its last epoch
# until its budget (minutes of training in all) is spent. Then: bash scripts/ship.sh
# imlove-kitchen-rgb RUNS/kitchen-full. imlove-kitchen-i6 fine-tunes RUNS/kitchen-full/selected.pt.
# Usage: [RUNS=DIR] bash experiments/imlove-kitchen-rgb/train.sh [MINUTES] [HEAD_MINUTES]  (defaults 200, 10)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs}
RUN=$RUNS/kitchen-full
X=experiments/imlove-kitchen-rgb
DATA=(--data data/redkitchen-train --data data/redkitchen-train-gaps
      --data data/synth-1 --data data/synth-2 --data data/synth-3 --data data/synth-4)
VAL=data/redkitchen-low-val
bash scripts/make_splits.sh
mkdir -p "$RUNS"
export PYTHONPATH=python
$PY -m imlove.train --config $X "${DATA[@]}" --val $VAL --out "$RUN" --threads 1 --resume --minutes "${1:-200}" \
  --keep-every 1
bash scripts/select_checkpoint.sh "$RUN" $VAL
$PY -m imlove.train --config $X "${DATA[@]}" --val $VAL --out "$RUN-aligned" --threads 1 --resume \
  --init "$RUN/selected.pt" --train-only aligned_overlap --minutes "${2:-10}"
echo "next: bash scripts/ship.sh imlove-kitchen-rgb $RUN"
