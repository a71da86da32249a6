#!/usr/bin/env bash
# Train ImLoveNet (full) and the image-less ablation B on 7-Scenes redkitchen triplets, in parallel,
# one torch thread each (2-core CPU), keeping every epoch's weights; choose each run's checkpoint
# by the CLI's registration recall on the validation split (scripts/select_checkpoint.sh); train
# the after-registration overlap head on top of each (everything else frozen); then export both to
# models/ and write the model cards (scripts/ship_kitchen.sh).
# Usage: scripts/train_kitchen.sh [FULL_MINUTES] [B_MINUTES] [HEAD_MINUTES]
#        (defaults 40, the same, and 15; data: scripts/make_splits.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
FULL_MIN=${1:-40}
B_MIN=${2:-$FULL_MIN}
HEAD_MIN=${3:-15}
bash scripts/make_splits.sh
DATA=(--data data/redkitchen-train)
for d in data/synth-*; do
  if [ -f "$d/manifest.json" ]; then DATA+=(--data "$d"); fi
done
mkdir -p runs
export PYTHONPATH=python
nohup $PY -m imlove.train --config cpu "${DATA[@]}" --val data/redkitchen-val --out runs/kitchen-full \
  --minutes "$FULL_MIN" --threads 1 --keep-every 1 > runs/kitchen-full.log 2>&1 &
P1=$!
nohup $PY -m imlove.train --config cpu --no-image "${DATA[@]}" --val data/redkitchen-val --out runs/kitchen-b \
  --minutes "$B_MIN" --threads 1 --keep-every 1 > runs/kitchen-b.log 2>&1 &
P2=$!
echo "training pids $P1 $P2 (logs runs/kitchen-full.log runs/kitchen-b.log)"
wait $P1 $P2
bash scripts/select_checkpoint.sh runs/kitchen-full
bash scripts/select_checkpoint.sh runs/kitchen-b
PIDS=()
for m in full b; do
  extra=(); [ $m = b ] && extra=(--no-image)
  nohup $PY -m imlove.train --config cpu "${extra[@]}" "${DATA[@]}" --val data/redkitchen-val \
    --out runs/kitchen-$m-aligned --init runs/kitchen-$m/selected.pt --train-only aligned_overlap \
    --minutes "$HEAD_MIN" --threads 1 > runs/kitchen-$m-aligned.log 2>&1 &
  PIDS+=($!)
done
wait "${PIDS[@]}"
bash scripts/ship_kitchen.sh
