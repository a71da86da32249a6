import math

import numpy as np

from imlove.early_exit import features, stops

RIGHT = {"rre_deg": 2.0, "rte_m": 0.05}
WRONG = {"rre_deg": 40.0, "rte_m": 1.5}


def evidence(fraction: float) -> dict:
    return {"fpfh": fraction, "fpfh_inliers": 20, "learned": 0.9, "learned_inliers": 99, "overlap": 0.4,
            "tight_overlap": 0.1, "normal_agreement": 0.8, "colour_difference": None}


def record(kept: dict, cheap: dict, fraction: float) -> dict:
    return {"errors": kept, "candidates": [{"source": "fpfh", "errors": cheap, "evidence": evidence(fraction)}]}


def test_a_candidate_is_described_by_its_own_set_alone():
    f = features(evidence(0.3), "fpfh")
    assert f[:2] == [0.3, math.log1p(20)] and f[4] == 0.1 / 0.4 and math.isnan(f[6])
    assert features(evidence(0.3), "learned")[:2] == [0.9, math.log1p(99)]


def test_a_pair_stops_at_its_sure_cheap_candidate_and_keeps_its_record_otherwise():
    # P(right) = sigmoid(10 * the set's fraction - 5): 0.993 at 1.0, 0.047 at 0.2.
    model = (np.array([10.0, 0, 0, 0, 0, 0, 0]), -5.0, np.zeros(7), np.ones(7))
    records = [
        record(WRONG, RIGHT, 1.0),  # stops, and is registered where the record was not
        record(RIGHT, WRONG, 0.2),  # unsure: the record's estimate, registered
        record(RIGHT, WRONG, 1.0),  # stops wrongly: lost
    ]
    assert stops(records, "fpfh", model, 0.99) == (3, 2, 1, 2)
    # A gate above every score stops none: the records' recall.
    assert stops(records, "fpfh", model, 0.999) == (3, 0, 0, 2)
