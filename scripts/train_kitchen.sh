#!/usr/bin/env bash
# Train ImLoveNet (full) and the image-less ablation B on 7-Scenes redkitchen triplets (gap 100
# and the further gaps of train-gaps) and the synthetic rooms, in parallel, one torch thread each
# (2-core CPU), validating on the low-overlap validation split and keeping every epoch's weights;
# choose each run's checkpoint by the CLI's registration recall on that split
# (scripts/select_checkpoint.sh); train the after-registration overlap head on top of each
# (everything else frozen); then export both to models/imlove-kitchen-rgb and models/imlove-kitchen-b
# and write the model cards (scripts/ship_rgb.sh).
# Resumable: run it again with the same RUNS and the runs go on from their last epoch until their
# budget (minutes of training in all, over every session) is spent.
# Usage: [RUNS=DIR] [CONFIG=cpu-rgb] scripts/train_kitchen.sh [FULL_MINUTES] [B_MINUTES] [HEAD_MINUTES]
#        (defaults 80, the same, and 10; RUNS defaults to runs/; data: scripts/make_splits.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs}
CONFIG=${CONFIG:-cpu-rgb}
FULL_MIN=${1:-80}
B_MIN=${2:-$FULL_MIN}
HEAD_MIN=${3:-10}
VAL=data/redkitchen-low-val
bash scripts/make_splits.sh
DATA=(--data data/redkitchen-train --data data/redkitchen-train-gaps)
for d in data/synth-*; do
  if [ -f "$d/manifest.json" ]; then DATA+=(--data "$d"); fi
done
mkdir -p "$RUNS"
export PYTHONPATH=python
train() {  # train NAME EXTRA_ARGS...: one run, resumed when it has a last.pt
  nohup $PY -m imlove.train --config "$CONFIG" "${DATA[@]}" --val $VAL --out "$RUNS/$1" --threads 1 --resume \
    "${@:2}" > "$RUNS/$1.log" 2>&1 &
}
train kitchen-full --minutes "$FULL_MIN" --keep-every 1; P1=$!
train kitchen-b --no-image --minutes "$B_MIN" --keep-every 1; P2=$!
echo "training pids $P1 $P2 (logs $RUNS/kitchen-full.log $RUNS/kitchen-b.log)"
wait $P1 $P2
bash scripts/select_checkpoint.sh "$RUNS/kitchen-full" $VAL
bash scripts/select_checkpoint.sh "$RUNS/kitchen-b" $VAL
train kitchen-full-aligned --init "$RUNS/kitchen-full/selected.pt" --train-only aligned_overlap --minutes "$HEAD_MIN"; P1=$!
train kitchen-b-aligned --no-image --init "$RUNS/kitchen-b/selected.pt" --train-only aligned_overlap --minutes "$HEAD_MIN"; P2=$!
wait $P1 $P2
bash scripts/ship_rgb.sh "$RUNS/kitchen-full" imlove-kitchen-rgb
bash scripts/ship_rgb.sh "$RUNS/kitchen-b" imlove-kitchen-b
