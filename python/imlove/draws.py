"""What the draws of `imlove eval --draw K` give, and what the default's second draw where unsure
(`--redraw-gate`) makes of them, read from eval records laid out as OUT/draw{K}{,-moved}/SPLIT
(scripts/draws.sh and scripts/second_draw.sh write them).

    python -m imlove.draws by-draw OUT GATE SPLIT...   recall by draw 0-2, and the means
    python -m imlove.draws second OUT GATE SPLIT...    draws 0 and 1: per split, then by gate
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .verifier import auroc, success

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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", choices=["by-draw", "second"])
    ap.add_argument("out", type=Path)
    ap.add_argument("gate", type=float)
    ap.add_argument("splits", nargs="+")
    a = ap.parse_args(argv)
    print((by_draw if a.table == "by-draw" else second)(a.out, a.gate, a.splits))


if __name__ == "__main__":
    main()
