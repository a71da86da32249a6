"""Write models/<name>/README.md (model card) from the training's own metrics JSON.

  python -m imlove.card --model models/imlove-kitchen --metrics RUN/metrics.json \
      [--compare NAME=RUN_B/metrics.json] [--train-command "..."] [--export-command "..."] [--notes FILE]

Every number in the card is read from the metrics / manifest files; none is typed in.
"""
from __future__ import annotations

import argparse
import json
import os

PAPER = {"frustum_precision": 0.94, "overlap_precision": 0.81}  # ImLoveNet paper, BundleFusion

ROWS = [
    ("registration_recall", "Registration recall (RRE < 15 deg and RTE < 0.3 m)", "pct"),
    ("mie_rot_deg", "MIE(R): mean angle of inv(T_gt)·T (deg)", "f2"),
    ("mie_trans_m", "MIE(t): mean ‖t − t_gt‖ (m)", "f3"),
    ("median_rre_deg", "median rotation error (deg)", "f2"),
    ("median_rte_m", "median translation error (m)", "f3"),
    ("rmse_rot_deg", "RMSE Euler xyz (deg)", "f2"),
    ("mae_rot_deg", "MAE Euler xyz (deg)", "f2"),
    ("rmse_trans_m", "RMSE translation (m)", "f3"),
    ("mae_trans_m", "MAE translation (m)", "f3"),
    ("frustum_precision", "Frustum precision", "pct"),
    ("frustum_recall", "Frustum recall", "pct"),
    ("overlap_precision", "Overlap precision", "pct"),
    ("overlap_recall", "Overlap recall", "pct"),
    ("frustum_ap", "Frustum average precision", "f3"),
    ("frustum_label_rate", "Frustum label rate (the AP of a head blind to everything)", "pct"),
    ("overlap_ap", "Overlap average precision (stage 2, on the stage-1 points)", "f3"),
    ("frustum_precision_at_recall_50", "Frustum precision at 50% recall (best threshold)", "pct"),
    ("overlap_precision_at_recall_50", "Overlap precision at 50% recall (best threshold)", "pct"),
]


def _f(v, kind):
    if v is None:
        return "–"
    if kind == "pct":
        return f"{100 * v:.1f}%"
    return f"{v:.{int(kind[1])}f}"


def _named_json(specs):
    """["NAME=path.json", ...] -> [(NAME, parsed JSON), ...]"""
    out = []
    for spec in specs:
        k, p = spec.split("=", 1)
        out.append((k, json.load(open(p))))
    return out


def _table(hdr, rows):
    """Markdown table lines."""
    return ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)] + ["| " + " | ".join(r) + " |" for r in rows]


def _split(dirs):
    out = []
    for d in dirs or []:
        try:
            man = json.load(open(os.path.join(d, "manifest.json")))
        except OSError:
            out.append(f"`{d}` (manifest not readable)")
            continue
        frames = [int(x) for n in man.get("triplets", []) for x in n.split("_") if x.isdigit()]
        rng = f"frames {min(frames)}–{max(frames)}" if frames else "frames ?"
        pr = man.get("protocol", man)
        out.append(f"`{d}`: {len(man.get('triplets', []))} triplets, {rng}, gap {pr.get('gap')}, "
                   f"stride {pr.get('stride')}, layout {man.get('layout')}")
    return out


HIGHER_IS_BETTER = {"registration_recall", "frustum_precision", "overlap_precision"}


def _not_better(m, ident):
    """Labels of the ROWS metrics present in both where `m` is not better than `ident` (the heads'
    recalls excepted: predicting every point gives 100%)."""
    out = []
    for key, label, _ in ROWS:
        if key in ("frustum_recall", "overlap_recall") or m.get(key) is None or ident.get(key) is None:
            continue
        better = m[key] > ident[key] if key in HIGHER_IS_BETTER else m[key] < ident[key]
        if not better:
            out.append(label)
    return out


OVERLAP_ROWS = [("precision", "Overlap precision"), ("recall", "Overlap recall")]


def _pipeline_section(name, evals, identities):
    """The Rust CLI's scores (`imlove eval` summary.json) per split beside the identity's on the same
    split, the predicted overlap after registration against its label rate, and which metrics are
    not better than identity on each split."""
    L = ["## Metrics of the shipped pipeline (the Rust CLI)", "",
         "`imlove eval --dataset triplets --model models/" + name + "` (default robust estimator, see the "
         "repository README) and `imlove eval --method identity` on the same triplets, copied from each run's "
         "`summary.json`. Overlap: the after-registration head's prediction (p > 0.5) on the network points of P "
         "and Q against their labels (a point is in the overlap when the ground truth brings it within 5 cm of the "
         "other cloud); its baseline predicts every point (precision = label rate).", ""]
    hdr, cols = ["metric"], []
    for label, j in evals:
        ident = identities.get(label)
        hdr += [f"**{label}**"] + ([f"{label}: identity / all points"] if ident else [])
        cols.append((j, ident))
    hdr.append("paper (BundleFusion)")

    def row(label, cell, ident_cell=None, paper="–"):
        """One table row: cell(j) per split, then ident_cell(j, i) where identity was run on it
        (default: cell(i))."""
        cells = []
        for j, i in cols:
            cells.append(cell(j))
            if i:
                cells.append(ident_cell(j, i) if ident_cell else cell(i))
        return [label] + cells + [paper]

    rows = [row("pairs (failures)", lambda j: f"{j['summary']['pairs']} ({j['summary']['failures']})",
                lambda j, i: f"{i['summary']['pairs']}")]
    rows += [row(label, lambda j, key=key, kind=kind: _f(j["summary"][key], kind))
             for key, label, kind in ROWS if all(key in j["summary"] for j, _ in cols)]

    def in_bin(j, b):
        got = [x["summary"] for x in j.get("by_overlap", []) if tuple(x["overlap"]) == b]
        return f"{100 * got[0]['registration_recall']:.1f}% ({got[0]['pairs']})" if got else "–"

    bins = sorted({tuple(b["overlap"]) for j, _ in cols for b in j.get("by_overlap", [])})
    rows += [row(f"Registration recall at {100 * b[0]:.0f}-{100 * min(b[1], 1.0):.0f}% overlap (pairs)",
                 lambda j, b=b: in_bin(j, b)) for b in bins]
    if all(j.get("overlap_masks") for j, _ in cols):
        where = cols[0][0]["overlap_masks"].get("from", "after registration")
        for key, label in OVERLAP_ROWS:
            base = ((lambda j, i: _f(j["overlap_masks"]["label_rate"], "pct")) if key == "precision"
                    else (lambda j, i: _f(1.0, "pct")))
            rows.append(row(f"{label} ({where})", lambda j, key=key: _f(j["overlap_masks"][key], "pct"), base,
                            _f(PAPER["overlap_precision"], "pct") if key == "precision" else "–"))
    rows.append(row("seconds per pair", lambda j: f"{j['summary']['seconds_per_pair']:.2f}", lambda j, i: "–"))
    L += _table(hdr, rows) + [""]
    for (label, j), (_, ident) in zip(evals, cols):
        if not ident:
            continue
        worse = _not_better(j["summary"], ident["summary"])
        om = j.get("overlap_masks")
        if om and om["precision"] <= om["label_rate"]:
            worse.append("overlap precision")
        L += [f"- {label}: " + ("better than identity / all points on every metric (recall of the overlap excepted)."
                                if not worse else "**not better than identity on:** " + "; ".join(worse))]
    return L + [""]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.card")
    ap.add_argument("--model", required=True)
    ap.add_argument("--metrics", required=True)
    ap.add_argument("--compare", action="append", default=[], help="NAME=metrics.json of another run")
    ap.add_argument("--train-command", default=None)
    ap.add_argument("--export-command", default=None)
    ap.add_argument("--notes", default=None, help="markdown file appended verbatim (no metrics in it)")
    ap.add_argument("--test", default=None, help="imlove.evaluate JSON of this model on a held-out set")
    ap.add_argument("--test-compare", action="append", default=[], help="NAME=imlove.evaluate JSON")
    ap.add_argument("--cli-eval", action="append", default=[],
                    help="LABEL=summary.json written by `imlove eval --output` (the Rust CLI on the exported graphs)")
    ap.add_argument("--cli-identity", action="append", default=[],
                    help="LABEL=summary.json of `imlove eval --method identity` on the same split as --cli-eval LABEL")
    ap.add_argument("--head-metrics", default=None,
                    help="metrics.json of the after-registration overlap head's run "
                         "(train --train-only aligned_overlap)")
    ap.add_argument("--curve", default=None,
                    help="the validation curve's picture (scripts/plot_history.py), relative to the model folder")
    ap.add_argument("--checkpoint-kind", choices=["best", "last", "selected"], default="best",
                    help="which checkpoint was exported: best.pt (validation-selected), last.pt (end of schedule) "
                         "or selected.pt (scripts/select_checkpoint.sh: best CLI validation recall)")
    args = ap.parse_args(argv)

    m = json.load(open(args.metrics))
    man = json.load(open(os.path.join(args.model, "manifest.json")))
    name = man["model"]
    def selection(metrics_path):
        """selection.json that scripts/select_checkpoint.sh wrote beside a run's metrics.json."""
        path = os.path.join(os.path.dirname(metrics_path), "selection.json")
        return json.load(open(path)) if args.checkpoint_kind == "selected" and os.path.exists(path) else None

    sel = selection(args.metrics)

    def pick(metrics, sel=None):
        if sel:
            for h in metrics.get("history", []):
                if h["epoch"] == sel["epoch"] and h.get("val"):
                    return dict(h["val"], epoch=sel["epoch"])
        if args.checkpoint_kind in ("last", "selected") and metrics.get("last"):
            return dict(metrics["last"], epoch=metrics["epochs"])
        return metrics.get("best")

    best, ident = pick(m, sel), m["identity"]
    others = []
    for spec in args.compare:
        k, path = spec.split("=", 1)
        others.append((k, pick(json.load(open(path)), selection(path)) or {}))
    mach = m.get("machine", {})
    L = [f"# {name}", ""]
    L += [f"ImLoveNet (Chen et al., SIGGRAPH 2022) {'with' if man['uses_image'] else 'WITHOUT'} the image branch, "
          f"trained with the `imlove` PyTorch package and exported to ONNX (opset {man['opset']}) for the Rust CLI. "
          f"Graph interfaces, index rules and inference rules: `manifest.json`.", ""]
    L += ["## Training", ""]
    L += ["Command:", "", "```", args.train_command or m["command"], "```", ""]
    if args.export_command:
        L += ["Export:", "", "```", args.export_command, "```", ""]
    L += ["Data:", ""]
    L += [f"- train: {s}" for s in _split(m.get("train_data"))]
    L += [f"- validation: {s}" for s in _split(m.get("val_data"))]
    L += ["", f"- time: {m['elapsed_s'] / 60:.1f} min wall clock, {m['epochs']} epochs, {m['steps']} steps of "
              f"batch {m['config']['batch_size']} (finished {m['finished_utc']})",
          f"- machine: {mach.get('cpu_count')}-core CPU ({mach.get('platform')}), "
          + (f"trained on {mach['gpu']} (--device {mach.get('device')})" if mach.get("gpu") else
             f"no GPU (cuda available: {mach.get('cuda')})")
          + f", {mach.get('torch_threads')} torch thread(s)",
          (f"- exported checkpoint: epoch {best.get('epoch')} of {m['epochs']}, chosen by "
           f"`scripts/select_checkpoint.sh`: the highest registration recall of `imlove eval` (the Rust CLI, robust "
           f"estimator) on the validation split among the per-epoch checkpoints"
           + (" (" + ", ".join("epoch %d: %.1f%%" % (c["epoch"], 100 * c["rr"]) for c in sel["candidates"]) + ")"
              if sel else "")
           if args.checkpoint_kind == "selected" else
           f"- exported checkpoint: epoch {best.get('epoch')}, the last (end of the learning-rate schedule)"
           if args.checkpoint_kind == "last" else
           f"- exported checkpoint: epoch {best.get('epoch')} (best validation registration recall, then lowest "
           f"MIE(R))"),
          f"- config: N={m['config']['num_points']}, C={m['config']['channels']}, image "
          f"{m['config']['image_width']}x{m['config']['image_height']}, levels "
          f"{man['points']['level_sizes_for_num_points']}, k={m['config']['knn']}, "
          f"{m['config']['train_iterations']} unrolled iterations in training, "
          f"{m['config']['iterations']} at inference",
          ""]
    if args.head_metrics:
        h = json.load(open(args.head_metrics))
        L += ["After-registration overlap head, trained on top of the exported checkpoint with everything else "
              "frozen (its last weights are shipped; its validation is not used to choose anything):", "",
              "```", h["command"], "```", "",
              f"- time: {h['elapsed_s'] / 60:.1f} min wall clock, {h['epochs']} epochs, {h['steps']} steps of batch "
              f"{h['config']['batch_size']} (finished {h['finished_utc']}); estimates simulated from the ground truth "
              f"(rotation |N(0, {h['config']['aligned_rot_deg']} deg)| about the overlap centre, translation "
              f"N(0, {h['config']['aligned_trans_m']} m), {100 * h['config']['aligned_bad_fraction']:.0f}% wrong ones)",
              ""]
    if args.cli_eval:
        L += _pipeline_section(name, _named_json(args.cli_eval), dict(_named_json(args.cli_identity)))
    L += ["## Validation metrics of the paper's soft-SVD path", "",
          f"Measured by `imlove.train` on the {m['val_triplets']} validation triplets with the inference path of "
          f"`imlove.infer.register` (the paper's soft-SVD estimate, the Rust CLI's `--estimator soft`), "
          f"copied from `metrics.json`. "
          f"The frustum and overlap rows are the stage-1 and stage-2 heads before registration.", ""]
    hdr = ["metric", f"**{name}**"] + [k for k, _ in others] + ["identity / all-points baseline",
                                                                  "paper (BundleFusion)"]
    L += _table(hdr, [[label, _f(best.get(key), kind)] + [_f(o.get(key), kind) for _, o in others]
                      + [_f(ident.get(key), kind), _f(PAPER.get(key), kind) if key in PAPER else "–"]
                      for key, label, kind in ROWS if key in best])  # rows a run's validation measured
    if args.curve:
        L += ["", "The validation curve by epoch (`scripts/plot_history.py`, from `metrics.json` and the selection):",
              "", f"![validation curve]({args.curve})"]
    L += ["", "Identity baseline: T = I for the registration metrics; for frustum / overlap, "
              "\"every point predicted positive\" (precision = label ratio, recall = 100%).", ""]
    worse = _not_better(best, ident)
    if worse:
        L += ["**Not better than identity on:** " + "; ".join(worse), ""]
    else:
        L += ["Better than the identity / all-points baseline on every metric above (recalls excepted).", ""]
    if args.test:
        te = json.load(open(args.test))
        tc = _named_json(args.test_compare)
        L += ["## Held-out test set", "",
              f"`python -m imlove.evaluate` ({te['backend']}, i.e. the exported graphs) on {te['data']} "
              f"({te['n']} triplets, never used for training or checkpoint selection):", ""]
        hdr = ["metric", f"**{name}**"] + [n for n, _ in tc] + ["identity / all-points baseline",
                                                                 "paper (BundleFusion)"]
        L += _table(hdr, [[label, _f(te["metrics"].get(key), kind)] + [_f(o["metrics"].get(key), kind) for _, o in tc]
                          + [_f(te["identity"].get(key), kind), _f(PAPER.get(key), kind) if key in PAPER else "–"]
                          for key, label, kind in ROWS])
        L += [""]
    L += ["Per-epoch validation history: `history` in the training `metrics.json` (not committed; summary in "
          "`manifest.json` → `training`).", ""]
    if args.notes:
        L += [open(args.notes).read().rstrip(), ""]
    with open(os.path.join(args.model, "README.md"), "w") as f:
        f.write("\n".join(L))
    print(f"wrote {os.path.join(args.model, 'README.md')}")


if __name__ == "__main__":
    main()
