#!/usr/bin/env bash
# Trains the shipped low-overlap recipes of experiments/ from scratch and ships them, two at a
# time on a 2-core CPU (one torch thread each): imlove-kitchen-rgb and then its fine-tune
# imlove-kitchen-i6 (the default model) beside ablation B's two runs (imlove-kitchen-b), each with
# its checkpoint chosen by the CLI's recall on the low-overlap validation split and its
# after-registration overlap head trained on top (experiments/MODEL/train.sh); then
# scripts/ship.sh for the three (export, parity fixture, scores, measured results, card).
# Resumable: run it again with the same RUNS and the runs go on from their last epoch until their
# budget (minutes of training in all, over every start) is spent.
# Usage: [RUNS=DIR] scripts/train_kitchen.sh [RGB_MINUTES] [I6_MINUTES] [HEAD_MINUTES]
#        (defaults 200, 100 and 10, the shipped recipes'; RUNS defaults to runs/; data: scripts/make_splits.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
export RUNS=${RUNS:-runs}
RGB_MIN=${1:-200}
I6_MIN=${2:-100}
HEAD_MIN=${3:-10}
bash scripts/make_splits.sh
mkdir -p "$RUNS"
( bash experiments/imlove-kitchen-rgb/train.sh "$RGB_MIN" "$HEAD_MIN" \
  && INIT=$RUNS/kitchen-full/selected.pt bash experiments/imlove-kitchen-i6/train.sh "$I6_MIN" "$HEAD_MIN" ) \
  > "$RUNS/train-rgb-i6.log" 2>&1 & P1=$!
bash experiments/imlove-kitchen-b/train.sh "$HEAD_MIN" > "$RUNS/train-b.log" 2>&1 & P2=$!
echo "training pids $P1 $P2 (logs $RUNS/train-rgb-i6.log $RUNS/train-b.log)"
wait $P1
wait $P2
bash scripts/ship.sh imlove-kitchen-rgb "$RUNS/kitchen-full"
bash scripts/ship.sh imlove-kitchen-i6 "$RUNS/kitchen-i6"
bash scripts/ship.sh imlove-kitchen-b "$RUNS/kitchen-b-i6"
