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
.venv/bin/python - "$OUT" "${GATE:-0.9}" "${VAL[@]}" <<'PY'
import json, sys
out, gate, splits = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
def load(d):
    return {r["name"]: r for r in map(json.loads, open(f"{d}/pairs.jsonl"))}
def right(r):
    return bool(r.get("errors")) and r["errors"]["rre_deg"] < 15 and r["errors"]["rte_m"] < 0.3
def recall(runs, k):
    return 100 * sum(right(r) for r in runs[k].values()) / len(runs[k])
def redrawn(runs, k):
    first, nxt = runs[k], runs[(k + 1) % 3]
    def kept(name):
        a, b = first[name], nxt[name]
        unsure = a["calibrated"] and (a["confidence"] or 0) < gate
        return b if unsure and (b["confidence"] or 0) > (a["confidence"] or 0) else a
    return 100 * sum(right(kept(n)) for n in first) / len(first)
f = lambda v: " / ".join(f"{x:.1f}" for x in v)
print(f"second draw where the confidence is under {gate}")
print("| split | as they are, draws 0 / 1 / 2 | mean | with a second draw | mean "
      "| moved, draws 0 / 1 / 2 | mean | with a second draw | mean |")
print("|---|---|---|---|---|---|---|---|---|")
for s in splits:
    row = []
    for moved in ("", "-moved"):
        runs = [load(f"{out}/draw{d}{moved}/{s}") for d in range(3)]
        one, two = [recall(runs, k) for k in range(3)], [redrawn(runs, k) for k in range(3)]
        row += [f(one), f"{sum(one) / 3:.1f}", f(two), f"{sum(two) / 3:.1f}"]
    print(f"| {s} | " + " | ".join(row) + " |")
PY
