#!/usr/bin/env bash
# Ships the model of a cpu-rgb (or cpu-rgb-i6, or --no-image) run as models/NAME (default imlove-kitchen-rgb),
# its card notes from python/cards/NAME.md: exports the checkpoint
# chosen by scripts/select_checkpoint.sh on the low-overlap validation split (RUN/selected.pt),
# scores it with the Rust CLI on the low-overlap validation and test splits with its own image,
# another pair's and a random frame's (the image ablation), scores its heads with PyTorch on
# both splits with its own and another pair's image, and writes the model card (every number
# read from the files these steps write, under RUN/ship).
# Usage: scripts/ship_rgb.sh RUN [NAME]     (e.g. RUN=/work/runs/kitchen-full; about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=$1; NAME=${2:-imlove-kitchen-rgb}
PY=${PY:-.venv/bin/python}
export PYTHONPATH=python
M=models/$NAME
O=$RUN/ship
mkdir -p "$O"
# With the after-registration overlap head trained on top (RUN-aligned, `imlove.train --init
# RUN/selected.pt --train-only aligned_overlap`), its weights are exported (all else is frozen there).
CK=$RUN/selected.pt; HEAD=()
if [ -f "$RUN-aligned/last.pt" ]; then CK=$RUN-aligned/last.pt; HEAD=(--head-metrics "$RUN-aligned/metrics.json"); fi
$PY -m imlove.export --checkpoint "$CK" --out $M --metrics "$RUN/metrics.json" "${HEAD[@]}" --threads 2
bash scripts/parity_fixture.sh "$CK" $M
E="./target/release/imlove -q eval --dataset triplets --jobs 2 --threads 1"
# An image-less model (ablation B, `--no-image`) is scored with its own inputs only: another image changes nothing.
IMAGES=(own other-pair random-frame)
$PY -c "import json, sys; sys.exit(0 if json.load(open('$M/manifest.json'))['uses_image'] else 1)" || IMAGES=(own)
CARD=()
for split in low-val low-test; do
  D=data/redkitchen-$split
  rm -rf "$O/$split"-*
  $E --root $D --method identity --output "$O/$split-identity" > /dev/null
  for image in "${IMAGES[@]}"; do
    $E --root $D --model $M --image $image --label "$NAME, $image image" --output "$O/$split-$image" > /dev/null
  done
  # the heads, on the split and on its -i6 twin (the same pairs with random-frame images and
  # frustum labels following them: the test of whether stage 1 reads the image)
  for set in $split $split-i6; do
    for image in "${IMAGES[@]:0:2}"; do
      $PY -m imlove.evaluate --checkpoint "$CK" --data data/redkitchen-$set --image $image --out "$O/heads-$set-$image.json" --threads 2 > /dev/null
    done
  done
  CARD+=(--cli-eval "$split=$O/$split-own/summary.json" --cli-identity "$split=$O/$split-identity/summary.json")
  echo "== $split"
  ./target/release/imlove eval --compare "$O/$split-identity" "${IMAGES[@]/#/$O/$split-}"
done
$PY scripts/plot_history.py "$RUN" --out $M/plots/validation_curve.png > /dev/null
# the heads on low-val too: the split the issue's head targets (precision at 50% recall) are set on
COMPARE=(--test-compare "low-val (the selection split), own image=$O/heads-low-val-own.json"
  --test-compare "random-frame images (low-test-i6), own=$O/heads-low-test-i6-own.json")
if [ ${#IMAGES[@]} -gt 1 ]; then
  COMPARE=(--test-compare "other pair's image=$O/heads-low-test-other-pair.json" "${COMPARE[@]}"
    --test-compare "low-test-i6, other pair's=$O/heads-low-test-i6-other-pair.json")
fi
$PY -m imlove.card --model $M --curve plots/validation_curve.png --metrics "$RUN/metrics.json" --test "$O/heads-low-test-own.json" \
  "${COMPARE[@]}" "${CARD[@]}" \
  "${HEAD[@]}" --checkpoint-kind selected --export-command "bash scripts/ship_rgb.sh RUN $NAME" --notes "python/cards/$NAME.md"
