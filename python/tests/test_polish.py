from imlove.polish import changes, floor_table


def test_a_floor_keeps_the_polished_outcome_only_above_it():
    # (the photo pose's overlap, right without the polished candidate, right with it)
    rows = [(0.03, True, False), (0.06, False, True), (0.09, False, True), (0.2, False, True), (0.3, True, True)]
    table = {f: (gained, lost) for f, gained, lost in floor_table(rows, floors=(0.0, 0.05, 0.08, 0.25))}
    assert table == {0.0: (3, 1), 0.05: (3, 0), 0.08: (2, 0), 0.25: (0, 0)}


def test_records_without_the_polished_candidate_are_not_counted():
    record = {"errors": {"rre_deg": 1.0, "rte_m": 0.01}, "candidates": [{"source": "fpfh", "evidence": {}}]}
    assert changes([record, {"candidates": []}], verifier=None) == []
