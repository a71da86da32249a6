#!/usr/bin/env bash
# How repeatable a split's recall is: the real validation splits registered by the default with
# draws 0, 1 and 2 of the clouds' voxel grids, samples and RANSAC's seeds (--draw), each draw alone
# (--redraw-gate 0), as the clouds are and with each P moved by a random rigid motion
# (--move 1). Prints, per split, one table of the six runs, then each run's recall, the means
# over the draws, and what the default's second draw where unsure (--redraw-gate) would have
# made of each draw (the next draw's record where the first's confidence is under the gate and
# the next is more confident; draw 2's next is taken as draw 0).
# Usage: scripts/draws.sh [OUT] [SPLIT...]      (about 40 minutes on 2 cores for all five)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/draws}
shift || true
B=./target/release/imlove
VAL=(redkitchen-low-val redkitchen-vlow-val tum-rpy-low-val tum-rpy-vlow-val livingroom-val)
[ $# -gt 0 ] && VAL=("$@")
for s in "${VAL[@]}"; do
  E="$B -q eval --dataset triplets --root data/$s --jobs 2 --threads 1 --resume --redraw-gate 0"
  for d in 0 1 2; do
    $E --draw $d --label "as they are, draw $d" --output "$OUT/draw$d/$s" >/dev/null
    $E --draw $d --move 1 --label "moved, draw $d" --output "$OUT/draw$d-moved/$s" >/dev/null
  done
  echo "== $s"
  $B eval --compare "$OUT"/draw{0,1,2}/"$s" "$OUT"/draw{0,1,2}-moved/"$s" | grep -v "^ *overlap "
done
echo "== registration recall (%) by draw, and the means"
GATE=$(sed -n 's/^pub const REDRAW_GATE: f64 = \(.*\);/\1/p' src/pipeline/estimate.rs)
.venv/bin/python -m imlove.draws by-draw "$OUT" "${GATE:-0.9}" "${VAL[@]}"
