#!/usr/bin/env bash
# After scripts/train_kitchen.sh: export the selected checkpoints (selected.pt, chosen by
# scripts/select_checkpoint.sh on the validation split) of runs/kitchen-full and runs/kitchen-b,
# with the after-registration overlap head trained on top of each (runs/kitchen-*-aligned/last.pt),
# to models/imlove-kitchen and models/imlove-kitchen-b, record the parity fixture
# of the shipped model, score both exported models on the held-out test split with onnxruntime,
# and write both model cards (every number read from the files these steps write).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
export PYTHONPATH=python
mkdir -p runs
for m in full b; do
  name=imlove-kitchen; [ $m = b ] && name=imlove-kitchen-b
  $PY -m imlove.export --checkpoint runs/kitchen-$m-aligned/last.pt --out models/$name \
    --metrics runs/kitchen-$m/metrics.json --head-metrics runs/kitchen-$m-aligned/metrics.json --threads 2
  $PY -m imlove.evaluate --model models/$name --data data/redkitchen-test --out runs/kitchen-$m/test.json --threads 2
  for split in val test; do
    rm -rf runs/kitchen-$m/cli-$split
    ./target/release/imlove -q eval --dataset triplets --root data/redkitchen-$split --model models/$name \
      --output runs/kitchen-$m/cli-$split > /dev/null
  done
done
for split in val test; do
  rm -rf runs/identity-$split
  ./target/release/imlove -q eval --dataset triplets --root data/redkitchen-$split --method identity \
    --output runs/identity-$split > /dev/null
done
bash scripts/parity_fixture.sh runs/kitchen-full-aligned/last.pt models/imlove-kitchen
card() {  # card NAME RUN OTHER_NAME OTHER_RUN; python/cards/NAME.md (hand-written notes, no numbers) is appended
  NOTES=python/cards/$1.md; [ -f "$NOTES" ] || NOTES=
  $PY -m imlove.card --model models/$1 --metrics runs/$2/metrics.json --compare "$3=runs/$4/metrics.json" \
    --test runs/$2/test.json --test-compare "$3=runs/$4/test.json" \
    --cli-eval "validation=runs/$2/cli-val/summary.json" --cli-eval "test=runs/$2/cli-test/summary.json" \
    --cli-identity "validation=runs/identity-val/summary.json" --cli-identity "test=runs/identity-test/summary.json" \
    --head-metrics runs/$2-aligned/metrics.json \
    --checkpoint-kind selected --export-command "bash scripts/ship_kitchen.sh" ${NOTES:+--notes "$NOTES"}
}
card imlove-kitchen kitchen-full imlove-kitchen-b kitchen-b
card imlove-kitchen-b kitchen-b imlove-kitchen kitchen-full
