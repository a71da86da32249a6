#!/usr/bin/env bash
# The recipe of imlove-kitchen-i6, the default model (2026-12-15): imlove-kitchen-rgb's chosen
# checkpoint fine-tuned with a fresh optimiser at a third of its learning rate (config.json) on its
# training data plus the 517 triplets whose image comes from a random training frame
# (redkitchen-train-i6, -train-i6b: `make-triplets --image random-frame`, the paper's I6), for
# 100 minutes on one torch thread, every epoch kept; the checkpoint with the CLI's best recall on
# low-val chosen; the after-registration overlap head on top. The start is INIT (default
# RUNS/kitchen-full/selected.pt, from experiments/imlove-kitchen-rgb/train.sh); without it, the
# shipped imlove-kitchen-rgb read back from its graphs (python -m imlove.recover) with its
# after-registration head left fresh, as in a run's own checkpoints (its image encoder's batch norms
# come back folded and stay in inference mode, so that start is close to the run's, not the same).
# Then: bash scripts/ship.sh imlove-kitchen-i6 RUNS/kitchen-i6.
# Usage: [RUNS=DIR] [INIT=CK.pt] bash experiments/imlove-kitchen-i6/train.sh [MINUTES] [HEAD_MINUTES]
#        (defaults 100, 10)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs}
RUN=$RUNS/kitchen-i6
X=experiments/imlove-kitchen-i6
DATA=(--data data/redkitchen-train --data data/redkitchen-train-gaps --data data/redkitchen-train-i6
      --data data/redkitchen-train-i6b --data data/synth-1 --data data/synth-2 --data data/synth-3 --data data/synth-4)
VAL=data/redkitchen-low-val
bash scripts/make_splits.sh
mkdir -p "$RUNS"
export PYTHONPATH=python
INIT=${INIT:-$RUNS/kitchen-full/selected.pt}
if [ ! -f "$INIT" ]; then
  INIT=$RUNS/imlove-kitchen-rgb-recovered.pt
  [ -f "$INIT" ] || $PY -m imlove.recover --model models/imlove-kitchen-rgb --out "$INIT" --drop overlap.aligned_head.
fi
$PY -m imlove.train --config $X --init "$INIT" "${DATA[@]}" --val $VAL --out "$RUN" --threads 1 --resume \
  --minutes "${1:-100}" --keep-every 1
bash scripts/select_checkpoint.sh "$RUN" $VAL
$PY -m imlove.train --config $X "${DATA[@]}" --val $VAL --out "$RUN-aligned" --threads 1 --resume \
  --init "$RUN/selected.pt" --train-only aligned_overlap --minutes "${2:-10}"
echo "next: bash scripts/ship.sh imlove-kitchen-i6 $RUN"
