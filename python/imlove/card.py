"""Model cards: models/<name>/README.md, built from the model's recipe folder experiments/<name>/
and its models/<name>/manifest.json.

  python -m imlove.card NAME [NAME ...]        (or --all: every experiment with a model folder)
      the card from the repository's files alone: experiments/NAME/ (config.json, train.sh,
      ship.env, results.md, notes.md) and the training summary in models/NAME/manifest.json

  python -m imlove.card NAME --metrics RUN/metrics.json [--test JSON] [--test-compare LABEL=JSON ...]
      [--cli-eval LABEL=summary.json ...] [--cli-identity LABEL=summary.json ...] [--head-metrics JSON]
      [--curve PNG] [--checkpoint-kind selected] [--command "bash scripts/ship.sh NAME RUN"]
      what scripts/ship.sh runs: first experiments/NAME/results.md from the run's files (stamped with
      the date, the machine and the command), then the card as above

No number in a card is typed in. The training section is read from manifest.json; the measured
sections are experiments/NAME/results.md, written from the run's files when the model was shipped.
Run folders are not kept, so a card made again from the repository carries that file as it is.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import sys
from datetime import datetime, timezone

from .config import EXPERIMENTS, PRESETS, Config, experiments, load_config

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



def _portable(command: str) -> str:
    """A recorded command without the development machine's folders: an absolute path to a run
    folder (.../runs/NAME) is written runs/NAME."""
    return re.sub(r"(?<![\w./-])/(?:[^\s/]+/)*?runs/", "runs/", command)


def _read(path):
    with open(path) as f:
        return f.read()


def _selection(metrics_path, kind):
    """selection.json that scripts/select_checkpoint.sh wrote beside a run's metrics.json."""
    path = os.path.join(os.path.dirname(metrics_path), "selection.json")
    return json.load(open(path)) if kind == "selected" and os.path.exists(path) else None


def _pick(metrics, kind, sel=None):
    """The validation of the exported checkpoint: the selected epoch's, the last or the best."""
    if sel:
        for h in metrics.get("history", []):
            if h["epoch"] == sel["epoch"] and h.get("val"):
                return dict(h["val"], epoch=sel["epoch"])
    if kind in ("last", "selected") and metrics.get("last"):
        return dict(metrics["last"], epoch=metrics["epochs"])
    return metrics.get("best")


def measured_lines(args, man) -> list:
    """The sections measured on a run's files (the run folder, the data splits, the CLI's and
    imlove.evaluate's outputs): data, the exported checkpoint, the CLI's metrics, the soft-SVD
    validation, the held-out test set."""
    m = json.load(open(args.metrics))
    name = man["model"]
    sel = _selection(args.metrics, args.checkpoint_kind)
    best, ident = _pick(m, args.checkpoint_kind, sel), m["identity"]
    others = []
    for spec in args.compare:
        k, path = spec.split("=", 1)
        others.append((k, _pick(json.load(open(path)), args.checkpoint_kind,
                                _selection(path, args.checkpoint_kind)) or {}))
    L = ["Data:", ""]
    L += [f"- train: {s}" for s in _split(m.get("train_data"))]
    L += [f"- validation: {s}" for s in _split(m.get("val_data"))]
    L += ["",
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
    return L


def results_file(args, man) -> str:
    """experiments/NAME/results.md: the measured sections with when, where and by what they were measured."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d")
    machine = f"a {os.cpu_count()}-core machine ({platform.platform()})"
    command = args.command or "python -m imlove.card " + " ".join(args.argv)
    head = ["## Measured results", "",
            f"Measured on {when} on {machine} by `{_portable(command)}`, from the files of the run it shipped "
            "(`metrics.json`, `selection.json`, the Rust CLI's `summary.json` files, `python -m imlove.evaluate`'s "
            "JSON), which are not kept: written by `python -m imlove.card` then, and carried as it is by every card "
            "made again from the repository.", ""]
    return "\n".join(head + measured_lines(args, man)).rstrip() + "\n"


def _settings(flat: dict, base: dict) -> str:
    """`key = value` of every setting of `flat` that differs from `base` (the name excepted)."""
    diff = [f"`{k}` = {json.dumps(v)}" for k, v in flat.items() if k != "name" and base.get(k) != v]
    return ", ".join(diff) if diff else "nothing"


def recipe_lines(name: str, exp: str, man: dict) -> list:
    """The recipe section: what experiments/NAME/ holds and the config it resolves to."""
    rel = f"experiments/{name}"
    raw = _read(os.path.join(exp, "config.json"))
    cfg = load_config(exp).to_dict()
    cpu, defaults = PRESETS["cpu"].to_dict(), Config().to_dict()
    named = f", or by the name it sets, `--config {cfg['name']}`" if '"name"' in raw else ""
    own = _settings(cfg, cpu)
    L = ["## Recipe", "",
         f"`{rel}/` of the repository is this model's recipe; `docs/training.md` is the manual.", "",
         f"- `config.json`, the training config (`python -m imlove.train --config {rel}`, or `--config {name}`"
         f"{named}):", "",
         "  ```json", *["  " + ln for ln in raw.rstrip().splitlines()], "  ```", "",
         f"  that is the `cpu` preset{' itself' if own == 'nothing' else ''} (`python/imlove/config.py`; against "
         f"the defaults it sets {_settings(cpu, defaults)})" + ("" if own == "nothing" else f" with {own}") + "."
         + (" The shipped model's `manifest.json` → `config` is this config."
            if man.get("config") == cfg else
            " The shipped model's `manifest.json` → `config` differs in: "
            + _settings(man.get("config", {}), cfg) + ".")]
    if os.path.exists(os.path.join(exp, "train.sh")):
        L += [f"- `train.sh`: the training commands (`bash {rel}/train.sh`; the run folders go to `RUNS`, "
              "default `runs/`)."]
    L += [f"- `ship.env`: what `bash scripts/ship.sh {name} RUN` does for this model (export, parity fixture, the "
          "measured results below, this card).",
          "- `results.md`: the measured results below; `notes.md`: the notes.",
          f"- This card: `python -m imlove.card {name}`.", ""]
    return L


def training_lines(name: str, man: dict) -> list:
    """The shipped run, from manifest.json → training: command, time, machine, config, the head's run."""
    m, c = man.get("training") or {}, man["config"]
    if not m:
        return []
    mach = m.get("machine", {})
    L = ["## Training", "", "Command:", "", "```", _portable(m["command"]), "```", "",
         "Export:", "", "```", f"bash scripts/ship.sh {name} RUN", "```", ""]
    L += [f"- time: {m['elapsed_s'] / 60:.1f} min wall clock, {m['epochs']} epochs, {m['steps']} steps of "
          f"batch {c['batch_size']} (finished {m['finished_utc']})",
          f"- machine: {mach.get('cpu_count')}-core CPU ({mach.get('platform')}), "
          + (f"trained on {mach['gpu']} (--device {mach.get('device')})" if mach.get("gpu") else
             f"no GPU (cuda available: {mach.get('cuda')})")
          + f", {mach.get('torch_threads')} torch thread(s)",
          f"- config: N={c['num_points']}, C={c['channels']}, image {c['image_width']}x{c['image_height']}, "
          f"levels {man['points']['level_sizes_for_num_points']}, k={c['knn']}, "
          f"{c['train_iterations']} unrolled iterations in training, {c['iterations']} at inference",
          ""]
    h = m.get("aligned_overlap_head")
    if h:
        L += ["After-registration overlap head, trained on top of the exported checkpoint with everything else "
              "frozen (its last weights are shipped; its validation is not used to choose anything):", "",
              "```", _portable(h["command"]), "```", "",
              f"- time: {h['elapsed_s'] / 60:.1f} min wall clock, {h['epochs']} epochs, {h['steps']} steps of batch "
              f"{c['batch_size']} (finished {h['finished_utc']}); estimates simulated from the ground truth "
              f"(rotation |N(0, {c['aligned_rot_deg']} deg)| about the overlap centre, translation "
              f"N(0, {c['aligned_trans_m']} m), {100 * c['aligned_bad_fraction']:.0f}% wrong ones)",
              ""]
    return L


def card(name: str, exp: str, model: str) -> str:
    """The text of models/NAME/README.md."""
    man = json.load(open(os.path.join(model, "manifest.json")))
    L = [f"# {man['model']}", ""]
    L += [f"ImLoveNet (Chen et al., SIGGRAPH 2022) {'with' if man['uses_image'] else 'WITHOUT'} the image branch, "
          f"trained with the `imlove` PyTorch package and exported to ONNX (opset {man['opset']}) for the Rust CLI. "
          f"Graph interfaces, index rules and inference rules: `manifest.json`.", ""]
    L += recipe_lines(name, exp, man)
    L += training_lines(name, man)
    results = os.path.join(exp, "results.md")
    if os.path.exists(results):
        L += [_read(results).rstrip(), ""]
    L += ["Per-epoch validation history: `history` in the training `metrics.json` (not committed; summary in "
          "`manifest.json` → `training`).", ""]
    notes = os.path.join(exp, "notes.md")
    if os.path.exists(notes):
        L += [_read(notes).rstrip(), ""]
    return "\n".join(L)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.card", description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="models (NAME, models/NAME or experiments/NAME)")
    ap.add_argument("--all", action="store_true", help="every experiment that has a model folder")
    ap.add_argument("--model", action="append", default=[], help="the same as a NAME")
    ap.add_argument("--experiments", default=EXPERIMENTS, help="the recipe folders (default: the repository's)")
    ap.add_argument("--models", default=os.path.join(os.path.dirname(EXPERIMENTS), "models"),
                    help="the model folders (default: the repository's)")
    g = ap.add_argument_group("measured results (scripts/ship.sh): experiments/NAME/results.md from a run's files")
    g.add_argument("--metrics", default=None, help="the run's metrics.json")
    g.add_argument("--compare", action="append", default=[], help="NAME=metrics.json of another run")
    g.add_argument("--test", default=None, help="imlove.evaluate JSON of this model on a held-out set")
    g.add_argument("--test-compare", action="append", default=[], help="NAME=imlove.evaluate JSON")
    g.add_argument("--cli-eval", action="append", default=[],
                   help="LABEL=summary.json written by `imlove eval --output` (the Rust CLI on the exported graphs)")
    g.add_argument("--cli-identity", action="append", default=[],
                   help="LABEL=summary.json of `imlove eval --method identity` on the same split as --cli-eval LABEL")
    g.add_argument("--head-metrics", default=None,
                   help="metrics.json of the after-registration overlap head's run (its summary is read from "
                        "manifest.json; accepted for the old command lines)")
    g.add_argument("--curve", default=None,
                   help="the validation curve's picture (scripts/plot_history.py), relative to the model folder")
    g.add_argument("--checkpoint-kind", choices=["best", "last", "selected"], default="best",
                   help="which checkpoint was exported: best.pt (validation-selected), last.pt (end of schedule) "
                        "or selected.pt (scripts/select_checkpoint.sh: best CLI validation recall)")
    g.add_argument("--command", default=None, help="the command that made the measurements (results.md says it)")
    args = ap.parse_args(argv)
    args.argv = list(argv) if argv is not None else sys.argv[1:]
    names = [os.path.basename(os.path.normpath(n)) for n in args.names + args.model]
    if args.all:
        names += [n for n in experiments(args.experiments)
                  if os.path.exists(os.path.join(args.models, n, "manifest.json")) and n not in names]
    if not names:
        ap.error("name a model (or --all)")
    if args.metrics and len(names) != 1:
        ap.error("--metrics: one model at a time")
    for name in names:
        exp, model = os.path.join(args.experiments, name), os.path.join(args.models, name)
        if not os.path.isfile(os.path.join(exp, "config.json")):
            ap.error(f"{name}: no {exp}/config.json (a model's recipe folder)")
        if args.metrics:
            man = json.load(open(os.path.join(model, "manifest.json")))
            with open(os.path.join(exp, "results.md"), "w") as f:
                f.write(results_file(args, man))
            print(f"wrote {os.path.join(exp, 'results.md')}")
        with open(os.path.join(model, "README.md"), "w") as f:
            f.write(card(name, exp, model))
        print(f"wrote {os.path.join(model, 'README.md')}")


if __name__ == "__main__":
    main()
