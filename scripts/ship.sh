#!/usr/bin/env bash
# Ships the model of a run as models/MODEL, by its recipe in experiments/MODEL/: exports the
# checkpoint chosen by scripts/select_checkpoint.sh (RUN/selected.pt; with the after-registration
# overlap head trained on top, RUN-aligned/last.pt, whose weights are exported), records its
# parity fixture, scores it with the Rust CLI on the validation and test splits (with the image
# ablation: the pair's own image, another pair's and a random frame's) beside identity, scores
# its heads with `python -m imlove.evaluate`, plots its validation curve, writes the measured
# results experiments/MODEL/results.md from those files (every number read from them; the files
# under RUN/ship) and the card models/MODEL/README.md (`python -m imlove.card`).
#
# What differs between models is read from experiments/MODEL/ship.env (bash assignments; the
# defaults below are the low-overlap recipes'):
#   SPLITS   "VAL TEST": data/redkitchen-VAL (the selection's split) and data/redkitchen-TEST
#   IMAGES   the images the CLI is scored with (own other-pair random-frame); an image-less model
#            (ablation B, `--no-image`) is scored with its own inputs only
#   TWINS    1: the heads also on data/redkitchen-SPLIT-i6 (the same pairs with random-frame images
#            and frustum labels following them: whether stage 1 reads the image)
#   HEADS    checkpoint (PyTorch) or model (the exported graphs, onnxruntime): what imlove.evaluate runs
#   CURVE    1: plot the validation curve (scripts/plot_history.py) into models/MODEL/plots
# Usage: scripts/ship.sh MODEL RUN      (e.g. scripts/ship.sh imlove-kitchen-i6 runs/kitchen-i6;
#                                        about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
NAME=${1:?usage: scripts/ship.sh MODEL RUN}; RUN=${2:?usage: scripts/ship.sh MODEL RUN}
RUN=${RUN%/}
X=experiments/$NAME
[ -f "$X/config.json" ] || { echo "ship.sh: no $X/config.json (the model's recipe folder)" >&2; exit 2; }
SPLITS="low-val low-test"; IMAGES="own other-pair random-frame"; TWINS=1; HEADS=checkpoint; CURVE=1
if [ -f "$X/ship.env" ]; then
  # shellcheck source=/dev/null
  . "$X/ship.env"
fi
read -r VAL TEST <<< "$SPLITS"
PY=${PY:-.venv/bin/python}
export PYTHONPATH=python
M=models/$NAME
O=$RUN/ship
mkdir -p "$O"
CK=$RUN/selected.pt
if [ -f "$RUN-aligned/last.pt" ]; then CK=$RUN-aligned/last.pt; fi
HEAD=()
if [ -f "$RUN-aligned/metrics.json" ]; then HEAD=(--head-metrics "$RUN-aligned/metrics.json"); fi
$PY -m imlove.export --checkpoint "$CK" --out "$M" --metrics "$RUN/metrics.json" "${HEAD[@]}" --threads 2
bash scripts/parity_fixture.sh "$CK" "$M"
read -r -a IMAGES <<< "$IMAGES"
$PY -c "import json, sys; sys.exit(0 if json.load(open('$M/manifest.json'))['uses_image'] else 1)" || IMAGES=(own)
HEAD_IMAGES=()
for image in "${IMAGES[@]}"; do
  case $image in own|other-pair) HEAD_IMAGES+=("$image") ;; esac
done
if [ "$HEADS" = model ]; then EV=(--model "$M"); else EV=(--checkpoint "$CK"); fi
E="./target/release/imlove -q eval --dataset triplets --jobs 2 --threads 1"
CARD=()
for split in $VAL $TEST; do
  D=data/redkitchen-$split
  rm -rf "$O/$split"-*
  $E --root "$D" --method identity --output "$O/$split-identity" > /dev/null
  for image in "${IMAGES[@]}"; do
    $E --root "$D" --model "$M" --image "$image" --label "$NAME, $image image" --output "$O/$split-$image" > /dev/null
  done
  sets=("$split")
  if [ "$TWINS" = 1 ]; then sets+=("$split-i6"); fi
  for set in "${sets[@]}"; do
    for image in "${HEAD_IMAGES[@]}"; do
      $PY -m imlove.evaluate "${EV[@]}" --data "data/redkitchen-$set" --image "$image" --out "$O/heads-$set-$image.json" \
        --threads 2 > /dev/null
    done
  done
  CARD+=(--cli-eval "$split=$O/$split-own/summary.json" --cli-identity "$split=$O/$split-identity/summary.json")
  echo "== $split"
  ./target/release/imlove eval --compare "$O/$split-identity" "${IMAGES[@]/#/$O/$split-}"
done
CURVE_ARGS=()
if [ "$CURVE" = 1 ]; then
  $PY scripts/plot_history.py "$RUN" --out "$M/plots/validation_curve.png" > /dev/null
  CURVE_ARGS=(--curve plots/validation_curve.png)
fi
# the held-out table: the test split with the pair's own image, beside the heads on the selection
# split (where the heads' targets are set), another pair's image and the -i6 twin
COMPARE=()
if [ ${#HEAD_IMAGES[@]} -gt 1 ]; then COMPARE+=(--test-compare "other pair's image=$O/heads-$TEST-other-pair.json"); fi
COMPARE+=(--test-compare "$VAL (the selection split), own image=$O/heads-$VAL-own.json")
if [ "$TWINS" = 1 ]; then
  COMPARE+=(--test-compare "random-frame images ($TEST-i6), own=$O/heads-$TEST-i6-own.json")
  if [ ${#HEAD_IMAGES[@]} -gt 1 ]; then
    COMPARE+=(--test-compare "$TEST-i6, other pair's=$O/heads-$TEST-i6-other-pair.json")
  fi
fi
$PY -m imlove.card "$NAME" --metrics "$RUN/metrics.json" --test "$O/heads-$TEST-own.json" "${COMPARE[@]}" "${CARD[@]}" \
  "${CURVE_ARGS[@]}" --checkpoint-kind selected --command "bash scripts/ship.sh $NAME RUN"
