#!/usr/bin/env bash
# Model selection on the validation split: export every per-epoch checkpoint (epN.pt, from
# `imlove.train --keep-every`) of a run, score each with `imlove eval` (the Rust CLI, default
# robust estimator) on the validation triplets, and copy the one with the highest registration
# recall (ties: lower MIE(R)) to RUN/selected.pt; RUN/selection.json lists every candidate.
# Each checkpoint's evaluation is kept in RUN/selection/eval-epN, so running it again while a run
# trains scores only the epochs that are new (delete that folder to score them all again).
# Usage: scripts/select_checkpoint.sh RUN [VAL_DIR]        (about 30 s per checkpoint on 2 cores for 39 triplets)
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=$1; VAL=${2:-data/redkitchen-val}
PY=${PY:-.venv/bin/python}
SEL=$RUN/selection; mkdir -p "$SEL"
shopt -s nullglob
cks=("$RUN"/ep*.pt)
[ ${#cks[@]} -gt 0 ] || { echo "select_checkpoint: no epN.pt in $RUN (train with --keep-every 1)" >&2; exit 1; }
for ck in "${cks[@]}"; do
  e=$(basename "$ck" .pt)
  [ -f "$SEL/eval-$e/summary.json" ] && [ "$SEL/eval-$e/summary.json" -nt "$ck" ] && continue
  rm -rf "$SEL/eval-$e"
  PYTHONPATH=python $PY -m imlove.export --checkpoint "$ck" --out "$SEL/$e" --threads 2 >/dev/null
  ./target/release/imlove -q eval --dataset triplets --root "$VAL" --model "$SEL/$e" --output "$SEL/eval-$e.part" --jobs 2 --threads 1 >/dev/null
  mv "$SEL/eval-$e.part" "$SEL/eval-$e"; rm -rf "${SEL:?}/$e"
done
$PY - "$RUN" "$SEL" <<'PY'
import glob, json, os, shutil, sys
run, sel = sys.argv[1:]
cands = []
for ck in glob.glob(os.path.join(run, "ep*.pt")):  # the checkpoints there are, each scored above
    e = os.path.basename(ck)[len("ep"):-len(".pt")]
    s = json.load(open(os.path.join(sel, f"eval-ep{e}", "summary.json")))["summary"]
    cands.append({"epoch": int(e), "rr": s["registration_recall"],
                  "mie_r": s["mie_rot_deg"], "mie_t": s["mie_trans_m"]})
cands.sort(key=lambda c: c["epoch"])
best = max(cands, key=lambda c: (c["rr"], -c["mie_r"]))
shutil.copyfile(os.path.join(run, f"ep{best['epoch']}.pt"), os.path.join(run, "selected.pt"))
json.dump({"epoch": best["epoch"], "criterion": "imlove eval registration recall on the validation split, then lowest MIE(R)",
           "candidates": cands}, open(os.path.join(run, "selection.json"), "w"), indent=1)
for c in cands:
    print(f"epoch {c['epoch']:3d}: RR {100 * c['rr']:5.1f}%  MIE {c['mie_r']:6.2f} deg {c['mie_t']:.3f} m" + ("  <- selected" if c is best else ""))
PY
