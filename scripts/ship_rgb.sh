#!/usr/bin/env bash
# Ships the cpu-rgb full model of a run as models/imlove-kitchen-rgb: exports the checkpoint
# chosen by scripts/select_checkpoint.sh on the low-overlap validation split (RUN/selected.pt),
# scores it with the Rust CLI on the low-overlap validation and test splits with its own image,
# another pair's and a random frame's (the image ablation), scores its heads with PyTorch on
# both splits with its own and another pair's image, and writes the model card (every number
# read from the files these steps write, under RUN/ship).
# Usage: scripts/ship_rgb.sh RUN      (e.g. RUN=/work/runs/kitchen-full; about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=$1
PY=${PY:-.venv/bin/python}
export PYTHONPATH=python
M=models/imlove-kitchen-rgb
O=$RUN/ship
mkdir -p "$O"
$PY -m imlove.export --checkpoint "$RUN/selected.pt" --out $M --metrics "$RUN/metrics.json" --threads 2
E="./target/release/imlove -q eval --dataset triplets --jobs 2 --threads 1"
CARD=()
for split in low-val low-test; do
  D=data/redkitchen-$split
  rm -rf "$O/$split"-*
  $E --root $D --method identity --output "$O/$split-identity" > /dev/null
  for image in own other-pair random-frame; do
    $E --root $D --model $M --image $image --label "imlove-kitchen-rgb, $image image" --output "$O/$split-$image" > /dev/null
  done
  for image in own other-pair; do
    $PY -m imlove.evaluate --checkpoint "$RUN/selected.pt" --data $D --image $image --out "$O/heads-$split-$image.json" --threads 2 > /dev/null
  done
  CARD+=(--cli-eval "$split=$O/$split-own/summary.json" --cli-identity "$split=$O/$split-identity/summary.json")
  echo "== $split"
  ./target/release/imlove eval --compare "$O/$split-identity" "$O/$split-own" "$O/$split-other-pair" "$O/$split-random-frame"
done
$PY -m imlove.card --model $M --metrics "$RUN/metrics.json" --test "$O/heads-low-test-own.json" \
  --test-compare "other pair's image=$O/heads-low-test-other-pair.json" "${CARD[@]}" \
  --checkpoint-kind selected --export-command "bash scripts/ship_rgb.sh RUN" --notes python/cards/imlove-kitchen-rgb.md
