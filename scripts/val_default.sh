#!/usr/bin/env bash
# The default on validation splits, as the clouds are (OUT/default/SPLIT) and with each P moved by
# a random rigid motion (OUT/default-moved/SPLIT), then the kept confidences' AUROC and the recall
# over all of them as `imlove eval --compare` reports it. scripts/verifier.sh and
# scripts/confidence.sh end with it.
# Usage: scripts/val_default.sh OUT SPLIT...
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=$1
shift
B=./target/release/imlove
for s in "$@"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume"
  $E --label "as they are" --output "$OUT/default/$s" >/dev/null
  $E --move 1 --label "moved" --output "$OUT/default-moved/$s" >/dev/null
done
cat "$OUT"/default/*/pairs.jsonl > "$OUT/all-val-default.jsonl"
cat "$OUT"/default-moved/*/pairs.jsonl > "$OUT/all-val-default-moved.jsonl"
echo "== every validation split, as they are and moved: the default"
$B eval --compare "$OUT/all-val-default.jsonl" "$OUT/all-val-default-moved.jsonl"
