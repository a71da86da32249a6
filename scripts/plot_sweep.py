#!/usr/bin/env python3
"""Registration recall against the target overlap of the overlap sweep (scripts/experiments.sh):
one line per model, read from SWEEP/<model>-<target>/pairs.jsonl."""
import argparse
import glob
import json
import os
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("sweep")
ap.add_argument("--out", required=True)
ap.add_argument("--rre", type=float, default=15.0)
ap.add_argument("--rte", type=float, default=0.3)
a = ap.parse_args()
lines = defaultdict(list)
for d in sorted(glob.glob(os.path.join(a.sweep, "*-*"))):
    model, target = os.path.basename(d).rsplit("-", 1)
    recs = [json.loads(x) for x in open(os.path.join(d, "pairs.jsonl")) if x.strip()]
    if not recs:
        continue
    ok = sum(1 for r in recs if r["errors"] and r["errors"]["rre_deg"] < a.rre and r["errors"]["rte_m"] < a.rte)
    lines[model].append((float(target), 100.0 * ok / len(recs), len(recs)))
fig, ax = plt.subplots(figsize=(5.5, 4))
for model, pts in sorted(lines.items()):
    pts.sort()
    ax.plot([p[0] * 100 for p in pts], [p[1] for p in pts], "o-", label=f"{model} ({pts[0][2]} pairs)")
ax.set_xlabel("overlap after removing overlap points (%)")
ax.set_ylabel(f"registration recall (%)  RRE<{a.rre:g}, RTE<{a.rte:g} m")
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
os.makedirs(os.path.dirname(a.out), exist_ok=True)
fig.savefig(a.out, dpi=120)
print(f"wrote {a.out}")
