#!/usr/bin/env python3
"""Plots of `imlove eval` records (PNG): registration recall and median RRE against the
ground-truth overlap ratio for each method (the paper's Figure 5), and a per-pair scatter of
RRE against RTE.

  python scripts/plot_eval.py --out out/plots out/eval-imlove out/eval-o3d ...
"""
import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(folder):
    path = os.path.join(folder, "pairs.jsonl") if os.path.isdir(folder) else folder
    recs = [json.loads(line) for line in open(path) if line.strip()]
    return (recs[0]["method"] if recs else folder), recs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--rre", type=float, default=15.0)
    ap.add_argument("--rte", type=float, default=0.3)
    ap.add_argument("--bins", default="0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9")
    ap.add_argument("--x", default="overlap", help="record field on the x axis (overlap)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    edges = [float(b) for b in a.bins.split(",")]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    fig2, ax3 = plt.subplots(figsize=(5.5, 4.5))
    for folder in a.folders:
        name, recs = load(folder)
        ov = np.array([r.get(a.x) if r.get(a.x) is not None else np.nan for r in recs], float)
        rre = np.array([r["errors"]["rre_deg"] if r["errors"] else np.inf for r in recs])
        rte = np.array([r["errors"]["rte_m"] if r["errors"] else np.inf for r in recs])
        ok = (rre < a.rre) & (rte < a.rte)
        xs, rr, med = [], [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (ov >= lo) & (ov < hi)
            if sel.sum() == 0:
                continue
            xs.append((lo + hi) / 2)
            rr.append(100 * ok[sel].mean())
            med.append(np.median(rre[sel]))
        ax1.plot(xs, rr, "o-", label=name)
        ax2.plot(xs, med, "o-", label=name)
        fin = np.isfinite(rre)
        ax3.scatter(rre[fin], rte[fin], s=12, label=name, alpha=0.7)
    ax1.set_xlabel("ground-truth overlap ratio")
    ax1.set_ylabel(f"registration recall (%)\nRRE<{a.rre:g} deg, RTE<{a.rte:g} m")
    ax2.set_xlabel("ground-truth overlap ratio")
    ax2.set_ylabel("median RRE (deg)")
    ax2.set_yscale("log")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "error_vs_overlap.png"), dpi=120)
    ax3.set_xscale("log")
    ax3.set_yscale("log")
    ax3.axvline(a.rre, color="grey", lw=0.8)
    ax3.axhline(a.rte, color="grey", lw=0.8)
    ax3.set_xlabel("RRE (deg)")
    ax3.set_ylabel("RTE (m)")
    ax3.legend(fontsize=8)
    ax3.grid(alpha=0.3)
    fig2.tight_layout()
    fig2.savefig(os.path.join(a.out, "rre_vs_rte.png"), dpi=120)
    print(f"wrote {a.out}/error_vs_overlap.png and {a.out}/rre_vs_rte.png")


if __name__ == "__main__":
    main()
