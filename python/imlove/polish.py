"""The photo pose polished on the clouds (candidate `photo-pose-polished`): which pairs it turns
right or wrong, by the floor on the photo pose's overlap below which it would not join.

On each record where the polished candidate joined, the verifier's choice is recomputed without it
(the features of the remaining candidates, the shipped verifier: what the pipeline would have
chosen), and compared with the record's estimate (with it). A floor keeps the record's outcome
where the photo-pose candidate's loose overlap is at least the floor, else the choice without
it. Printed per floor: pairs turned right, pairs turned wrong, and the net. The records' other
trials (a second draw, a half turn) are not replayed: a run at the chosen floor is what counts.

  python -m imlove.polish OUT/SPLIT ...
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .draws import right
from .verifier import choice_row, read_domain, shipped

FLOORS = (0.0, 0.05, 0.08, 0.1, 0.12, 0.15, 0.2)
SOURCE = "photo-pose-polished"


def changes(records: list[dict], verifier) -> list[tuple[float, bool, bool]]:
    """Per record where the polished candidate joined: the photo pose's overlap, and whether the
    estimate is right without the polished candidate and with it (the record's)."""
    out = []
    for r in records:
        cands = r.get("candidates") or []
        if not any(c["source"] == SOURCE for c in cands):
            continue
        main = next(c for c in cands if c["source"] == "photo-pose")
        rest = [c for c in cands if c["source"] != SOURCE]
        _, k = choice_row(rest, verifier)
        out.append((main["evidence"]["overlap"], right(rest[k]), right(r)))
    return out


def floor_table(rows: list[tuple[float, bool, bool]], floors=FLOORS) -> list[tuple[float, int, int]]:
    """Per floor: (floor, turned right, turned wrong) against the choice without the candidate."""
    table = []
    for f in floors:
        joined = [(without, with_) for overlap, without, with_ in rows if overlap >= f]
        table.append((f, sum(w and not wo for wo, w in joined), sum(wo and not w for wo, w in joined)))
    return table


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", type=Path)
    a = ap.parse_args(argv)
    verifier = shipped("VERIFIER")
    rows = [row for f in a.folders for row in changes(read_domain(f), verifier)]
    print(f"{len(rows)} pairs where the polished photo pose joined")
    print("| photo pose's overlap at least | turned right | turned wrong | net |")
    print("|---|---|---|---|")
    for f, gained, lost in floor_table(rows):
        print(f"| {f} | {gained} | {lost} | {gained - lost:+d} |")


if __name__ == "__main__":
    main()
