import json

from imlove.first_pass import main, stopped

RIGHT = {"rre_deg": 2.0, "rte_m": 0.05}
WRONG = {"rre_deg": 40.0, "rte_m": 1.5}


def test_a_pair_stops_where_its_first_pass_is_sure_and_keeps_the_default_otherwise():
    first = {
        "a": {"errors": RIGHT, "confidence": 0.99},  # stops, right where the default was not
        "b": {"errors": WRONG, "confidence": 0.5},  # unsure: the default's, right
        "c": {"errors": WRONG, "confidence": 0.97},  # stops wrongly at 0.95: lost
        "d": {"errors": RIGHT, "confidence": 1.0},  # not in the default's records: not counted
    }
    default = {"a": {"errors": WRONG}, "b": {"errors": RIGHT}, "c": {"errors": RIGHT}}
    assert stopped(first, default, 0.95) == (2, 1, 2)
    assert stopped(first, default, 0.98) == (1, 0, 3)
    # Above every confidence none stops: the default's recall.
    assert stopped(first, default, 1.01) == (0, 0, 2)


def test_the_table_has_a_row_per_split_in_both_and_the_total(tmp_path, capsys):
    for root, conf, err in (("first", 0.99, RIGHT), ("default", None, WRONG)):
        for split in ("s1", "s2"):
            (tmp_path / root / split).mkdir(parents=True)
            record = {"name": "x", "errors": err, "confidence": conf}
            (tmp_path / root / split / "pairs.jsonl").write_text(json.dumps(record) + "\n")
    (tmp_path / "first" / "only-here").mkdir()
    main([str(tmp_path / "first"), str(tmp_path / "default")])
    rows = capsys.readouterr().out.splitlines()[2:]
    assert [r.split(" | ")[0] for r in rows] == ["| s1", "| s2", "| all"]
    # At 0.9 and 0.95 both pairs stop, rightly: 2 registered against the default's 0.
    assert rows[-1].startswith("| all | 2 | 0 | 2 / 0 / 2 | 2 / 0 / 2 |")


def test_the_built_first_pass_is_counted_against_the_records_before_it():
    from imlove.first_pass import built

    photo = {"skipped": "not needed: the first pass was verified at 0.99, at least --first-pass-gate 0.98"}
    now = {
        "a": {"errors": RIGHT, "first_pass_stopped": True, "photo": photo},  # stopped, right
        "b": {"errors": WRONG, "first_pass_stopped": True, "photo": photo},  # stopped wrongly
        "c": {"errors": RIGHT, "first_pass_stopped": False, "photo": {"found": {"inliers_p": 9}}},  # went on
        "d": {"errors": RIGHT},  # not in the records before: not counted
    }
    before = {"a": {"errors": RIGHT}, "b": {"errors": RIGHT}, "c": {"errors": WRONG, "photo": {"found": {}}}}
    assert built(now, before) == (3, 2, 2, 2, 1, 1, 1)
