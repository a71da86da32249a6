"""The draws' tables (python -m imlove.draws): the default's second-draw rule on eval records."""
import json
import math

import numpy as np

from imlove import draws as D
from imlove import verifier as V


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


def with_candidate(name, overlap, right, confidence=0.5):
    """A record whose kept candidate has this overlap (the other evidence fixed)."""
    r = record(name, confidence, right)
    r["candidates"] = [{
        "kept": True,
        "source": "fpfh",
        "errors": r["errors"],
        "transform": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
        "evidence": {
            "learned": 0.1, "learned_inliers": 20, "fpfh": 0.05, "fpfh_inliers": 10, "overlap": overlap,
            "tight_overlap": overlap / 2, "normal_agreement": 0.9, "colour_difference": 0.1, "pooled": 0.1,
            "inlier_spread": 0.5, "inlier_thickness": 0.1,
        },
    }]
    return r


def test_the_refit_learns_the_confidence_from_what_the_rule_keeps(tmp_path):
    # Two splits; a pair is registered where its kept candidate's overlap is above 0.3 (with one
    # exception a split), which the shipped confidence, 0.5 everywhere, does not see.
    rng = np.random.default_rng(4)
    for split in ("x", "y"):
        for d in ("draw0", "draw1", "draw0-moved", "draw1-moved"):
            ov = rng.uniform(0.05, 0.6, 40)
            ok = ov > 0.3
            ok[0] = not ok[0]
            write(tmp_path / d / split, [with_candidate(f"{split}{i}", o, k) for i, (o, k) in enumerate(zip(ov, ok))])
    lines = D.refit(tmp_path, 0.9, ["x", "y"]).splitlines()
    assert lines[3].startswith("| shipped | 0.500 / 0.500 | - |"), lines[3]
    inside = [float(v) for v in lines[4].split(" | ")[1].split(" / ")]
    left = [float(v) for v in lines[4].split(" | ")[2].split(" / ")]
    assert min(inside) > 0.8 and min(left) > 0.8, lines[4]
    kept = next(line for line in lines if line.startswith("kept: "))
    assert "overlap" in kept.removeprefix("kept: ").split(", "), kept
    assert lines[-3].startswith("| as they are |") and lines[-2].startswith("| moved |")
    # The last line is the Rust constant, which reads back.
    source = tmp_path / "verification.rs"
    source.write_text(lines[-1] + "\n")
    w, _, _, _ = V.shipped("CONFIDENCE", source)
    assert len(w) == len(D.CONFIDENCE_INPUTS) and w[D.CONFIDENCE_INPUTS.index("overlap")] != 0.0


def test_the_photo_gate_table_takes_the_choice_without_the_photo_where_the_gate_stays_shut():
    # a: the photo pose computed and kept (right); without it the choice is wrong. b: not needed,
    # right. c: uncalibrated, wrong. The model says 0.85 to every pair.
    a = with_candidate("a", 0.3, True)
    wrong = {**with_candidate("a", 0.3, False)["candidates"][0], "kept": False, "source": "fpfh"}
    wrong["errors"] = {"rre_deg": 90.0, "rte_m": 1.0}
    a["candidates"][0].update(source="photo-pose", errors={"rre_deg": 2.0, "rte_m": 0.05})
    a["candidates"].append(wrong)
    a["photo"] = {"found": {"fov_deg": 60.0}}
    b = with_candidate("b", 0.3, True)
    b["candidates"][0].update(source="fpfh", errors={"rre_deg": 2.0, "rte_m": 0.05})
    b["photo"] = {"skipped": "not needed: the estimate without it was verified at 0.99"}
    c = record("c", 0.2, False, calibrated=False)
    n = len(D.CONFIDENCE_INPUTS)
    model = (np.zeros(n), math.log(0.85 / 0.15), np.zeros(n), np.ones(n))
    records = {"a": a, "b": b, "c": c}
    lines = D.photo_gates({("x", False): records, ("x", True): records}, V.shipped("VERIFIER"), model)
    cells = dict(zip(D.PHOTO_GATES, lines[3].strip("| ").split(" | ")[2:]))
    assert lines[3].startswith("| as they are | 2 / 1 |"), lines[3]
    assert cells[0.8] == "1 / 0" and cells[0.9] == "2 / 2", cells
