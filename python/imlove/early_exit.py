"""Stopping early where a cheap candidate is sure: could one match set's candidate (FPFH's, or the
learned matches') be verified beyond doubt on evidence that needs nothing of the rest of the
pipeline, so that the rest (the network, or FPFH) could be skipped?

For the chosen set, each of its candidates (its RANSAC's best and its best within the rotation
prior) is described by what can be measured without the other set: its own inlier fraction and
count, the overlap it makes of the clouds at 7.5 and 2.5 cm, their ratio, the agreement of
normals and the colour difference where the clouds meet. A logistic regression P(right | those)
is fitted over every candidate of every folder given (the validation domains, unmoved and moved);
then, per gate, a pair stops early where its best candidate scores at least the gate, and its
estimate becomes that candidate. Printed: the fit's AUROC and its highest-scoring wrong candidate,
then per gate the pairs that would stop, how many of them wrongly, and the pairs registered
against those of the records, in total and per folder.

  python -m imlove.early_exit fpfh|learned OUT/SPLIT ... [--test OUT/SPLIT ...]

Each folder is an eval output (its pairs.jsonl). --test folders are only counted, never fitted on.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .draws import right
from .verifier import Model, auroc, clouds_evidence, fit, probability, read_domain

#: Per match set, the sources of its candidates.
SOURCES = {"fpfh": ("fpfh", "fpfh-prior"), "learned": ("learned", "learned-prior")}
#: The gates tabled.
GATES = (0.95, 0.98, 0.99, 0.995, 0.999)


def features(evidence: dict, cheap: str) -> list[float]:
    """What a candidate of the `cheap` set shows without the other set."""
    return [evidence.get(cheap) or 0.0, math.log1p(evidence.get(f"{cheap}_inliers") or 0), *clouds_evidence(evidence)]


def cheap_candidates(record: dict, cheap: str) -> list[dict]:
    return [c for c in record.get("candidates") or [] if c["source"] in SOURCES[cheap]]


def fitted(records: list[dict], cheap: str) -> tuple[Model, np.ndarray, np.ndarray]:
    """The sure model over every candidate of the set, with its scores and labels."""
    cands = [c for r in records for c in cheap_candidates(r, cheap)]
    x = np.array([features(c["evidence"], cheap) for c in cands], float)
    y = np.array([float(right(c)) for c in cands])
    model = fit(x, y)
    return model, probability(x, model), y


def stops(records: list[dict], cheap: str, model: Model, gate: float) -> tuple[int, int, int, int]:
    """(pairs, stopped early, of them wrongly, registered) where a pair stops at its best cheap
    candidate scoring at least `gate` and keeps its record's estimate otherwise."""
    stopped = wrong = registered = 0
    for r in records:
        cands = cheap_candidates(r, cheap)
        best = None
        if cands:
            p = probability(np.array([features(c["evidence"], cheap) for c in cands], float), model)
            k = int(np.argmax(p))
            best = cands[k] if p[k] >= gate else None
        if best is None:
            registered += right(r)
        else:
            stopped += 1
            wrong += not right(best)
            registered += right(best)
    return len(records), stopped, wrong, registered


def name(folder: Path) -> str:
    return f"{folder.parent.name}/{folder.name}"


def report(fit_on: dict[str, list[dict]], test: dict[str, list[dict]], cheap: str) -> str:
    model, p, y = fitted([r for recs in fit_on.values() for r in recs], cheap)
    wrong_top = float(p[y == 0].max()) if (y == 0).any() else float("nan")
    lines = [
        f"{cheap}: {len(y)} candidates ({int(y.sum())} right), AUROC {auroc(list(p[y == 1]), list(p[y == 0])):.3f}, "
        f"highest wrong {wrong_top:.3f}",
    ]
    for label, domains in (("fitted on", fit_on), ("test", test)):
        if not domains:
            continue
        lines += [
            f"\n{label}",
            "| gate | pairs | stop early | wrongly | registered (records) | registered |",
            "|---|---|---|---|---|---|",
        ]
        for gate in GATES:
            rows = {d: stops(recs, cheap, model, gate) for d, recs in domains.items()}
            pairs, stopped, wrong, reg = np.array(list(rows.values())).sum(0)
            before = sum(sum(map(right, recs)) for recs in domains.values())
            lines.append(f"| {gate} | {pairs} | {stopped} | {wrong} | {before} | {reg} |")
            where = ", ".join(f"{d} {s}" for d, (_, s, _, _) in rows.items() if s)
            lines.append(f"|  | stopping: {where or 'none'} | | | | |")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cheap", choices=sorted(SOURCES))
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--test", nargs="*", type=Path, default=[])
    a = ap.parse_args(argv)
    fit_on = {name(f): read_domain(f) for f in a.folders}
    test = {name(f): read_domain(f) for f in a.test}
    print(report(fit_on, test, a.cheap))


if __name__ == "__main__":
    main()
