#!/usr/bin/env bash
# How much the synthetic rooms help on real validation: two runs of the default's first recipe
# (imlove-kitchen-rgb, experiments/imlove-kitchen-rgb/config.json) from scratch, in parallel with
# one torch thread each and the same wall-clock budget, one on the real training triplets
# (redkitchen-train and -train-gaps) and one on those plus the four synthetic sequences; epochs of 250 steps, the heads validated on the low-overlap
# validation split every 2 epochs. Then the table of both runs' validations.
# Resumable: run it again with the same RUNS and a larger MINUTES and both runs go on.
# Usage: [RUNS=DIR] scripts/synth_ablation.sh [MINUTES] [EPOCHS]   (defaults 85 and 10; data:
#        scripts/make_splits.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${RUNS:-runs/synth-ablation}
MINUTES=${1:-85}
EPOCHS=${2:-10}
REAL=(--data data/redkitchen-train --data data/redkitchen-train-gaps)
SYNTH=()
for d in data/synth-1 data/synth-2 data/synth-3 data/synth-4; do SYNTH+=(--data "$d"); done
mkdir -p "$RUNS"
export PYTHONPATH=python
train() {  # train NAME DATA...
  $PY -m imlove.train --config imlove-kitchen-rgb "${@:2}" --val data/redkitchen-low-val --out "$RUNS/$1" --threads 1 --resume \
    --minutes "$MINUTES" --epochs "$EPOCHS" --steps-per-epoch 250 --val-every 2 --keep-every 2 --quiet >> "$RUNS/$1.log" 2>&1 &
}
train real-only "${REAL[@]}"; P1=$!
train with-synth "${REAL[@]}" "${SYNTH[@]}"; P2=$!
wait $P1 $P2
$PY - "$RUNS" <<'PY'
import json, os, sys
runs = sys.argv[1]
print("heads on redkitchen-low-val (AP; precision at 50% recall), soft-SVD recall, by epoch (250 steps each)")
print(f"{'run':<12} {'epoch':>5} {'step':>5} {'min':>5} {'frustum AP':>10} {'P@R50':>6} {'overlap AP':>10} {'P@R50':>6} {'soft RR':>7}")
for name in ("real-only", "with-synth"):
    m = json.load(open(os.path.join(runs, name, "metrics.json")))
    for h in m["history"]:
        v = h["val"]
        if v:
            print(f"{name:<12} {h['epoch']:>5} {h['step']:>5} {h['elapsed_s'] / 60:>5.1f} {v['frustum_ap']:>10.3f} "
                  f"{v['frustum_precision_at_recall_50']:>6.3f} {v['overlap_ap']:>10.3f} "
                  f"{v['overlap_precision_at_recall_50']:>6.3f} {100 * v['registration_recall']:>6.1f}%")
PY
