#!/usr/bin/env bash
# The default pipeline on every test split (scripts/make_splits.sh and make_domains.sh build
# them; nothing is chosen on these), beside the default without the photo-pose candidate
# (--photo-pose false), the native FPFH + RANSAC alone (fpfh_peer) and the learned matches alone;
# then the same pairs with the clouds moved by random rigid motions (--move 1).
# Usage: scripts/test_splits.sh [OUT]      (about 20 minutes on 2 cores before synth-vlow-test2 and
#        -test3, 121 pairs more, were added on 2026-12-24)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/test-splits}
B=./target/release/imlove
TEST=(redkitchen-low-test tum-rpy-low-test tum-rpy-vlow-test livingroom-test synth-low-test synth-vlow-test synth-vlow-test2 synth-vlow-test3)
for s in "${TEST[@]}"; do
  D=data/$s; O=$OUT/$s
  [ -f "$D/manifest.json" ] || { echo "== $s: missing (scripts/make_domains.sh)"; continue; }
  E="$B -q eval --dataset triplets --root $D --jobs 2 --threads 1 --resume"
  $E --output "$O/default" >/dev/null
  $E --photo-pose false --label "no photo pose" --output "$O/no-photo-pose" >/dev/null
  [ -f "$O/native/fpfh_compatible.jsonl" ] || ./target/release/fpfh_peer --root "$D" --out "$O/native" 2>/dev/null
  $E --method estimates --estimates "$O/native/fpfh_compatible.jsonl" --label fpfh-alone --output "$O/fpfh" >/dev/null
  $E --features learned --photo-pose false --label learned --output "$O/learned" >/dev/null
  $E --move 1 --label moved --output "$O/moved" >/dev/null
  echo "== $s: $(ls "$D" | grep -c _) triplets"
  $B eval --compare "$O/default" "$O/no-photo-pose" "$O/fpfh" "$O/learned" "$O/moved"
done
