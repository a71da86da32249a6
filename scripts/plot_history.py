"""The validation curve of a training run: per epoch, the heads' average precision on the
validation split (stage 1 frustum, stage 2 overlap, with their label rates: the AP of a head blind
to everything), the paper's soft-SVD recall (from RUN/metrics.json), and the CLI's registration
recall that scripts/select_checkpoint.sh measured (RUN/selection.json, when there is one)."""
import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("run", help="run folder with metrics.json")
ap.add_argument("--out", required=True)
a = ap.parse_args()
hist = [h for h in json.load(open(os.path.join(a.run, "metrics.json")))["history"] if h.get("val")]
ep = [h["epoch"] for h in hist]
val = [h["val"] for h in hist]
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(ep, [v["frustum_ap"] for v in val], "o-", color="tab:blue", label="stage 1 frustum AP")
ax.plot(ep, [v["frustum_label_rate"] for v in val], "--", color="tab:blue", lw=1, label="frustum label rate")
ax.plot(ep, [v["overlap_ap"] for v in val], "o-", color="tab:red", label="stage 2 overlap AP")
ax.plot(ep, [v["overlap_label_rate"] for v in val], "--", color="tab:red", lw=1, label="overlap label rate")
ax.plot(ep, [v["registration_recall"] for v in val], "s-", color="tab:gray", label="soft-SVD recall")
sel_path = os.path.join(a.run, "selection.json")
if os.path.exists(sel_path):
    sel = json.load(open(sel_path))
    c = sorted(sel["candidates"], key=lambda c: c["epoch"])
    ax.plot([x["epoch"] for x in c], [x["rr"] for x in c], "^-", color="tab:green", label="CLI recall (selection)")
    ax.axvline(sel["epoch"], color="tab:green", lw=0.8, ls=":")
ax.set_xlabel("epoch")
ax.set_ylim(0, 1)
ax.set_title(f"validation ({hist[0]['val']['n']} triplets)")
ax.grid(alpha=0.3)
ax.legend(fontsize=7, loc="lower right")
fig.tight_layout()
os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
fig.savefig(a.out, dpi=110)
print(a.out)
