#!/usr/bin/env bash
# The default pipeline across domains, on the validation splits only (scripts/make_domains.sh
# builds them; the kitchen's low-overlap one comes from scripts/make_splits.sh): beside it the
# same model with another pair's image, model B (no image branch), the native FPFH + RANSAC
# alone (fpfh_peer), the learned matches alone (--features learned) and the other selection
# rules (--selection per-set, balanced, overlap); then, on the kitchen and TUM low-overlap
# validation splits, every rotation considered (--max-rotation 180) and the clouds moved by
# random rigid motions (--move 1) with the default limit and with any rotation, and FPFH alone
# on them.
# Usage: scripts/domains.sh [OUT]      (about 35 minutes on 2 cores before the four more synthetic
#        validation rooms synth-vlow-val2..5 of 2026-12-24, 203 pairs more)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/domains}
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val synth-low-val synth-vlow-val synth-vlow-val{2,3,4,5})
for s in "${VAL[@]}"; do
  D=data/$s; O=$OUT/$s
  E="$B -q eval --dataset triplets --root $D --jobs 2 --threads 1 --resume"
  $E --output "$O/default" >/dev/null
  [ -f "$O/native/fpfh_compatible.jsonl" ] || ./target/release/fpfh_peer --root "$D" --out "$O/native" 2>/dev/null
  $E --method estimates --estimates "$O/native/fpfh_compatible.jsonl" --label fpfh-alone --output "$O/fpfh" >/dev/null
  $E --features learned --label learned --output "$O/learned" >/dev/null
  $E --image other-pair --label "other pair's image" --output "$O/other-image" >/dev/null
  $E --model models/imlove-kitchen-b --label "B (no image)" --output "$O/b" >/dev/null
  for sel in per-set balanced overlap; do
    $E --selection $sel --label $sel --output "$O/$sel" >/dev/null
  done
  echo "== $s: $(ls "$D" | grep -c _) triplets"
  $B eval --compare "$O/default" "$O/other-image" "$O/b" "$O/fpfh" "$O/learned" "$O/per-set" "$O/balanced" "$O/overlap"
done
for s in redkitchen-low-val tum-rpy-low-val; do
  D=data/$s; O=$OUT/$s
  E="$B -q eval --dataset triplets --root $D --jobs 2 --threads 1 --resume"
  $E --max-rotation 180 --label "any rotation" --output "$O/r180" >/dev/null
  $E --move 1 --label "moved, 90 deg" --output "$O/moved90" >/dev/null
  $E --move 1 --max-rotation 180 --label "moved, any rotation" --output "$O/moved180" >/dev/null
  $E --move 1 --max-rotation 180 --features fpfh --label "moved, fpfh matches" --output "$O/moved-fpfh" >/dev/null
  echo "== $s: rotations and moved clouds"
  $B eval --compare "$O/default" "$O/r180" "$O/moved90" "$O/moved180" "$O/moved-fpfh"
done
# The default's confidence against success over every validation split at once (the AUROC line).
cat "$OUT"/*-val/default/pairs.jsonl > "$OUT/all-val-default.jsonl"
echo "== every validation split"
$B eval --compare "$OUT/all-val-default.jsonl"
