"""The verifier's features and fit (python -m imlove.verifier)."""
import math

import numpy as np

from imlove import verifier as V


def candidate(t, learned=0.1, fpfh=0.05, overlap=0.2, tight=0.1, colour=0.1, rre=2.0):
    T = np.eye(4)
    T[:3, 3] = t
    return {
        "transform": T.tolist(),
        "errors": {"rre_deg": rre, "rte_m": 0.05},
        "evidence": {
            "learned": learned, "learned_inliers": 20, "fpfh": fpfh, "fpfh_inliers": None,
            "overlap": overlap, "tight_overlap": tight, "normal_agreement": 0.9,
            "colour_difference": colour, "pooled": 0.1, "inlier_spread": 0.5, "inlier_thickness": 0.1,
            "rotation_deg": 3.0,
        },
    }


def test_features_count_agreeing_candidates_and_fill_what_is_missing():
    # Two candidates 10 cm apart agree (< 10 deg, < 0.2 m); the third, 1 m away, agrees with none.
    cs = [candidate([0, 0, 0]), candidate([0.1, 0, 0], colour=None), candidate([1.0, 0, 0], overlap=0.0)]
    x = V.features(cs)
    col = {name: x[:, k] for k, name in enumerate(V.FEATURES)}
    assert list(col["agreement"]) == [1.0, 1.0, 0.0]
    assert math.isclose(col["log_learned_inliers"][0], math.log(21.0))
    assert col["log_fpfh_inliers"][0] == 0.0
    assert math.isclose(col["sharpness"][0], 0.5) and col["sharpness"][2] == 0.0
    assert math.isnan(col["colour_difference"][1])
    assert list(col["pooled_best"]) == [1.0, 1.0, 1.0]


def test_the_fit_separates_what_the_features_separate_and_ignores_missing_values():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 3))
    y = (x[:, 0] - 0.5 * x[:, 1] > 0).astype(float)
    x[::7, 2] = np.nan
    model = V.fit(x, y)
    w = model[0]
    assert w[0] > 1.0 and w[1] < -0.3 and abs(w[2]) < 0.5
    p = V.probability(x, model)
    assert V.auroc(list(p[y == 1]), list(p[y == 0])) > 0.97
    # A missing value weighs nothing: the probability is that of the feature's mean.
    probe = np.array([[0.3, 0.2, np.nan], [0.3, 0.2, model[2][2]]])
    a, b = V.probability(probe, model)
    assert math.isclose(a, b)


def test_auroc_counts_ties_half():
    assert V.auroc([0.9, 0.5], [0.5, 0.1]) == (1 + 1 + 0.5 + 1) / 4
    assert V.auroc([0.5], []) is None
