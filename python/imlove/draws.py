"""What the draws of `imlove eval --draw K` give, and what the default's second draw where unsure
(`--redraw-gate`) makes of them, read from eval records laid out as OUT/draw{K}{,-moved}/SPLIT
(scripts/draws.sh and scripts/second_draw.sh write them).

    python -m imlove.draws by-draw OUT GATE SPLIT...   recall by draw 0-2, and the means
    python -m imlove.draws second OUT GATE SPLIT...    draws 0 and 1: per split, then by gate
    python -m imlove.draws refit OUT GATE SPLIT...     the confidence fitted on what they kept
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .verifier import (
    FEATURES,
    Model,
    auroc,
    choice_row,
    fit_masked,
    kept_row,
    probability,
    rust_constant,
    shipped,
    success,
    without_photo,
)

#: The gates the second draw is tabled at (1.01: always).
GATES = (0.0, 0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 0.99, 1.01)


def load(folder: Path) -> dict[str, dict]:
    """An eval output folder's records by pair name."""
    with open(folder / "pairs.jsonl") as f:
        return {r["name"]: r for r in map(json.loads, f)}


def right(record: dict) -> bool:
    return bool(record.get("errors")) and success(record["errors"])


def confidence(record: dict) -> float:
    return record.get("confidence") or 0.0


def kept(first: dict, second: dict, gate: float) -> dict:
    """The default's rule: the second draw's record where the first is calibrated, under the
    gate, and less confident than it (ties: the first)."""
    unsure = first.get("calibrated") and confidence(first) < gate
    return second if unsure and confidence(second) > confidence(first) else first


def recall(records: dict[str, dict]) -> float:
    return 100.0 * sum(map(right, records.values())) / len(records)


def with_second(first: dict[str, dict], second: dict[str, dict], gate: float) -> dict[str, dict]:
    return {name: kept(r, second[name], gate) for name, r in first.items()}


def runs(out: Path, draws: int, split: str, moved: bool) -> list[dict[str, dict]]:
    return [load(out / f"draw{d}{'-moved' if moved else ''}" / split) for d in range(draws)]


def by_draw(out: Path, gate: float, splits: list[str]) -> str:
    """Per split, as they are and moved: recall at draws 0, 1 and 2, their mean, and the same with
    each draw's second draw (the next; draw 2's is draw 0)."""
    f = lambda v: " / ".join(f"{x:.1f}" for x in v)  # noqa: E731
    lines = [
        f"second draw where the confidence is under {gate}",
        "| split | as they are, draws 0 / 1 / 2 | mean | with a second draw | mean "
        "| moved, draws 0 / 1 / 2 | mean | with a second draw | mean |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in splits:
        row = []
        for moved in (False, True):
            r = runs(out, 3, s, moved)
            one = [recall(r[k]) for k in range(3)]
            two = [recall(with_second(r[k], r[(k + 1) % 3], gate)) for k in range(3)]
            row += [f(one), f"{sum(one) / 3:.1f}", f(two), f"{sum(two) / 3:.1f}"]
        lines.append(f"| {s} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def second(out: Path, gate: float, splits: list[str]) -> str:
    """Draws 0 and 1: per split, recall with one draw and with the second at `gate`, as they are
    and moved; then over all splits, at each of [`GATES`], pairs registered, pairs drawn again
    and the kept estimates' confidence AUROC."""
    pairs = {(s, m): runs(out, 2, s, m) for s in splits for m in (False, True)}
    lines = [
        f"== per split, RR% with one draw and with a second draw where the confidence is under {gate}",
        "| split | pairs | as they are, one draw | with a second draw | moved, one draw | with a second draw | gap |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in splits:
        row = []
        for m in (False, True):
            first, nxt = pairs[(s, m)]
            row += [recall(first), recall(with_second(first, nxt, gate))]
        n = len(pairs[(s, False)][0])
        lines.append(f"| {s} | {n} | " + " | ".join(f"{x:.1f}" for x in row) + f" | {row[1] - row[3]:.1f} |")
    lines += [
        "== every split: pairs registered, drawn again, and the kept confidence's AUROC, by gate",
        "| gate | registered, as they are / moved | drawn again | AUROC, as they are / moved |",
        "|---|---|---|---|",
    ]
    for g in GATES:
        cells = []
        for m in (False, True):
            records, again = [], 0
            for s in splits:
                first, nxt = pairs[(s, m)]
                again += sum(bool(r.get("calibrated")) and confidence(r) < g for r in first.values())
                records += with_second(first, nxt, g).values()
            a = auroc([confidence(r) for r in records if right(r)], [confidence(r) for r in records if not right(r)])
            cells.append((sum(map(right, records)), len(records), again, a))
        (ra, n, aa, ua), (rm, _, am, um) = cells
        label = "always" if g > 1 else "none" if g == 0 else f"{g}"
        fmt = lambda a: "-" if a is None else f"{a:.3f}"  # noqa: E731
        lines.append(f"| {label} | {ra} / {rm} of {n} each | {aa + am} | {fmt(ua)} / {fmt(um)} |")
    return "\n".join(lines)


#: The confidence's inputs: the kept candidate's features and the verifier's logit.
CONFIDENCE_INPUTS = [*FEATURES, "verifier_logit"]
#: The refit drops features while a drop raises the left-out AUROC by at least this much.
MIN_GAIN = 0.001


def refit(out: Path, gate: float, splits: list[str]) -> str:
    """The confidence fitted on the estimates the default keeps: each calibrated record of draws 0
    and 1, as they are and moved, its kept candidate's row (`kept_row`, the shipped verifier's
    logit) against whether the pair is registered. Judged by the AUROC of what the default's rule
    keeps at `gate`, rescored with the fitted confidence: fitted on every split (in sample) and
    on the others only (left out: each split's confidences from a fit without it, as they are and
    moved). Features are dropped one at a time, each time the one whose drop raises the left-out
    AUROC most (mean of as they are and moved), while that gain is at least MIN_GAIN; then the
    fit on every split as the Rust constant. The decisions a confidence makes inside a draw (the
    photo gate, the found frames' trials) are the shipped one's: rerun the default to measure."""
    verifier = shipped("VERIFIER")
    data = {(s, m): runs(out, 2, s, m) for s in splits for m in (False, True)}
    rows = {
        (s, m, d): {n: kept_row(r, verifier) if r.get("calibrated") else None for n, r in recs.items()}
        for (s, m), draws in data.items()
        for d, recs in enumerate(draws)
    }

    def fitted(used: list[int], without: str | None = None) -> Model:
        xs, ys = [], []
        for (s, m), draws in data.items():
            for d, recs in enumerate(draws):
                for n, r in recs.items():
                    if s != without and rows[(s, m, d)][n] is not None:
                        xs.append(rows[(s, m, d)][n])
                        ys.append(float(right(r)))
        return fit_masked(np.asarray(xs), np.asarray(ys), used)

    def kept_by(model_of) -> dict[bool, list[dict]]:
        """Per moved: what the rule keeps on every split, confidences from `model_of(split)`."""
        out = {False: [], True: []}
        for (s, m), draws in data.items():
            model = model_of(s)
            again = []
            for d, recs in enumerate(draws):
                rescored = {}
                for n, r in recs.items():
                    x = rows[(s, m, d)][n]
                    c = r.get("confidence") if model is None or x is None else float(probability(x[None], model)[0])
                    rescored[n] = {**r, "confidence": c}
                again.append(rescored)
            out[m] += with_second(again[0], again[1], gate).values()
        return out

    def judged(model_of) -> tuple[float, float, int, int]:
        k = kept_by(model_of)
        a = [
            auroc([confidence(r) for r in k[m] if right(r)], [confidence(r) for r in k[m] if not right(r)])
            for m in (False, True)
        ]
        return a[0], a[1], sum(map(right, k[False])), sum(map(right, k[True]))

    def both(used: list[int]) -> tuple[tuple, tuple]:
        full = fitted(used)
        left = {s: fitted(used, s) for s in splits}
        return judged(lambda s: full), judged(lambda s: left[s])

    n = sum(len(d[0]) for d in data.values()) // 2
    lines = [
        f"== the confidence refitted on what draws 0 and 1 keep at gate {gate}, {n} pairs a side",
        "| features | AUROC in sample, as they are / moved | left out, as they are / moved "
        "| registered, as they are / moved |",
        "|---|---|---|---|",
    ]
    a, b, ra, rm = judged(lambda s: None)
    lines.append(f"| shipped | {a:.3f} / {b:.3f} | - | {ra} / {rm} |")
    used = list(range(len(CONFIDENCE_INPUTS)))
    row = lambda label, i, o: f"| {label} | {i[0]:.3f} / {i[1]:.3f} | {o[0]:.3f} / {o[1]:.3f} | {i[2]} / {i[3]} |"  # noqa: E731
    inside, left = both(used)
    lines.append(row(f"all {len(used)}", inside, left))
    while len(used) > 1:
        score = lambda r: (r[0] + r[1]) / 2  # noqa: E731
        trials = {f: both([u for u in used if u != f]) for f in used}
        drop = max(trials, key=lambda f: score(trials[f][1]))
        if score(trials[drop][1]) < score(left) + MIN_GAIN:
            break
        used = [u for u in used if u != drop]
        inside, left = trials[drop]
        lines.append(row(f"without {CONFIDENCE_INPUTS[drop]}", inside, left))
    lines.append("kept: " + ", ".join(CONFIDENCE_INPUTS[u] for u in used))
    model = fitted(used)
    lines += photo_gates({k: v[0] for k, v in data.items()}, verifier, model)
    lines.append(rust_constant("CONFIDENCE", model))
    return "\n".join(lines)


#: The photo gates tabled on the refitted confidence.
PHOTO_GATES = (0.7, 0.8, 0.85, 0.9, 0.95)


def photo_computed(record: dict) -> bool:
    """Whether the record's pipeline computed the photo pose (not skipped as not needed)."""
    photo = record.get("photo") or {}
    return bool(photo) and not str(photo.get("skipped", "")).startswith("not needed")


def without_photo_choice(record: dict, verifier: Model) -> tuple[np.ndarray, bool]:
    """The confidence's row of the verifier's choice among a record's candidates without the
    photo's (what the photo gate reads), and whether that choice is right."""
    candidates = without_photo(record["candidates"])
    row, k = choice_row(candidates, verifier)
    return row, success(candidates[k]["errors"])


def photo_gates(first: dict[tuple[str, bool], dict[str, dict]], verifier: Model, model: Model) -> list[str]:
    """Per photo gate on `model`'s confidence, over draw 0's records (`first`, by split and
    moved): pairs registered and pairs the photo pose is computed on, against the records' own.
    A pair keeps its record's outcome where the gate decides as the record's run did, and where
    the gate would compute the photo and the run did not (the photo's outcome unknown, taken as
    without it); where the run computed it and the gate would not, the choice without it."""
    lines = [
        "== the photo gate on the refitted confidence, draw 0's records: registered / photo computed",
        "| | records | " + " | ".join(f"{g}" for g in PHOTO_GATES) + " |",
        "|---|---|" + "---|" * len(PHOTO_GATES),
    ]
    for moved in (False, True):
        recs = [r for (_, m), rs in first.items() if m == moved for r in rs.values()]
        # Per record: its confidence without the photo (None: not calibrated) and that choice's outcome.
        judged = []
        for r in recs:
            if r.get("calibrated") and r.get("candidates"):
                row, right_without = without_photo_choice(r, verifier)
                judged.append((float(probability(row[None], model)[0]), right_without))
            else:
                judged.append((None, False))
        cells = []
        for g in PHOTO_GATES:
            ok = computed = 0
            for r, (c, right_without) in zip(recs, judged):
                opens = c is not None and c < g
                computed += opens
                shut_on_a_computed_one = c is not None and not opens and photo_computed(r)
                ok += right_without if shut_on_a_computed_one else right(r)
            cells.append(f"{ok} / {computed}")
        own = f"{sum(map(right, recs))} / {sum(map(photo_computed, recs))}"
        lines.append(f"| {'moved' if moved else 'as they are'} | {own} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", choices=["by-draw", "second", "refit"])
    ap.add_argument("out", type=Path)
    ap.add_argument("gate", type=float)
    ap.add_argument("splits", nargs="+")
    a = ap.parse_args(argv)
    print({"by-draw": by_draw, "second": second, "refit": refit}[a.table](a.out, a.gate, a.splits))


if __name__ == "__main__":
    main()
