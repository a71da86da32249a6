"""The draws' tables (python -m imlove.draws): the default's second-draw rule on eval records."""
import json

from imlove import draws as D


def record(name, confidence, right, calibrated=True):
    return {
        "name": name,
        "confidence": confidence,
        "calibrated": calibrated,
        "errors": {"rre_deg": 2.0 if right else 90.0, "rte_m": 0.05},
    }


def write(folder, records):
    folder.mkdir(parents=True)
    (folder / "pairs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))


def test_the_second_draw_is_kept_only_where_the_first_is_unsure_and_it_is_more_confident():
    sure, unsure = record("a", 0.95, True), record("a", 0.4, False)
    assert D.kept(sure, record("a", 0.99, False), 0.9) is sure
    better = record("a", 0.6, True)
    assert D.kept(unsure, better, 0.9) is better
    assert D.kept(unsure, record("a", 0.4, True), 0.9) is unsure, "ties keep the first"
    assert D.kept(unsure, better, 0.0) is unsure, "gate 0: never"
    uncalibrated = record("a", 0.4, False, calibrated=False)
    assert D.kept(uncalibrated, better, 0.9) is uncalibrated


def test_the_second_draw_table_counts_pairs_gained_and_lost(tmp_path):
    # Pair g: unsure and wrong, its second draw right and surer (gained); l: unsure and right, its
    # second draw wrong and surer (lost); s: sure and right. Moved, every pair right at draw 0.
    first = [record("g", 0.3, False), record("l", 0.5, True), record("s", 0.97, True)]
    nxt = [record("g", 0.8, True), record("l", 0.7, False), record("s", 0.99, False)]
    write(tmp_path / "draw0" / "x", first)
    write(tmp_path / "draw1" / "x", nxt)
    write(tmp_path / "draw0-moved" / "x", [record(n, 0.95, True) for n in "gls"])
    write(tmp_path / "draw1-moved" / "x", [record(n, 0.1, False) for n in "gls"])
    lines = D.second(tmp_path, 0.9, ["x"]).splitlines()
    assert lines[3] == "| x | 3 | 66.7 | 66.7 | 100.0 | 100.0 | -33.3 |"
    rows = {line.split(" | ")[0].strip("| "): line for line in lines[7:]}
    # None: 2 right as they are; the AUROC ranks the right pairs' 0.5 and 0.97 against g's 0.3.
    assert rows["none"] == "| none | 2 / 3 of 3 each | 0 | 1.000 / - |"
    # Always: s's second draw (wrong, 0.99) is kept too.
    assert rows["always"].startswith("| always | 1 / 3 of 3 each | 6 |")
