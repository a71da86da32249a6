#!/usr/bin/env bash
# The geometry-only model imlove-kitchen (the 2026-12-14 recipe, CONFIG=cpu: no point colours):
# export the selected checkpoint of runs/kitchen-full (chosen by scripts/select_checkpoint.sh on
# the validation split) with the after-registration overlap head trained on top
# (runs/kitchen-full-aligned/last.pt) to models/imlove-kitchen, record its parity fixture, score it
# on the held-out test split with onnxruntime and the CLI, and write its card (every number read
# from the files these steps write). The colour models and ablation B are shipped by
# scripts/ship_rgb.sh (scripts/train_kitchen.sh calls it).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
export PYTHONPATH=python
mkdir -p runs
name=imlove-kitchen
$PY -m imlove.export --checkpoint runs/kitchen-full-aligned/last.pt --out models/$name \
  --metrics runs/kitchen-full/metrics.json --head-metrics runs/kitchen-full-aligned/metrics.json --threads 2
$PY -m imlove.evaluate --model models/$name --data data/redkitchen-test --out runs/kitchen-full/test.json --threads 2
for split in val test; do
  rm -rf runs/kitchen-full/cli-$split runs/identity-$split
  ./target/release/imlove -q eval --dataset triplets --root data/redkitchen-$split --model models/$name \
    --output runs/kitchen-full/cli-$split > /dev/null
  ./target/release/imlove -q eval --dataset triplets --root data/redkitchen-$split --method identity \
    --output runs/identity-$split > /dev/null
done
bash scripts/parity_fixture.sh runs/kitchen-full-aligned/last.pt models/$name
$PY -m imlove.card --model models/$name --metrics runs/kitchen-full/metrics.json --test runs/kitchen-full/test.json \
  --cli-eval "validation=runs/kitchen-full/cli-val/summary.json" --cli-eval "test=runs/kitchen-full/cli-test/summary.json" \
  --cli-identity "validation=runs/identity-val/summary.json" --cli-identity "test=runs/identity-test/summary.json" \
  --head-metrics runs/kitchen-full-aligned/metrics.json \
  --checkpoint-kind selected --export-command "bash scripts/ship_kitchen.sh" --notes python/cards/$name.md
