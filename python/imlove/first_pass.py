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

With --built, NOW holds the records of the first pass as built (the default, `--first-pass-gate`)
and BEFORE those of the pipeline without it: per split, the pairs registered before and now, the
pairs the first pass stopped and how many of them wrongly, the photo poses computed before and
now; and the confidence's AUROC now over all of them.

  python -m imlove.first_pass --built NOW BEFORE
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .draws import confidence, load, photo_computed, right
from .verifier import auroc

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


def built(now: dict, before: dict) -> tuple[int, int, int, int, int, int, int]:
    """(pairs, registered before, registered now, stopped by the first pass, of them wrongly,
    photo poses computed before, now) over the pairs of both record sets."""
    names = [n for n in now if n in before]
    stop = [n for n in names if now[n].get("first_pass_stopped")]
    return (
        len(names),
        sum(right(before[n]) for n in names),
        sum(right(now[n]) for n in names),
        len(stop),
        sum(not right(now[n]) for n in stop),
        sum(photo_computed(before[n]) for n in names),
        sum(photo_computed(now[n]) for n in names),
    )


def built_table(now_root: Path, before_root: Path, splits: list[str]) -> None:
    print(
        "| split | pairs | registered before / now | stopped by the first pass | of them wrongly "
        "| photo pose before / now |"
    )
    print("|---|---|---|---|---|---|")
    total = [0] * 7
    right_conf, wrong_conf = [], []
    for s in splits:
        now, before = load(now_root / s), load(before_root / s)
        row = built(now, before)
        total = [t + x for t, x in zip(total, row)]
        for n in (n for n in now if n in before):
            (right_conf if right(now[n]) else wrong_conf).append(confidence(now[n]))
        print(f"| {s} | {row[0]} | {row[1]} / {row[2]} | {row[3]} | {row[4]} | {row[5]} / {row[6]} |")
    print(f"| all | {total[0]} | {total[1]} / {total[2]} | {total[3]} | {total[4]} | {total[5]} / {total[6]} |")
    au = auroc(right_conf, wrong_conf)
    print(f"\nconfidence AUROC now: {'-' if au is None else f'{au:.3f}'}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--built", action="store_true", help="FIRST: the built first pass's records; DEFAULT: before it")
    ap.add_argument("first", type=Path)
    ap.add_argument("default", type=Path)
    a = ap.parse_args(argv)
    splits = sorted(d.name for d in a.first.iterdir() if (d / "pairs.jsonl").is_file())
    splits = [s for s in splits if (a.default / s / "pairs.jsonl").is_file()]
    if not splits:
        raise SystemExit(f"error: no split has records in both {a.first} and {a.default}")
    if a.built:
        built_table(a.first, a.default, splits)
        return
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
