#!/usr/bin/env bash
# The recipe of imlove-kitchen (2026-12-14, geometry only: the `cpu` preset, no point colours),
# trained and chosen on the easy gap-100 splits: 40 minutes on one torch thread, every epoch's
# weights kept and the one with the CLI's best validation recall chosen
# (scripts/select_checkpoint.sh), then the after-registration overlap head on top (15 minutes,
# everything else frozen). Then ship it: bash scripts/ship.sh imlove-kitchen RUNS/kitchen-geom.
# (The shipped run was runs/kitchen-full of 2026-12-14; its commands are on the card.)
# Usage: [RUNS=DIR] bash experiments/imlove-kitchen/train.sh [MINUTES] [HEAD_MINUTES]   (defaults 40, 15)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs}
RUN=$RUNS/kitchen-geom
X=experiments/imlove-kitchen
DATA=(--data data/redkitchen-train --data data/synth-1 --data data/synth-2 --data data/synth-3 --data data/synth-4)
VAL=data/redkitchen-val
bash scripts/make_splits.sh
mkdir -p "$RUNS"
export PYTHONPATH=python
$PY -m imlove.train --config $X "${DATA[@]}" --val $VAL --out "$RUN" --minutes "${1:-40}" --threads 1 --resume \
  --keep-every 1
bash scripts/select_checkpoint.sh "$RUN" $VAL
$PY -m imlove.train --config $X "${DATA[@]}" --val $VAL --out "$RUN-aligned" --init "$RUN/selected.pt" \
  --train-only aligned_overlap --minutes "${2:-15}" --threads 1 --resume
echo "next: bash scripts/ship.sh imlove-kitchen $RUN"
