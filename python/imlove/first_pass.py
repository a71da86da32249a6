"""Stopping after a first pass: where a cheaper run of a pair (one match sample, no photo pose,
no second draw) is already verified at least a gate, its estimate would be kept and the rest of
the pipeline (the further samples' matches, the photo pose, the second draw) skipped; otherwise
the default's estimate stands. Measured on records before building it: per gate, the pairs that
would stop, how many of them wrongly, and the pairs registered against the default's, per folder
and in total.

  imlove -q eval --dataset triplets --root data/SPLIT --jobs 2 --threads 1 --match-samples 1 \\
      --photo-pose false --redraw-gate 0 [--move 1] --output FIRST/SPLIT
  python -m imlove.first_pass FIRST DEFAULT

FIRST and DEFAULT hold one eval output (pairs.jsonl) per split, under the same names; pairs in
both are counted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .draws import confidence, load, right

#: The gates tabled.
GATES = (0.9, 0.95, 0.98, 0.99, 0.999)


def stopped(first: dict, default: dict, gate: float) -> tuple[int, int, int]:
    """(stopped, of them wrongly, registered) over the pairs of both record sets, a pair stopping
    where its first-pass confidence is at least `gate`."""
    names = [n for n in first if n in default]
    stop = [n for n in names if confidence(first[n]) >= gate]
    wrong = sum(not right(first[n]) for n in stop)
    registered = sum(right(first[n]) if n in stop else right(default[n]) for n in names)
    return len(stop), wrong, registered


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("first", type=Path)
    ap.add_argument("default", type=Path)
    a = ap.parse_args(argv)
    splits = sorted(d.name for d in a.first.iterdir() if (d / "pairs.jsonl").is_file())
    splits = [s for s in splits if (a.default / s / "pairs.jsonl").is_file()]
    if not splits:
        raise SystemExit(f"error: no split has records in both {a.first} and {a.default}")
    gates = " | ".join(f"at {g}: stop / wrong / registered" for g in GATES)
    print(f"| split | pairs | default registers | {gates} |")
    print("|---" * (3 + len(GATES)) + "|")
    totals = [[0, 0, 0] for _ in GATES]
    pairs = base = 0
    for s in splits:
        first, default = load(a.first / s), load(a.default / s)
        both = [n for n in first if n in default]
        registers = sum(right(default[n]) for n in both)
        pairs, base = pairs + len(both), base + registers
        cells = []
        for k, g in enumerate(GATES):
            row = stopped(first, default, g)
            totals[k] = [t + x for t, x in zip(totals[k], row)]
            cells.append(" / ".join(map(str, row)))
        print(f"| {s} | {len(both)} | {registers} | " + " | ".join(cells) + " |")
    print(f"| all | {pairs} | {base} | " + " | ".join(" / ".join(map(str, t)) for t in totals) + " |")


if __name__ == "__main__":
    main()
