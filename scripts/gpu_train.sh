#!/usr/bin/env bash
# Training on a lent CUDA machine for a fixed budget, in three steps. Nothing here is needed
# for the tests or the shipped models; without a GPU the same recipe runs on the CPU, only slower.
#
# 1. Here:  scripts/gpu_train.sh pack
#    Packs the training and validation triplets (python -m imlove.pack: at most 1024 points a cloud, the
#    image at the model's input size) and the efficientnet-lite-pytorch wheel (the backbone's code; its
#    weights come from the checkpoint) into gpu/ (git-ignored), sized so that it travels with the
#    repo (the device tool takes 64 MiB in all; the repo's own files are about 45): PACK_MB (default 18)
#    MiB, the validation split whole and the training sets thinned evenly to fit.
# 2. There: scripts/gpu_train.sh train MINUTES        (the device tool: carry ["gpu"], timeout_s > MINUTES)
#    Recovers the starting checkpoint from INIT_MODEL's graphs (default models/imlove-kitchen-i6,
#    python -m imlove.recover; or takes INIT_CKPT, e.g. one carried in gpu/), fine-tunes it with CONFIG
#    (default imlove-kitchen-i6, the recipe experiments/imlove-kitchen-i6/config.json) on --device DEVICE
#    (default cuda) for MINUTES of wall clock, validating on the packed low-overlap validation split
#    every 100 steps, and writes to OUT_DIR (default $OUT, the folder that comes back): best_heads.pt
#    and best.pt (weights of the best validation by the heads' AP and by soft-SVD recall), final.pt
#    (the last weights), metrics.json and train.log.
# 3. Here:  scripts/gpu_train.sh select FILES RUN
#    Puts the checkpoints brought back in FILES into the run folder RUN as ep1.pt (best_heads.pt), ep2.pt
#    (best.pt) and ep3.pt (final.pt), with metrics.json and RUN/gpu_candidates.json saying which is which,
#    and chooses among them with scripts/select_checkpoint.sh on the low-overlap validation folders (the
#    CLI's recall, as for every shipped model). Then as usual: the after-registration head on
#    RUN/selected.pt (train --train-only aligned_overlap, into RUN-aligned) and scripts/ship.sh NAME RUN
#    (with NAME's recipe folder experiments/NAME/).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python3}
case "${1:-}" in
pack)
  PY=${PY_HERE:-.venv/bin/python}
  DATA=()
  for d in data/redkitchen-train data/redkitchen-train-gaps data/redkitchen-train-i6 data/redkitchen-train-i6b; do DATA+=(--data "$d"); done
  rm -rf gpu && mkdir -p gpu/wheels
  "$PY" -m pip download -q --no-deps --only-binary=:all: -d gpu/wheels efficientnet-lite-pytorch==0.1.0
  PYTHONPATH=python "$PY" -m imlove.pack --whole data/redkitchen-low-val "${DATA[@]}" --max-mb "${PACK_MB:-18}" --out gpu/pack
  tree=$(git ls-files -z | xargs -0 du -cb 2>/dev/null | tail -1 | cut -f1)
  have=$(du -sb gpu | cut -f1)
  echo "gpu/: $(( have / 1048576 )) MiB; with the repo's files $(( (tree + have) / 1048576 )) MiB of the 64 that travel" >&2
  ;;
train)
  MIN=${2:?usage: scripts/gpu_train.sh train MINUTES}
  DEST=${OUT_DIR:-${OUT:?set OUT_DIR (or run it through the device tool, which sets OUT)}}
  [ -d gpu/pack ] || { echo "gpu_train.sh: gpu/pack not found (scripts/gpu_train.sh pack here, then carry gpu)" >&2; exit 1; }
  if ! "$PY" -c "import efficientnet_lite_pytorch" 2>/dev/null; then
    "$PY" -m pip install -q --no-index --no-deps --no-compile --target /tmp/site gpu/wheels/*.whl
    export PYTHONPATH=/tmp/site
  fi
  export PYTHONPATH=python${PYTHONPATH:+:$PYTHONPATH} PYTHONUNBUFFERED=1
  RUN=${RUN_DIR:-/tmp/gpu-run}
  mkdir -p "$RUN" "$DEST"
  INIT=${INIT_CKPT:-$RUN/init.pt}
  [ -f "$INIT" ] || "$PY" -m imlove.recover --model "${INIT_MODEL:-models/imlove-kitchen-i6}" --out "$INIT"
  DATA=()
  for d in gpu/pack/*/; do
    case "$d" in *low-val*) ;; *) DATA+=(--data "${d%/}") ;; esac
  done
  set +e
  "$PY" -m imlove.train --config "${CONFIG:-imlove-kitchen-i6}" "${DATA[@]}" --val gpu/pack/redkitchen-low-val \
    --out "$RUN" --init "$INIT" --resume --device "${DEVICE:-cuda}" --threads "${THREADS:-8}" --minutes "$MIN" \
    --steps-per-epoch "${STEPS:-100}" --epochs 100000 --workers "${WORKERS:-14}" --quiet 2>&1 | tee "$DEST/train.log"
  rc=${PIPESTATUS[0]}
  set -e
  cp "$RUN/metrics.json" "$DEST/" 2>/dev/null || true
  for f in best_heads.pt best.pt; do
    if [ -f "$RUN/$f" ]; then cp "$RUN/$f" "$DEST/"; fi
  done
  if [ -f "$RUN/last.pt" ]; then  # the weights alone (with the optimiser's state it is over 16 MiB)
    "$PY" -c "import sys, torch; ck = torch.load(sys.argv[1], weights_only=False); ck.pop('optim'); torch.save(ck, sys.argv[2])" \
      "$RUN/last.pt" "$DEST/final.pt"
  fi
  ls -la "$DEST" >&2
  exit "$rc"
  ;;
select)
  FILES=${2:?usage: scripts/gpu_train.sh select FILES RUN}; RUN=${3:?usage: scripts/gpu_train.sh select FILES RUN}
  mkdir -p "$RUN"
  cp "$FILES/metrics.json" "$RUN/"
  n=0; map="{"
  for f in best_heads best final; do
    [ -f "$FILES/$f.pt" ] || continue
    n=$((n + 1)); cp "$FILES/$f.pt" "$RUN/ep$n.pt"; map="$map\"$n\": \"$f.pt\", "
  done
  echo "${map%, }}" > "$RUN/gpu_candidates.json"
  bash scripts/select_checkpoint.sh "$RUN" data/redkitchen-low-val
  echo "candidates: $(cat "$RUN/gpu_candidates.json")" >&2
  ;;
*)
  echo "usage: scripts/gpu_train.sh pack | train MINUTES | select FILES RUN" >&2
  exit 2
  ;;
esac
